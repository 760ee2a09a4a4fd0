"""Make the figures of docs/experiments.md from runs of the bundled scenarios.

    python scripts/make_figures.py [--out docs/figures]

Each figure overlays the true paths of the runs it compares on the terrain they flew over, and
(for the vehicle) their pitch angles: the paper's Figs. 5 and 8 (simulations) and 12-16 (tank).
Every number comes from a fresh, deterministic run (the scenario's seed); nothing is typed in.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from aop.scenario import load  # noqa: E402
from aop.scenario.runner import run_scenario  # noqa: E402

# figure file → (title, scenarios overlaid, whether to plot pitch)
FIGURES: dict[str, tuple[str, tuple[str, ...], bool]] = {
    "sim-smooth.png": ("Smooth terrain (Figs. 5, 8): velocity pursuit vs cooperative",
                       ("sim-smooth-pursuit", "sim-smooth-cooperative"), True),
    "sim-steep.png": ("Steep terrain (Figs. 5, 8): first version, pursuit, cooperative",
                      ("sim-steep-tf1", "sim-steep-pursuit", "sim-steep-cooperative"), True),
    "tank-tests-1-3.png": ("Tank tests 1-3 (Figs. 12-13): pure terrain following",
                           ("tank-test1", "tank-test2", "tank-test3"), False),
    "tank-tests-4-6.png": ("Tank tests 4-6 (Fig. 14): cooperative guidance",
                           ("tank-test1", "tank-test4", "tank-test5", "tank-test6"), False),
    "tank-tests-7-8.png": ("Tank tests 7-8 (Figs. 15-16): 13 m survey, steered vs fixed beam",
                           ("tank-test6", "tank-test7", "tank-test8"), False),
}


def draw_terrain(ax, terrain, x_max: float) -> None:
    """The bed (filled below), the obstacles (plates, walls) and the ceiling, z down."""
    keep = terrain.profile_x <= x_max
    x, depth = terrain.profile_x[keep], terrain.profile_depth[keep]
    bottom = float(depth.max()) + 2.0
    ax.fill_between(x, depth, bottom, color="0.8", lw=0)
    ax.plot(x, depth, color="0.35", lw=1.0, label="bed")
    for polygon in terrain.obstacles:
        ax.add_patch(Polygon(polygon, closed=True, color="0.45", lw=0))
    if terrain.ceiling is not None:
        ax.axhline(terrain.ceiling, color="0.35", ls=":", lw=1.0)


def make_figure(title: str, names: tuple[str, ...], pitch: bool, path: Path) -> list[dict]:
    """Run `names`, draw them into `path` (written atomically), return their summaries."""
    runs = [run_scenario(load(name)) for name in names]
    rows = 2 if pitch else 1
    fig, axes = plt.subplots(rows, 1, figsize=(10, 6.5 if pitch else 4.2), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1] if pitch else [1]})
    ax = axes[0][0]
    x_max = max(float(r.trajectory["x"].max()) for r in runs)
    draw_terrain(ax, runs[0].built.world.terrain, x_max)
    for name, result in zip(names, runs):
        s = result.summary
        label = (f"{name}: min cl. {s['min_clearance_m']:.2f} m, alt {s['mean_altitude_m']:.1f} m, "
                 f"rev {s['pitch_reversals']}" + (" COLLIDED" if s["collided"] else ""))
        ax.plot(result.trajectory["x"], result.trajectory["z"], lw=1.2, label=label)
    ax.set_xlim(0.0, x_max)
    ax.invert_yaxis()
    ax.set_ylabel("depth z (m, down)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="lower left")
    if pitch:
        axp = axes[1][0]
        for name, result in zip(names, runs):
            axp.plot(result.trajectory["t"], np.degrees(result.trajectory["pitch"]), lw=0.9, label=name)
        axp.set_xlabel("time (s)")
        axp.set_ylabel("pitch θ (°, nose up)")
        axp.axhline(0.0, color="0.6", lw=0.6)
        axp.legend(fontsize=7)
    else:
        ax.set_xlabel("x (m, forward)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        Path(tmp).unlink(missing_ok=True)
    return [r.summary for r in runs]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"), help="output folder")
    args = parser.parse_args(argv)
    for filename, (title, names, pitch) in FIGURES.items():
        for s in make_figure(title, names, pitch, args.out / filename):
            states = ", ".join(f"{k} {v:.1f}" for k, v in sorted(s["state_time_s"].items()))
            print(f"{filename}\t{s['scenario']}\tcollided={s['collided']}\tmin_cl={s['min_clearance_m']:.2f}"
                  f"\talt={s['mean_altitude_m']:.2f}\trev={s['pitch_reversals']}\t{states}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
