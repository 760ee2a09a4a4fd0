"""Figures of a run from its trace, with matplotlib: the paper's kinds of figure.

    run = load_run("run.jsonl")                       # the trace `aop run --trace` wrote
    fig = trajectory_figure(run)                      # Figs. 5, 8, 12-16: the path over the sea bed
    write_figures(run, "figs/", kinds=("all",), summary=load_summary("run.json"))

What each figure shows (all against simulated time except the trajectory):

- `trajectory`: the true path (x, depth, depth downwards) over the sea bed under it, the bed being
  `z + altitude` of each `sample` event (the bed directly below the vehicle), a collision marked ×;
- `pitch`: pitch angle θ and, for the vehicle, the commanded pitch θref (eq. 3), in degrees; for the
  carriage (which does not pitch) its commanded transversal speed;
- `ranges`: the slant range of each echo sounder at every ping (missed echoes as small ×) — the
  paper's R1..R4;
- `state`: the pilot's maneuver state q0..q3 (Fig. 7) as a step line.

Figures are built with `matplotlib.figure.Figure` (no pyplot state, any backend, the CLI draws with
Agg) and written atomically: a PNG appears complete or not at all.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from aop.outputs import AtomicFile

KINDS = ("trajectory", "pitch", "ranges", "state")
STATE_NAMES = {"q0": "q0 terrain following", "q1": "q1 survey", "q2": "q2 attention",
               "q3": "q3 collision avoidance"}


class PlotInputError(ValueError):
    """A file that cannot be plotted (missing, not a trace, no sample events); the message says why."""


# ------------------------------------------------------------------------------------------ reading

@dataclass
class RunData:
    """The series of one run, read from its trace.

    Samples (the guidance period, `sample` events): `t`, `x`, `z` (m, depth positive down),
    `pitch_deg`, `altitude` (m above the bed below), `command` (θref rad for the vehicle, transversal
    speed m/s for the carriage), `states` (maneuver state names, "" where unknown). Pings
    (the plant's INFORMs to the sonar operator): `ping_t`, `ranges` (pings × beams, m), `echo`
    (bool, same shape), `mount_deg` (beam angles of the first ping). `collisions`: (t, x, z).
    """

    source: str
    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    pitch_deg: np.ndarray
    altitude: np.ndarray
    command: np.ndarray
    states: list[str]
    ping_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ranges: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    echo: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))
    mount_deg: tuple[float, ...] = ()
    collisions: list[tuple[float, float, float]] = field(default_factory=list)

    @property
    def bed(self) -> np.ndarray:
        """Depth of the sea bed directly below each sample (m)."""
        return self.z + self.altitude

    @property
    def is_vehicle(self) -> bool:
        """True for the AUV (it pitches); the carriage's pitch is always 0."""
        return bool(np.any(np.abs(self.pitch_deg) > 0))


def _number(value: Any) -> float:
    """A trace number (the trace writes non-finite floats as strings)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str) and value in ("nan", "inf", "-inf"):
        return float(value)
    return math.nan


def _ping(content: Any) -> dict | None:
    """The reading of a sonar ping INFORM (`["ping", {...}]`), or None when `content` is not one."""
    if isinstance(content, list) and len(content) == 2 and content[0] == "ping" \
            and isinstance(content[1], dict):
        return content[1]
    return None


def _numbers(ping: dict, key: str, source: str, default: Sequence[Any]) -> list[Any]:
    values = ping.get(key, default)
    if not isinstance(values, list):
        raise PlotInputError(f"{source}: a ping's {key!r} is not a list (is it the trace of a scenario run?)")
    return values


def run_from_events(events: Iterable[dict], source: str = "<events>") -> RunData:
    """The RunData of trace events; PlotInputError when there is no `sample` event, a sample has no
    numeric t, x or z, or a ping is malformed."""
    samples: list[dict] = []
    pings: list[tuple[float, dict]] = []
    collisions = []
    for event in events:
        kind = event.get("kind")
        if kind == "sample":
            samples.append(event)
        elif kind == "send":
            msg = event.get("msg")
            ping = _ping(msg.get("content")) if isinstance(msg, dict) and msg.get("to") == "sonar" else None
            if ping is not None:
                pings.append((_number(event.get("t")), ping))
        elif kind == "collision":
            collisions.append((_number(event.get("t")), _number(event.get("x")), _number(event.get("z"))))
    if not samples:
        raise PlotInputError(f"{source}: no sample events in the trace (is it the trace of a scenario run?)")

    def column(name: str) -> np.ndarray:
        return np.array([_number(s.get(name)) for s in samples])

    run = RunData(source, column("t"), column("x"), column("z"), column("pitch_deg"), column("altitude"),
                  column("command"), [str(s.get("state") or "") for s in samples], collisions=collisions)
    for name in ("t", "x", "z"):
        if np.isnan(getattr(run, name)).any():
            raise PlotInputError(f"{source}: a sample event has no numeric {name!r} "
                                 f"(is it the trace of a scenario run?)")
    readings = [(t, _numbers(p, "ranges", source, []), p) for t, p in pings]
    widths = {len(ranges) for _, ranges, _ in readings}
    if readings and len(widths) == 1 and widths != {0}:
        run.ping_t = np.array([_number(p.get("time", t)) for t, _, p in readings])
        run.ranges = np.array([[_number(v) for v in ranges] for _, ranges, _ in readings])
        echoes = [_numbers(p, "echo", source, [True] * len(ranges)) for _, ranges, p in readings]
        if any(len(e) != len(r) for e, (_, r, _) in zip(echoes, readings)):
            raise PlotInputError(f"{source}: a ping's 'echo' and 'ranges' differ in length")
        run.echo = np.array([[bool(v) for v in e] for e in echoes], dtype=bool)
        run.mount_deg = tuple(_number(v) for v in _numbers(readings[0][2], "mount_deg", source, []))
    return run


def load_run(path: str | os.PathLike) -> RunData:
    """Read a trace file (JSON Lines) into RunData; PlotInputError for a missing file, a line that is
    not a JSON object, or a trace without sample events."""
    path = Path(path)
    if not path.is_file():
        raise PlotInputError(f"{path}: no such trace file")
    events = []
    try:
        with path.open("rb") as f:
            for number, raw in enumerate(f, start=1):
                if not raw.strip():
                    continue
                try:
                    event = json.loads(raw)
                except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):   # RecursionError: nested too deep
                    raise PlotInputError(f"{path}:{number}: not a trace (a JSON Lines file of events)") from None
                if not isinstance(event, dict) or "kind" not in event:
                    raise PlotInputError(f"{path}:{number}: not a trace event (a JSON object with a 'kind')")
                events.append(event)
    except OSError as error:
        raise PlotInputError(f"{path}: cannot read: {error.strerror or error}") from None
    return run_from_events(events, str(path))


def load_summary(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's summary JSON (`aop run --summary`); PlotInputError when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise PlotInputError(f"{path}: no such summary file")
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, OSError, RecursionError):
        raise PlotInputError(f"{path}: not a summary (a JSON object written by aop run --summary)") from None
    if not isinstance(summary, dict) or "scenario" not in summary:
        raise PlotInputError(f"{path}: not a summary (a JSON object with a 'scenario' key)")
    return summary


# ------------------------------------------------------------------------------------------ drawing

def _figure(size: tuple[float, float] = (9.0, 4.0)):
    from matplotlib.figure import Figure
    fig = Figure(figsize=size, dpi=100, layout="constrained")
    return fig, fig.add_subplot()


def _title(run: RunData, what: str, summary: Mapping[str, Any] | None) -> str:
    name = summary.get("scenario") if summary else None
    return f"{what} — {name}" if name else what


def _summary_note(ax, summary: Mapping[str, Any] | None) -> None:
    """A few summary figures in a corner of the axes (min clearance, mean altitude, collision)."""
    if not summary:
        return
    parts = []
    for key, label, unit in (("min_clearance_m", "min clearance", "m"), ("mean_altitude_m", "mean altitude", "m"),
                             ("altitude_rms_error_m", "altitude rms error", "m"),
                             ("pitch_reversals", "pitch reversals", "")):
        value = summary.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            parts.append(f"{label} {value:.3g}{(' ' + unit) if unit else ''}")
    if summary.get("collided"):
        parts.append(f"collided at t={summary.get('collision_time_s')} s")
    if parts:
        ax.text(0.01, 0.02, "\n".join(parts), transform=ax.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"})


def trajectory_figure(run: RunData, summary: Mapping[str, Any] | None = None):
    """The path over the sea bed in the vertical plane (x forward, depth downwards)."""
    fig, ax = _figure((10.0, 4.0))
    bed = run.bed
    bottom = np.nanmax(bed) + 0.1 * max(1.0, np.nanmax(bed) - np.nanmin(run.z))
    ax.fill_between(run.x, bed, bottom, color="#c8b48a", label="sea bed below the path")
    ax.plot(run.x, bed, color="#7a6330", lw=1.0)
    ax.plot(run.x, run.z, color="#1f5fbf", lw=1.6, label="trajectory")
    for _, x, z in run.collisions:
        ax.plot([x], [z], "x", color="red", ms=10, mew=2, label="collision")
    ax.set_ylim(bottom, np.nanmin(run.z) - 0.1 * max(1.0, bottom - np.nanmin(run.z)))   # depth grows down
    ax.set_xlabel("x (m)")
    ax.set_ylabel("depth (m)")
    ax.set_title(_title(run, "Trajectory over the terrain", summary))
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    _summary_note(ax, summary)
    return fig


def pitch_figure(run: RunData, summary: Mapping[str, Any] | None = None):
    """Pitch angle and commanded pitch (vehicle), or the commanded transversal speed (carriage)."""
    fig, ax = _figure()
    if run.is_vehicle:
        ax.plot(run.t, run.pitch_deg, color="#1f5fbf", lw=1.4, label="pitch θ")
        ax.step(run.t, np.degrees(run.command), where="post", color="#d9730d", lw=1.0, ls="--",
                label="commanded pitch θref")
        ax.set_ylabel("angle (deg, nose up +)")
        ax.set_title(_title(run, "Pitch angle", summary))
    else:
        ax.step(run.t, run.command, where="post", color="#d9730d", lw=1.2, label="commanded transversal speed")
        ax.set_ylabel("speed (m/s, down +)")
        ax.set_title(_title(run, "Carriage command (the carriage does not pitch)", summary))
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def ranges_figure(run: RunData, summary: Mapping[str, Any] | None = None):
    """The slant range of every echo sounder at each ping; missed echoes marked ×."""
    fig, ax = _figure()
    if run.ranges.size == 0:
        ax.plot(run.t, run.altitude, color="#1f5fbf", label="altitude (no sonar pings in the trace)")
    else:
        colours = ["#1f5fbf", "#2a9d3a", "#d9730d", "#a02cb0", "#666666", "#c0392b"]
        for beam in range(run.ranges.shape[1]):
            angle = run.mount_deg[beam] if beam < len(run.mount_deg) else math.nan
            colour = colours[beam % len(colours)]
            hit = run.echo[:, beam]
            values = np.where(hit, run.ranges[:, beam], np.nan)
            ax.plot(run.ping_t, values, color=colour, lw=1.2, label=f"R{beam + 1} ({angle:g}°)")
            if (~hit).any():
                ax.plot(run.ping_t[~hit], run.ranges[~hit, beam], "x", color=colour, ms=3, alpha=0.6)
        ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("slant range (m)")
    ax.set_title(_title(run, "Slant ranges of the echo sounders (× = no echo)", summary))
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def state_figure(run: RunData, summary: Mapping[str, Any] | None = None):
    """The pilot's maneuver state (q0..q3 of Fig. 7) over time."""
    fig, ax = _figure((9.0, 3.0))
    order = ["q0", "q1", "q2", "q3"]
    extra = sorted({s for s in run.states if s and s not in order})
    levels = order + extra
    values = np.array([levels.index(s) if s in levels else np.nan for s in run.states], dtype=float)
    ax.step(run.t, values, where="post", color="#1f5fbf", lw=1.6)
    ax.set_yticks(range(len(levels)), [STATE_NAMES.get(s, s) for s in levels])
    ax.set_ylim(-0.5, len(levels) - 0.5)
    ax.set_xlabel("time (s)")
    ax.set_title(_title(run, "Maneuver state of the pilot", summary))
    if summary and isinstance(summary.get("state_time_s"), dict):
        shares = ", ".join(f"{k} {v:.1f} s" for k, v in sorted(summary["state_time_s"].items())
                           if isinstance(v, (int, float)))
        if shares:
            ax.text(0.99, 0.02, shares, transform=ax.transAxes, ha="right", va="bottom", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


FIGURES: dict[str, Callable[..., Any]] = {"trajectory": trajectory_figure, "pitch": pitch_figure,
                                          "ranges": ranges_figure, "state": state_figure}


# ------------------------------------------------------------------------------------------ writing

def expand_kinds(kinds: Iterable[str]) -> list[str]:
    """The figure kinds meant by `kinds` ("all" = every kind), in KINDS order; ValueError for others."""
    wanted = set(kinds)
    unknown = wanted - set(KINDS) - {"all"}
    if unknown:
        raise ValueError(f"unknown figure kind(s) {', '.join(sorted(unknown))}; choose from "
                         f"{', '.join(KINDS)} or all")
    return list(KINDS) if "all" in wanted else [k for k in KINDS if k in wanted]


def _render_png(fig, path: Path) -> AtomicFile:
    """Render `fig` to a temporary PNG beside `path` (aop.outputs.AtomicFile); returns it, uncommitted."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    FigureCanvasAgg(fig)
    output = AtomicFile(path, stream=False)
    try:
        with output.filling() as tmp:       # a full disk names the PNG, not its temporary
            fig.savefig(tmp, format="png")
    except BaseException:
        output.discard()
        raise
    return output


def _save_pngs(figures: Mapping[str, Any], paths: Mapping[str, Path]) -> None:
    """Write every figure all-or-nothing: all to temporary names first, then rename all into place.

    A failure while rendering removes the temporary files; a failure while renaming also removes
    the PNGs already renamed by this call, so no PNG of this call is left behind either way."""
    temporary: dict[str, AtomicFile] = {}
    placed: list[Path] = []
    try:
        for kind, fig in figures.items():
            temporary[kind] = _render_png(fig, paths[kind])
        for kind, output in temporary.items():
            placed.append(output.commit())
    except BaseException:
        for output in temporary.values():
            output.discard()
        for path in placed:
            path.unlink(missing_ok=True)
        raise


def output_paths(out: str | os.PathLike, kinds: Sequence[str], stem: str = "run") -> dict[str, Path]:
    """Where each figure goes: `out` itself when it ends in .png (one kind only), else
    `out/<stem>-<kind>.png` in the folder `out` (created). Any other file extension (x.jpg) is a
    ValueError, unless `out` is an existing folder: a folder named x.jpg is never created."""
    out = Path(out)
    if out.suffix and out.suffix.lower() != ".png" and not out.is_dir():
        raise ValueError(f"{out}: --out must be a folder or a .png file, not a {out.suffix!r} file")
    if out.suffix.lower() == ".png":
        if len(kinds) != 1:
            raise ValueError(f"{out}: one PNG file holds one figure; give a folder for {len(kinds)} kinds")
        return {kinds[0]: out}
    return {kind: out / f"{stem}-{kind}.png" for kind in kinds}


def write_figures(run: RunData, out: str | os.PathLike, kinds: Iterable[str] = ("all",),
                  summary: Mapping[str, Any] | None = None, stem: str | None = None) -> list[Path]:
    """Draw the figures of `kinds` and write them as PNG (see `output_paths`); returns the paths.

    Every figure is drawn before any file is written, so a drawing error leaves no PNG at all, and
    the files are written all-or-nothing (`_save_pngs`): a failure part way leaves no PNG of this
    call behind (nor the folder, when this call created it and it is left empty).
    """
    chosen = expand_kinds(kinds)
    paths = output_paths(out, chosen, stem or Path(run.source).stem or "run")
    figures = {kind: FIGURES[kind](run, summary) for kind in chosen}
    created = [parent for parent in {path.parent for path in paths.values()} if not parent.exists()]
    for path in paths.values():
        path.parent.mkdir(parents=True, exist_ok=True)
    try:
        _save_pngs(figures, paths)
    except BaseException:
        for parent in created:
            try:
                parent.rmdir()
            except OSError:
                pass
        raise
    return list(paths.values())
