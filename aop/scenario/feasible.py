"""The deepest path a vehicle with a bounded flight-path slope can fly at least z0 above a bed.

Issue 17 asks the cooperative guidance for altitude p50 within ±25 % of z0 and p95 below 2·z0. Over a
cliff that falls, or a canyon narrower than a climb and a dive at the steepest slope, no vehicle whose
flight path is bounded by `max_slope` = tan γmax can hold z0, however it is guided. This module
computes what the best such vehicle can do, so that a failure there is told apart from a failure of
the guidance (docs/metrics.md, "The feasibility bound").

The bound is the largest depth function p with p(x) ≤ b(x) − z0 everywhere and |p′| ≤ s (s = tan
γmax). It is the min-plus convolution of the shifted bed with the cone s·|x|:

    p(x) = min over x' of  b(x') − z0 + s·|x − x'|

Every cone is s-Lipschitz, so their minimum is, and any s-Lipschitz q ≤ b − z0 lies below each cone,
so p is the deepest. For a polyline bed the minimum over x' is taken at a vertex of the bed or at
x' = x (between vertices, b(x') + s|x − x'| is linear in x' on each side of x), so evaluating on the
union of the bed's vertices and the query points is exact. On sorted points the convolution splits
into a forward and a backward pass, each a running minimum:

    p_fwd(x_i) = s·x_i + min over j ≤ i of (c_j − s·x_j),
    p_bwd(x_i) = −s·x_i + min over j ≥ i of (c_j + s·x_j),    p = min(p_fwd, p_bwd),

with c = b − z0: `numpy.minimum.accumulate`, O(n), no loop.

Depth is positive downwards. A vehicle cannot fly above the sea surface: where the bed is shallower
than z0 below it the path is clamped to the surface (its altitude there is below z0); the clamp keeps
the slope bound (the maximum of two s-Lipschitz functions is s-Lipschitz).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def deepest_path(bed_x: ArrayLike, bed_depth: ArrayLike, z0: float, max_slope: float,
                 x: ArrayLike | None = None, surface_depth: float | None = None) -> NDArray[np.float64]:
    """The depth (m) of the deepest path at `x` (default: the bed's vertices) that keeps at least
    `z0` above the polyline bed (`bed_x` strictly increasing; flat beyond its ends, as the terrain
    is) with a slope |dz/dx| ≤ `max_slope`, clamped to `surface_depth` when given.

    Raises ValueError for a non-positive z0 or slope, or a malformed bed."""
    bx = np.asarray(bed_x, dtype=float).reshape(-1)
    bd = np.asarray(bed_depth, dtype=float).reshape(-1)
    if bx.size < 2 or bx.size != bd.size or np.any(np.diff(bx) <= 0):
        raise ValueError("the bed needs at least two vertices with x strictly increasing")
    if not (z0 > 0 and max_slope > 0 and np.isfinite(max_slope)):
        raise ValueError(f"z0 and max_slope must be positive and finite, got {z0!r}, {max_slope!r}")
    query = bx if x is None else np.asarray(x, dtype=float).reshape(-1)
    points, where = np.unique(np.concatenate((bx, query)), return_inverse=True)
    c = np.interp(points, bx, bd) - z0
    s = float(max_slope)
    forward = s * points + np.minimum.accumulate(c - s * points)
    backward = -s * points + np.minimum.accumulate((c + s * points)[::-1])[::-1]
    path = np.minimum(forward, backward)
    if surface_depth is not None:
        path = np.maximum(path, float(surface_depth))
    return path[where[bx.size:]]


def bound_altitudes(bed_x: ArrayLike, bed_depth: ArrayLike, x: ArrayLike, z0: float, max_slope: float,
                    surface_depth: float | None = None) -> NDArray[np.float64]:
    """The deepest path's altitude above the bed (m) at the samples `x`: b(x) − p(x), at least z0
    wherever the surface clamp does not act."""
    x = np.asarray(x, dtype=float).reshape(-1)
    bed = np.interp(x, np.asarray(bed_x, dtype=float), np.asarray(bed_depth, dtype=float))
    return bed - deepest_path(bed_x, bed_depth, z0, max_slope, x, surface_depth)


def bound_percentiles(bed_x: ArrayLike, bed_depth: ArrayLike, x: ArrayLike, z0: float, max_slope: float,
                      surface_depth: float | None = None,
                      percents: tuple[float, ...] = (50.0, 95.0)) -> list[float | None]:
    """The `percents` percentiles of `bound_altitudes` over the samples `x` (numpy's linear
    interpolation, as the summary's altitude percentiles); None for each without samples."""
    alt = bound_altitudes(bed_x, bed_depth, x, z0, max_slope, surface_depth)
    if alt.size == 0:
        return [None for _ in percents]
    return [float(v) for v in np.percentile(alt, list(percents))]


def longest_climb(bed_x: ArrayLike, bed_depth: ArrayLike, x: ArrayLike, z0: float, max_slope: float,
                  surface_depth: float | None = None) -> float:
    """The longest stretch (m) of the samples' x range over which the deepest path climbs at its
    slope bound: how far ahead of a rise a vehicle must begin climbing at γmax to clear it by z0 (a
    vertical step of height H: H / tan γmax). 0 where the path never has to climb at the bound.

    Measured on the samples and the bed's vertices inside [min x, max x] (a climb ends at a vertex,
    the top of the rise, exactly; its start is found to within the sample spacing); a stretch cut by
    the ends of the range counts as far as it lies inside."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size < 2:
        return 0.0
    bx = np.asarray(bed_x, dtype=float).reshape(-1)
    lo, hi = float(x.min()), float(x.max())
    points = np.union1d(x, bx[(bx > lo) & (bx < hi)])
    path = deepest_path(bx, bed_depth, z0, max_slope, points, surface_depth)
    dx = np.diff(points)
    climbing = (dx > 0) & (-np.diff(path) >= max_slope * dx * (1.0 - 1e-9) - 1e-12)
    if not climbing.any():
        return 0.0
    # the lengths of the runs of consecutive climbing segments
    edges = np.diff(np.concatenate(([0], climbing.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    run = np.concatenate(([0.0], np.cumsum(np.where(climbing, dx, 0.0))))
    return float(np.max(run[ends] - run[starts]))
