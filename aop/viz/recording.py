"""Rerun recordings of a scenario run: the world, the sonar, the mapper's grid, the signals, the agents'
messages and the network's load, on the simulation-time timeline (docs/recording.md lists the paths).

    recorder = RunRecorder("run.rrd")
    built = build(scenario, trace)            # any Trace that keeps the agent-level events
    recorder.attach(built)                     # logs the terrain; observes every trace event from now on
    ... run the kernel ...
    recorder.close()                           # the .rrd appears, complete, under its name

or in one call: `record_scenario(scenario, "run.rrd")`.

How it sees the run: `attach` wraps the trace's `record` so that each event the trace keeps is also
handed to `on_event` as it happens. At a `sample` event (the guidance period) the plant, the
navigation filter, the mapper's grid and the minds are read live from the built system; nothing is
written back, so a recorded run's trace is byte-identical to an unrecorded one. The recording is
streamed to a temporary file beside the target and renamed into place by `close` (`abort` removes
it), so a failed run leaves no partial .rrd.

Analytics: rerun 0.41's SDK and CLI send no usage data when the environment variable `CI` is set
(as on CI) or after `rerun analytics disable`; the test suite sets `CI`. The SDK has no other switch.
"""

from __future__ import annotations

import errno
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from aop.outputs import AtomicFile, OutputError

FLUSH_TIMEOUT_S = 300.0
"""The longest wait for rerun to write a recording's last data when the run ends."""

TIMELINE = "sim_time"
"""The timeline every entity is logged on: simulated seconds since the start of the run."""

STATE_LEVELS = {"q0": 0, "q1": 1, "q2": 2, "q3": 3}

ENTITY_PATHS = {
    "world/terrain": "LineStrips2D, static: the bed profile and each obstacle polygon (x, depth m)",
    "world/vehicle/true": "Points2D: the true position at each sample",
    "world/vehicle/estimate": "Points2D: the navigation filter's estimate at each sample",
    "world/trajectory/true": "LineStrips2D: the true path so far (every trail_every_s)",
    "world/trajectory/estimate": "LineStrips2D: the estimated path so far",
    "world/sonar/beams": "LineStrips2D: each beam from the vehicle to its echo (grey: no echo, to max range)",
    "world/sonar/echoes": "Points2D: the echo points of a ping",
    "world/search_window": "Boxes2D: the mapper's Fig. 6 search window (m)",
    "world/los_target": "Points2D: the pilot's line-of-sight target",
    "world/collision": "Points2D: where the plant collided",
    "map/grid": "Image: the mapper's occupancy grid (white free, grey unknown, black occupied)",
    "map/vehicle": "Points2D: the estimated position on the grid (cell coordinates)",
    "map/search_window": "Boxes2D: the search window on the grid (cell coordinates)",
    "signals/pitch_deg": "Scalars: true pitch θ (deg)",
    "signals/pitch_command_deg": "Scalars: commanded pitch θref (deg; vehicle)",
    "signals/elevator_deg": "Scalars: elevator angle δ (deg; vehicle)",
    "signals/command": "Scalars: the pilot's raw command (θref rad, or the carriage's speed m/s)",
    "signals/altitude_m": "Scalars: true altitude over the bed (m)",
    "signals/state": "Scalars: maneuver state 0..3 (q0..q3)",
    "signals/range/R<i>": "Scalars: slant range of beam i at each ping (m; only with an echo)",
    "network/cpu/<transputer>": "Scalars: CPU utilisation over the last util_every_s",
    "network/link/<a>_to_<b>": "Scalars: utilisation of one link direction over the last util_every_s",
    "log/messages": "TextLog: every message between agents (and the plant)",
    "log/state": "TextLog: each maneuver state change",
    "log/pilot": "TextLog: each command the pilot sends, with its maneuver",
    "log/events": "TextLog: collisions, faults, deadline misses",
}
"""The documented entity paths (patterns with <...>), each with what it holds."""

CONDITIONAL_PATHS = frozenset({"world/collision", "log/events"})
"""Entity paths logged only when their event happens (a collision, a fault, a deadline miss)."""


class RecordingError(RuntimeError):
    """The recording cannot be made (e.g. its folder cannot be written)."""


def _rerun():
    import rerun as rr
    return rr


class RunRecorder:
    """Write a rerun recording of one run to `path` (.rrd), atomically.

    `grid_every_s`: least simulated time between two images of the grid (it is logged only when it
    has changed); `trail_every_s`: between two logs of the whole trajectory so far;
    `util_every_s`: the window of the utilisation series. One recorder records one run.
    """

    def __init__(self, path: str | os.PathLike, *, grid_every_s: float = 1.0, trail_every_s: float = 1.0,
                 util_every_s: float = 1.0, application_id: str = "aop"):
        rr = _rerun()
        self.path = Path(path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise RecordingError(f"{self.path}: no such folder {folder}")
        try:
            self._output = AtomicFile(self.path, stream=False)
        except OutputError as error:
            raise RecordingError(f"{self.path}: {error.strerror}") from None
        self._tmp = self._output.tmp
        self.grid_every_s = grid_every_s
        self.trail_every_s = trail_every_s
        self.util_every_s = util_every_s
        self.rec = rr.RecordingStream(application_id, recording_id=None)
        self.rec.save(str(self._tmp))
        self.built: Any = None
        self._closed = False
        self._true: list[tuple[float, float]] = []
        self._estimate: list[tuple[float, float]] = []
        self._last_trail = -math.inf
        self._last_grid = -math.inf
        self._grid_updates = -1
        self._last_util: tuple[float, dict[str, float], dict[str, float]] | None = None
        self._events = 0

    # ------------------------------------------------------------------------------------- wiring

    def attach(self, built: Any) -> None:
        """Start recording `built` (an aop.scenario.build.BuiltSystem whose kernel has a trace): log
        the static terrain, then observe every event the trace keeps."""
        if built.kernel.trace is None:
            raise RecordingError("recording needs the kernel's trace (build the system with a Trace)")
        self.built = built
        self._log_terrain(built.terrain)
        trace = built.kernel.trace
        original = trace.record

        def record(t: float, kind: str, fields: dict):
            event = original(t, kind, fields)
            if event is not None and not self._closed:
                self.on_event(event)
            return event
        trace.record = record          # the instance's entry point; the class is untouched

    def close(self) -> Path:
        """Finish the recording and rename it into place; returns its path."""
        if self._closed:
            return self.path
        self._closed = True
        if self.built is not None:
            self._log_utilisation(self.built.kernel.now, force=True)
            self._log_trails(force=True)
        try:   # rerun's file writer stops on a write error (a full disk); never wait for it for ever
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as error:
            self.rec.disconnect()
            raise OSError(errno.EIO, f"the recording could not be written ({error}); is the disk full?",
                          str(self.path)) from None
        self.rec.disconnect()
        self._output.commit()
        return self.path

    def abort(self) -> None:
        """Drop the recording: no file is left."""
        if not self._closed:
            self._closed = True
            self.rec.disconnect()
        self._output.discard()

    # ------------------------------------------------------------------------------------- events

    def on_event(self, event: dict) -> None:
        """Log what one trace event shows (see ENTITY_PATHS); events of other kinds are ignored."""
        rr = _rerun()
        t = event.get("t")
        if not isinstance(t, (int, float)):
            return
        self._events += 1
        self.rec.set_time(TIMELINE, duration=float(t))
        kind = event["kind"]
        if kind == "sample":
            self._on_sample(event, float(t))
        elif kind == "send":
            self._on_send(event["msg"])
        elif kind == "pilot":
            target = event.get("target")
            if target:
                self.rec.log("world/los_target", rr.Points2D([target[:2]], radii=0.4, colors=[230, 120, 20]))
            self.rec.log("log/pilot", rr.TextLog(
                f"{event.get('state')} {event.get('maneuver')}: command {event.get('command')}"
                + (f", LOS target {target}" if target else "")))
        elif kind == "state":
            self.rec.log("log/state", rr.TextLog(
                f"{event.get('previous')} → {event.get('state')} (input {event.get('symbol')})"))
        elif kind == "collision":
            self.rec.log("world/collision", rr.Points2D([[event["x"], event["z"]]], radii=0.8, colors=[220, 0, 0]))
            self.rec.log("log/events", rr.TextLog(f"collision at x={event['x']} z={event['z']}", level="ERROR"))
        elif kind in ("fault", "deadline_miss"):
            fields = {k: v for k, v in event.items() if k not in ("t", "seq", "kind")}
            self.rec.log("log/events", rr.TextLog(f"{kind}: {fields}", level="WARN"))

    def _on_send(self, msg: dict) -> None:
        rr = _rerun()
        content = msg.get("content")
        if isinstance(content, list) and len(content) == 2 and content[0] == "ping" and isinstance(content[1], dict):
            self._on_ping(content[1])
        shown = content[0] if isinstance(content, list) and content and isinstance(content[1], dict) else content
        text = f"{msg.get('from')} → {msg.get('to')} {msg.get('performative')} {_brief(shown)}"
        if msg.get("mode") not in (None, "past"):
            text += f" ({msg['mode']})"
        if msg.get("express"):
            text += " [express]"
        self.rec.log("log/messages", rr.TextLog(text, level="DEBUG" if shown == "ping" else "INFO"))

    def _on_ping(self, ping: dict) -> None:
        """Beams from the true position along mount angle + true pitch (the sonar pings the truth)."""
        rr = _rerun()
        world = self.built.world
        x, z = world.position
        pitch = world.pitch
        ranges = ping.get("ranges", [])
        echo = ping.get("echo", [True] * len(ranges))
        mounts = ping.get("mount_deg", [])
        strips, colours, hits = [], [], []
        for i, (r, hit, mount) in enumerate(zip(ranges, echo, mounts)):
            if not isinstance(r, (int, float)):
                continue
            phi = math.radians(mount) + pitch          # from straight down toward +x, as the mapper's eq. 20
            end = (x + r * math.sin(phi), z + r * math.cos(phi))
            strips.append([(x, z), end])
            colours.append((40, 170, 60) if hit else (150, 150, 150))
            if hit:
                hits.append(end)
                self.rec.log(f"signals/range/R{i + 1}", rr.Scalars(float(r)))
        self.rec.log("world/sonar/beams", rr.LineStrips2D(strips, colors=colours, radii=0.05))
        self.rec.log("world/sonar/echoes", rr.Points2D(hits, radii=0.25, colors=[250, 60, 60]))

    def _on_sample(self, sample: dict, t: float) -> None:
        rr = _rerun()
        built = self.built
        world = built.world
        x, z = world.position
        estimate = world.estimate()
        self._true.append((x, z))
        self._estimate.append((estimate.x, estimate.z))
        self.rec.log("world/vehicle/true", rr.Points2D([(x, z)], radii=0.5, colors=[30, 90, 200]))
        self.rec.log("world/vehicle/estimate", rr.Points2D([(estimate.x, estimate.z)], radii=0.35,
                                                           colors=[240, 170, 30]))
        self._log_trails()
        self._scalar("signals/pitch_deg", sample.get("pitch_deg"))
        self._scalar("signals/altitude_m", sample.get("altitude"))
        command = sample.get("command")
        self._scalar("signals/command", command)
        if world.vehicle is not None:
            if isinstance(command, (int, float)):
                self._scalar("signals/pitch_command_deg", math.degrees(command))
            self._scalar("signals/elevator_deg", math.degrees(world.autopilot.elevator))
        state = sample.get("state")
        if state in STATE_LEVELS:
            self._scalar("signals/state", STATE_LEVELS[state])
        self._log_grid(t)
        self._log_utilisation(t)

    # ------------------------------------------------------------------------------------ helpers

    def _scalar(self, path: str, value: Any) -> None:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            self.rec.log(path, _rerun().Scalars(float(value)))

    def _log_terrain(self, terrain: Any) -> None:
        rr = _rerun()
        strips = [np.column_stack((terrain.profile_x, terrain.profile_depth))]
        strips += [np.vstack((poly, poly[:1])) for poly in terrain.obstacles]
        self.rec.log("world/terrain", rr.LineStrips2D(strips, colors=[122, 99, 48], radii=0.08), static=True)

    def _log_trails(self, force: bool = False) -> None:
        if not self._true:
            return
        now = self.built.kernel.now
        if not force and now - self._last_trail < self.trail_every_s:
            return
        self._last_trail = now
        rr = _rerun()
        self.rec.log("world/trajectory/true", rr.LineStrips2D([self._true], colors=[30, 90, 200], radii=0.1))
        self.rec.log("world/trajectory/estimate", rr.LineStrips2D([self._estimate], colors=[240, 170, 30], radii=0.06))

    def _log_grid(self, t: float) -> None:
        env = self.built.environments.get("mapper")
        if env is None:
            return
        rr = _rerun()
        grid = env.grid
        window = self._search_window()
        if window is not None:
            (x0, z0), side = window
            self.rec.log("world/search_window", rr.Boxes2D(mins=[(x0, z0 - side)], sizes=[(side, side)],
                                                           colors=[200, 60, 200]))
        if t - self._last_grid < self.grid_every_s or env.updates == self._grid_updates:
            return
        self._last_grid, self._grid_updates = t, env.updates
        grey = np.round((1.0 - grid.as_image()) * 255.0).astype(np.uint8)   # occupied dark, free light
        self.rec.log("map/grid", rr.Image(grey, color_model="L"))
        ox, oz = grid.origin
        estimate = self.built.world.estimate()
        self.rec.log("map/vehicle", rr.Points2D([((estimate.x - ox) / grid.cell, (estimate.z - oz) / grid.cell)],
                                                radii=2.0, colors=[240, 170, 30]))
        if window is not None:
            (x0, z0), side = window
            cells = side / grid.cell
            self.rec.log("map/search_window", rr.Boxes2D(mins=[((x0 - ox) / grid.cell, (z0 - oz) / grid.cell - cells)],
                                                         sizes=[(cells, cells)], colors=[200, 60, 200]))

    def _search_window(self) -> tuple[tuple[float, float], float] | None:
        """The mapper's current window: its origin (the pilot's reference) and side (m), or None."""
        agent = self.built.system.agents.get("mapper")
        env = self.built.environments.get("mapper")
        if agent is None or env is None:
            return None
        origin = agent.mind.belief("reference.coordinates")
        if isinstance(origin, tuple) and origin and isinstance(origin[0], str):
            origin = origin[1:]                  # the pilot's window(x, z, margin)
        if not isinstance(origin, (tuple, list)) or len(origin) < 2 or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in origin[:2]):
            return None
        return (float(origin[0]), float(origin[1])), env.window_cells * env.grid.cell

    def _log_utilisation(self, t: float, force: bool = False) -> None:
        kernel = self.built.kernel
        if t <= 0:
            return
        if self._last_util is not None and not force and t - self._last_util[0] < self.util_every_s:
            return
        cpu = {name: u * t for name, u in kernel.utilisation().items()}
        links = {name: u * t for name, u in kernel.link_utilisation().items()}
        before_t, before_cpu, before_links = self._last_util or (0.0, {}, {})
        span = t - before_t
        if span <= 0:
            return
        for name, busy in cpu.items():
            self._scalar(f"network/cpu/{name}", (busy - before_cpu.get(name, 0.0)) / span)
        for name, busy in links.items():
            self._scalar(f"network/link/{name.replace('->', '_to_')}", (busy - before_links.get(name, 0.0)) / span)
        self._last_util = (t, cpu, links)


def _brief(value: Any, width: int = 80) -> str:
    text = str(value)
    return text if len(text) <= width else text[: width - 1] + "…"


def record_scenario(scenario: Any, path: str | os.PathLike, **options: Any) -> Path:
    """Run `scenario` (a Scenario, bundled name or TOML path) to its end or first collision and write
    its rerun recording to `path`; returns the path. `options` go to RunRecorder."""
    from aop.runtime import StopReason
    from aop.scenario import Scenario, load
    from aop.scenario.build import build
    from aop.scenario.runner import AgentTrace

    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    recorder = RunRecorder(path, **options)
    try:
        built = build(sc, AgentTrace())
        recorder.attach(built)
        result = built.kernel.run(until=built.duration_s)   # a course run: its hard cap
        if result.reason is StopReason.DEADLOCK:
            raise RecordingError(f"the simulation deadlocked: {result.message}")
    except BaseException:
        recorder.abort()
        raise
    return recorder.close()


def has_display() -> bool:
    """True where a viewer window can open (an X or Wayland display, or macOS/Windows)."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_viewer(path: str | os.PathLike) -> bool:
    """Open the rerun viewer on a finished recording, detached; False (nothing started) without a
    display or without the `rerun` executable."""
    executable = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not has_display() or not Path(executable).exists():
        return False
    subprocess.Popen([executable, str(path)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)
    return True
