"""The mapper's primitive actions (agents/mapper.aop): the occupancy grid of the paper's §4.3.

- `scroll.map`: keep the vehicle inside the grid — when it drifts more than 10 % of the grid's side
  from its home position (30 % from the rear edge, 35 % from the top), move the origin, keeping the
  overlap (plants/grid.py `scroll_to`);
- `update.grid`: fold the newest sonar `data` into the map, every beam's sector marked by eq. 20's
  ideal radial sensor (or the log-odds option), at the *estimated* position and pitch;
- `search.window`: the Fig. 6 window search from the pilot's `reference.coordinates` (x, z) and,
  when the pilot gives it as a third element, the height of free space it needs over the obstacle
  (its margin z0: "enough free space"; otherwise up to the window's top); believes
  `highest.obstacle` (the whole `WindowSearchResult`) and `clearance` (free space over it or not).

The grid lives in the agent's environment (`MapperEnvironment`), the mapper's own memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aop.plants.grid import OccupancyGrid
from aop.runtime.bindings import Actions

from .sonar import believed_data

actions = Actions("mapper")

# The vehicle's home on the grid, as fractions of its side: room ahead and below, where the beams look.
HOME_X, HOME_Z, DRIFT = 0.3, 0.35, 0.1


@dataclass
class MapperEnvironment:
    """What the mapper's actions work on: its grid, the search window's side, the beams' half widths
    (rad) and, for the trace, the number of pings folded in."""

    grid: OccupancyGrid
    window_cells: int = 50
    half_widths: np.ndarray = field(default_factory=lambda: np.zeros(0))
    updates: int = 0
    _last: object = None


@actions.primitive("scroll.map", instructions=300)
def scroll_map(ctx) -> bool:
    """Scroll the grid so the estimated position stays near its home on the grid."""
    data = believed_data(ctx)
    if data is None:
        return False
    grid = ctx.env.grid
    side = grid.n * grid.cell
    x0, z0 = grid.origin
    if abs(data.x - (x0 + HOME_X * side)) > DRIFT * side or abs(data.z - (z0 + HOME_Z * side)) > DRIFT * side:
        grid.scroll_to((data.x - HOME_X * side, data.z - HOME_Z * side))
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


@actions.primitive("search.window", instructions=0)
def search_window(ctx):
    """The Fig. 6 search from the pilot's reference coordinates: believe highest.obstacle, clearance."""
    env = ctx.env
    origin = ctx.belief("reference.coordinates")
    if origin is None or not all(math.isfinite(v) for v in origin):
        return False
    needed = None
    if len(origin) > 2 and math.isfinite(origin[2]) and origin[2] > 0:
        needed = max(1, int(math.ceil(float(origin[2]) / env.grid.cell - 1e-9)))
    result = env.grid.window_search((float(origin[0]), float(origin[1])), size=env.window_cells,
                                    clearance_cells=needed)
    yield ctx.compute(instructions=4 * env.window_cells ** 2)
    ctx.believe("highest.obstacle", result)
    ctx.believe("clearance", bool(result.found and result.free_over))
    return True
