"""The mapper's primitive actions (agents/mapper.aop): the occupancy grid of the paper's §4.3.

- `locate.vehicle` (sense): how far the vehicle is from its home position on the grid (30 % from
  the rear edge, 35 % from the top), as a fraction of the side; mapper.aop decides to scroll when
  that exceeds its `scroll.drift` (10 %), and `recentre.map` (act) moves the origin, keeping the
  overlap (plants/grid.py `scroll_to`);
- `update.grid`: fold the newest sonar `data` into the map, every beam's sector marked by eq. 20's
  ideal radial sensor (or the log-odds option), at the *estimated* position and pitch;
- `search.window(x, z, height)`: the Fig. 6 window search from the point mapper.aop takes from the
  pilot's `reference.coordinates`, with the height of free space wanted over the obstacle (the
  pilot's margin z0: "enough free space"); believes `highest.obstacle` (the whole
  `WindowSearchResult`), `window.obstacle` and `window.space`, from which mapper.aop derives
  `clearance`;
- `search.under(x, z, height)`: the same search down the point's own column, and
  `check.space.at(x, z, height)`: the free space at the point itself — what mapper.aop does with
  a point the map no longer supports (no occupied cell near it in its window).

The grid lives in the agent's environment (`MapperEnvironment`), the mapper's own memory.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from aop.plants.grid import OccupancyGrid, WindowSearchResult
from aop.runtime.bindings import Actions

from .sonar import believed_data

actions = Actions("mapper")

# The vehicle's home on the grid, as fractions of its side: room ahead and below, where the beams look.
HOME_X, HOME_Z = 0.3, 0.35


@dataclass
class MapperEnvironment:
    """What the mapper's actions work on: its grid, the search window's side, the beams' half widths
    (rad) and, for the trace, the number of pings folded in."""

    grid: OccupancyGrid
    window_cells: int = 50
    half_widths: np.ndarray = field(default_factory=lambda: np.zeros(0))
    updates: int = 0
    _last: object = None


def _home(grid: OccupancyGrid, data) -> tuple[float, float]:
    side = grid.n * grid.cell
    return data.x - HOME_X * side, data.z - HOME_Z * side


@actions.primitive("locate.vehicle", instructions=200)
def locate_vehicle(ctx) -> bool:
    """Believe map.drift: how far the estimated position is from its home on the grid (the larger
    of the two offsets, as a fraction of the grid's side)."""
    data = believed_data(ctx)
    if data is None:
        return False
    grid = ctx.env.grid
    side = grid.n * grid.cell
    hx, hz = _home(grid, data)
    x0, z0 = grid.origin
    ctx.believe("map.drift", max(abs(hx - x0), abs(hz - z0)) / side)
    return True


@actions.primitive("recentre.map", instructions=300)
def recentre_map(ctx) -> bool:
    """Scroll the grid (plants/grid.py `scroll_to`) so the vehicle is at its home again."""
    data = believed_data(ctx)
    if data is None:
        return False
    ctx.env.grid.scroll_to(_home(ctx.env.grid, data))
    return True


@actions.primitive("update.grid", instructions=0)
def update_grid(ctx):
    """Mark each beam's sector of the newest ping (eq. 20); charged per beam on the mapper's CPU."""
    env = ctx.env
    data = believed_data(ctx)
    if data is None or data is env._last:
        return False
    env._last = data
    angles = np.radians(data.mount_deg) + data.theta          # world angles a + θ (estimated)
    env.grid.update_beams((data.x, data.z), angles, env.half_widths, np.asarray(data.ranges),
                          np.asarray(data.echo), np.asarray(data.max_range))
    env.updates += 1
    # A T800 marking a sector: about 2 flops and 5 instructions per cell of a beam's box; a beam's
    # box holds some thousands of cells at the tank's 0.1 m resolution.
    yield ctx.compute(instructions=5000 * len(angles), flops=2000 * len(angles))
    return True


def _cells(env: MapperEnvironment, height: float) -> int | None:
    """`height` m as whole cells (at least one), or None for 0 (up to the window's top row)."""
    return max(1, int(math.ceil(float(height) / env.grid.cell - 1e-9))) if height > 0 else None


def _believe_answer(ctx, result: WindowSearchResult) -> None:
    ctx.believe("highest.obstacle", result)
    ctx.believe("window.obstacle", "found" if result.found else "none")
    # an empty window is not "no free space": its space is what the check at its origin found
    ctx.believe("window.space", "free" if result.free_over else ("occupied" if result.found else "unknown"))


def _search(ctx, x, z, height, z_direction: int, columns: int | None = None):
    """The window search from (x, z) extending up (`z_direction` −1) or down (+1), `columns` cells
    wide (default the whole window), its cost charged and its result believed (search.window and
    search.under)."""
    env = ctx.env
    if not all(math.isfinite(v) for v in (x, z, height)):
        return False
    result = env.grid.window_search((float(x), float(z)), size=env.window_cells, z_direction=z_direction,
                                    clearance_cells=_cells(env, height), columns=columns)
    yield ctx.compute(instructions=4 * env.window_cells * (columns or env.window_cells))
    _believe_answer(ctx, result)
    return True


@actions.primitive("search.window", instructions=0)
def search_window(ctx, x, z, height):
    """The Fig. 6 search from (x, z), the free space over the obstacle checked up to `height` m
    (whole cells; 0: up to the window's top row): believe highest.obstacle, window.obstacle,
    window.space."""
    return (yield from _search(ctx, x, z, height, z_direction=-1))


@actions.primitive("search.under", instructions=0)
def search_under(ctx, x, z, height):
    """The same search in the point's own column, down from (x, z): the obstacle under a point the
    map no longer holds occupied, and its top. Not forward: a point moved ahead would stay ahead
    of the vehicle, never passed (input 4)."""
    return (yield from _search(ctx, x, z, height, z_direction=1, columns=1))


@actions.primitive("check.space.at", instructions=0)
def check_space_at(ctx, x, z, height):
    """The free space at (x, z) itself: its cell and the `height` m above it all FREE. The answer
    stays an empty window (no obstacle found) whose free space is that check's."""
    env = ctx.env
    result = ctx.belief("highest.obstacle")
    if not isinstance(result, WindowSearchResult) or result.found or not (
            math.isfinite(x) and math.isfinite(z) and height > 0):
        return False
    free, above = env.grid.free_column((float(x), float(z)), _cells(env, height))
    yield ctx.compute(instructions=4 * (_cells(env, height) + 1))
    _believe_answer(ctx, dataclasses.replace(result, free_over=free, free_above_m=above))
    return True
