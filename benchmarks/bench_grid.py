"""Occupancy-grid benchmarks: one beam's sector update (eq. 20) and the Fig. 6 window search."""

from __future__ import annotations

import math

import numpy as np
from common import best_time, row

from aop.plants.grid import FREE, OCCUPIED, OccupancyGrid

POSITION = (25.03, 20.07)  # inside the default 500 × 500, 0.1 m grid
HALF_WIDTH = math.radians(5.0)
RANGE = 13.0  # m: the survey limit of the paper's tests 7 and 8
ANGLES = [math.radians(a) for a in (0.0, 30.0, 45.0, 60.0, 90.0, 120.0)]


def loop_update(grid: OccupancyGrid, states: np.ndarray, p, angle: float, half_width: float,
                measured: float) -> None:
    """The anchor: the same update as a plain-Python loop over the cells of the sector's box."""
    cell = grid.cell
    outer = measured + cell / 2
    inner = measured - cell / 2
    ux, uz, t = math.sin(angle), math.cos(angle), math.tan(half_width)
    r0, r1, c0, c1 = grid._sector_box(p, angle, half_width, outer)
    x0, z0 = grid.origin
    for r in range(r0, r1):
        dz = z0 + (r + 0.5) * cell - p[1]
        for c in range(c0, c1):
            dx = x0 + (c + 0.5) * cell - p[0]
            if abs(dx * uz - dz * ux) <= (dx * ux + dz * uz) * t:
                r2 = dx * dx + dz * dz
                if r2 < inner * inner:
                    states[r, c] = FREE
                elif r2 <= outer * outer:
                    states[r, c] = OCCUPIED


def benchmarks(quick: bool) -> list[dict]:
    """Rows: grid.sector_update (vs a per-cell loop), grid.sector_update_vs_scatter,
    grid.sector_update_moving (a new sensor position every call: no template reuse), grid.window_search.

    In `grid.sector_update` the sensor is fixed, so after the first two calls of each direction the
    update reuses the cached sector template; the scatter anchor writes exactly the cells the update
    writes (from `sector_cells`, the same code path).
    """
    repeat = 3 if quick else 7
    n_calls = 60 if quick else 300
    grid = OccupancyGrid()

    def ours() -> None:
        for _ in range(n_calls // len(ANGLES)):
            for a in ANGLES:
                grid.update_beam(POSITION, a, HALF_WIDTH, RANGE)

    calls = (n_calls // len(ANGLES)) * len(ANGLES)
    ours_rate = calls / best_time(ours, repeat)

    states = np.zeros((grid.n, grid.n), dtype=np.int8)
    loop_calls = 1 if quick else 2

    def anchor() -> None:
        for _ in range(loop_calls):
            for a in ANGLES:
                loop_update(grid, states, POSITION, a, HALF_WIDTH, RANGE)

    loop_rate = loop_calls * len(ANGLES) / best_time(anchor, 1 if quick else 3)

    # A moving sensor: every call a new sub-cell position, so every geometry is new (row-run path).
    moving = OccupancyGrid()
    steps = [(POSITION[0] + 0.0137 * k, POSITION[1] + 0.0071 * k) for k in range(n_calls)]

    def ours_moving() -> None:
        for k, p in enumerate(steps):
            moving.update_beam(p, ANGLES[k % len(ANGLES)], HALF_WIDTH, RANGE)

    moving_rate = len(steps) / best_time(ours_moving, 1)

    cells = [grid.sector_cells(POSITION, a, HALF_WIDTH, RANGE) for a in ANGLES]
    data = np.zeros((grid.n, grid.n), dtype=np.int8)

    def scatter() -> None:
        for _ in range(n_calls // len(ANGLES)):
            for free, occupied in cells:
                data[free] = FREE
                data[occupied] = OCCUPIED

    scatter_rate = calls / best_time(scatter, repeat)

    # Window search on a mapped grid: a bed with a hill, mapped by a sweep of pings.
    mapped = OccupancyGrid()
    xs = np.arange(500) * 0.1 + 0.05
    bed = 40.0 - 8.0 * np.exp(-((xs - 30.0) / 4.0) ** 2)
    for col in range(0, 500, 10):
        mapped.update_beam((xs[col], bed[col] - 5.0), 0.0, HALF_WIDTH, 5.0)
    origins = [(x, 35.0) for x in np.linspace(5.0, 40.0, 20)]
    searches = 200 if quick else 2000

    def search() -> None:
        for k in range(searches):
            mapped.window_search(origins[k % len(origins)])

    search_rate = searches / best_time(search, repeat)
    return [
        row("grid.sector_update", ours_rate, "updates/s", "plain-Python per-cell loop", loop_rate),
        row("grid.sector_update_vs_scatter", ours_rate, "updates/s", "bare numpy fancy-index write",
            scatter_rate),
        row("grid.sector_update_moving", moving_rate, "updates/s", "plain-Python per-cell loop",
            loop_rate),
        row("grid.window_search", search_rate, "searches/s"),
    ]
