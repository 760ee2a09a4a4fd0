"""Vectorised 2-D geometry in the vertical plane: ray casting against segments, point–segment distance.

Points and vectors are (x, z) pairs in world coordinates (x forward, z depth positive downwards).
A set of S segments is an array of shape (S, 2, 2): `segments[k, 0]` is the start point of segment k
and `segments[k, 1]` its end point. Nothing here loops in Python over rays or segments; large
problems are cut into chunks so the (rays × segments) temporaries stay within `CHUNK_ELEMENTS`.
"""

from __future__ import annotations

import numpy as np

# Upper bound on the number of (ray, segment) pairs evaluated in one numpy pass: about 8 MB per
# float64 temporary, small enough for any machine, big enough to amortise numpy's call overhead.
CHUNK_ELEMENTS = 1 << 20

# A ray must travel at least this far (m) before a hit counts, so a ray that starts exactly on a
# surface does not report that surface at distance zero through round-off.
MIN_HIT_DISTANCE = 1e-9


def cast_ray_reference(origin: tuple[float, float], direction: tuple[float, float],
                       segments: list, max_range: float) -> float:
    """The definition `cast_rays` implements, for one ray in plain Python: the distance to the nearest
    segment it crosses within `max_range` (inf for none). `segments` is a list of ((ax, az), (bx, bz)).
    The tests use it as the oracle and the benchmark as its anchor; nothing in a run calls it."""
    ox, oz = origin
    dx, dz = direction
    best = float("inf")
    for (ax, az), (bx, bz) in segments:
        ex, ez = bx - ax, bz - az
        denom = dx * ez - dz * ex
        if denom == 0.0:
            continue
        wx, wz = ax - ox, az - oz
        t = (wx * ez - wz * ex) / denom
        s = (wx * dz - wz * dx) / denom
        if 0.0 <= s <= 1.0 and MIN_HIT_DISTANCE < t <= max_range and t < best:
            best = t
    return best


def direction_from_angle(angle: np.ndarray | float) -> np.ndarray:
    """Unit direction(s) (x, z) of world angle(s) measured from the downward vertical toward +x.

    An angle of 0 points straight down (+z), pi/2 forward (+x), pi straight up (−z). The result has
    the shape of `angle` plus a trailing axis of 2.
    """
    a = np.asarray(angle, dtype=float)
    return np.stack((np.sin(a), np.cos(a)), axis=-1)


def cast_rays(origins: np.ndarray, directions: np.ndarray, segments: np.ndarray,
              max_range: float) -> np.ndarray:
    """Distance along each ray to the first segment it hits, `inf` where nothing lies within range.

    `origins` (V, 2) are the ray origins of V vehicles, `directions` (V, R, 2) unit directions of R
    rays per vehicle, `segments` (S, 2, 2). Returns (V, R) distances (m). Only hits at a distance in
    (0, max_range] count; rays parallel to a segment never hit it.
    """
    distances, _ = cast_rays_indexed(origins, directions, segments, max_range)
    return distances


def cast_rays_indexed(origins: np.ndarray, directions: np.ndarray, segments: np.ndarray,
                      max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Like `cast_rays`, and also the index of the segment each ray hits (−1 for no hit).

    Returns `(distances (V, R), segment_index (V, R))`. Segments farther than `max_range` from a
    vehicle's origin are culled before the (rays × segments) pass, so a long terrain costs little.
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    directions = np.asarray(directions, dtype=float)
    if directions.ndim == 2:  # one ray set shared shape (V, 2) → (V, 1, 2)
        directions = directions[:, None, :]
    segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    n_vehicles, n_rays = directions.shape[:2]
    if origins.shape[0] != n_vehicles:
        raise ValueError(f"origins hold {origins.shape[0]} vehicles but directions {n_vehicles}")
    distances = np.full((n_vehicles, n_rays), np.inf)
    index = np.full((n_vehicles, n_rays), -1, dtype=np.intp)
    if segments.shape[0] == 0 or n_vehicles == 0 or n_rays == 0:
        return distances, index

    candidates = _segments_near(origins, segments, max_range)  # (V, K) padded with −1
    if candidates.shape[1] == 0:
        return distances, index
    per_vehicle = n_rays * candidates.shape[1]
    step = max(1, CHUNK_ELEMENTS // per_vehicle)
    for start in range(0, n_vehicles, step):  # chunks of vehicles, not a loop over rays
        stop = min(n_vehicles, start + step)
        d, k = _cast_chunk(origins[start:stop], directions[start:stop], segments,
                           candidates[start:stop], max_range)
        distances[start:stop] = d
        index[start:stop] = k
    return distances, index


_BOXES: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}   # memory -> (segments, lo, hi)


def _boxes(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The segments' bounding boxes, lo and hi (2, S) with rows x and z: computed once for memory
    nothing can write (a terrain's frozen segments: every ping of a run casts against them). The
    entry holds the array, so its memory is not reused while it is cached."""
    a = segments
    while isinstance(a, np.ndarray):
        if a.flags.writeable:
            return segments.min(axis=1).T, segments.max(axis=1).T
        a = a.base
    key = (segments.__array_interface__["data"][0], segments.shape, segments.strides, segments.dtype.str)
    entry = _BOXES.get(key)
    if entry is None:
        if len(_BOXES) >= 16:
            _BOXES.clear()
        entry = _BOXES[key] = (segments, segments.min(axis=1).T, segments.max(axis=1).T)
    return entry[1], entry[2]


def _segments_near(origins: np.ndarray, segments: np.ndarray, max_range: float) -> np.ndarray:
    """For each origin, the indices of segments whose bounding box comes within `max_range` of it.

    Returns a (V, K) array padded with −1, K the largest count over the vehicles (a vectorised
    gather: no Python loop over vehicles).
    """
    lo, hi = _boxes(segments)  # (2, S): rows x, z
    # Distance from each origin to each segment's box, a cheap lower bound of the true distance,
    # per axis on contiguous (V, S) arrays.
    ox = origins[:, 0:1]
    oz = origins[:, 1:2]
    gap_x = np.maximum(np.maximum(lo[0] - ox, ox - hi[0]), 0.0)
    gap_z = np.maximum(np.maximum(lo[1] - oz, oz - hi[1]), 0.0)
    gap_x *= gap_x
    gap_z *= gap_z
    gap_x += gap_z
    near = gap_x <= max_range * max_range  # (V, S)
    counts = near.sum(axis=1)
    width = int(counts.max()) if counts.size else 0
    # Scatter the near segments, in index order, to the front of each vehicle's row; −1 pads.
    vehicle, segment = np.nonzero(near)  # row-major: grouped by vehicle, segments ascending
    first = np.cumsum(counts) - counts  # where each vehicle's run starts in `segment`
    slot = np.arange(segment.size) - first[vehicle]
    result = np.full((origins.shape[0], width), -1, dtype=np.intp)
    result[vehicle, slot] = segment
    return result


def _cast_chunk(origins: np.ndarray, directions: np.ndarray, segments: np.ndarray,
                candidates: np.ndarray, max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Ray casting for a chunk of vehicles against their candidate segments (see cast_rays)."""
    valid_candidate = candidates >= 0  # (V, K)
    seg = segments[np.where(valid_candidate, candidates, 0)]  # (V, K, 2, 2)
    start = seg[:, :, 0]
    edge = seg[:, :, 1] - start  # e = b − a, (V, K, 2)
    w = start - origins[:, None, :]  # a − o, (V, K, 2)
    # Ray o + t d meets segment a + s e where t = (w × e)/(d × e) and s = (w × d)/(d × e).
    w_cross_e = w[..., 0] * edge[..., 1] - w[..., 1] * edge[..., 0]  # (V, K), same for every ray
    dx = directions[..., 0][:, :, None]  # (V, R, 1)
    dz = directions[..., 1][:, :, None]
    denom = dx * edge[:, None, :, 1] - dz * edge[:, None, :, 0]  # d × e, (V, R, K)
    w_cross_d = w[:, None, :, 0] * dz - w[:, None, :, 1] * dx  # (V, R, K)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.reciprocal(denom, out=denom)  # one division, two products (rays ∥ segment: inf)
        s = np.multiply(w_cross_d, inv, out=w_cross_d)
        t = np.multiply(inv, w_cross_e[:, None, :], out=inv)
        hit = (s >= 0.0) & (s <= 1.0) & (t > MIN_HIT_DISTANCE) & (t <= max_range)
    if not valid_candidate.all():
        hit &= valid_candidate[:, None, :]
    t[~hit] = np.inf
    nearest = np.argmin(t, axis=2)  # (V, R)
    distances = np.take_along_axis(t, nearest[..., None], axis=2)[..., 0]
    index = np.take_along_axis(candidates, nearest, axis=1)  # candidate slot → segment index
    index = np.where(np.isfinite(distances), index, -1)
    return distances, index


def incidence_angle(directions: np.ndarray, segments: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Angle (rad, in [0, pi/2]) between each ray and the normal of the segment it hit.

    `directions` (..., 2) unit ray directions, `index` (...) segment indices from
    `cast_rays_indexed`; NaN where `index` is −1. Zero means the ray meets the surface head on
    (normal incidence), pi/2 that it grazes it.
    """
    directions = np.asarray(directions, dtype=float)
    index = np.asarray(index)
    seg = np.asarray(segments, dtype=float)[np.where(index >= 0, index, 0)]
    edge = seg[..., 1, :] - seg[..., 0, :]
    length = np.hypot(edge[..., 0], edge[..., 1])
    cross = directions[..., 0] * edge[..., 1] - directions[..., 1] * edge[..., 0]
    # |d × e| / |e| = |sin(angle between ray and segment)| = cos(incidence).
    cos_incidence = np.clip(np.abs(cross) / np.where(length > 0, length, 1.0), 0.0, 1.0)
    return np.where(index >= 0, np.arccos(cos_incidence), np.nan)


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point (P, 2) to the nearest of the segments (S, 2, 2): (P,).

    `inf` when there are no segments.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    result = np.full(points.shape[0], np.inf)
    if segments.shape[0] == 0:
        return result
    start = segments[:, 0]
    edge = segments[:, 1] - start
    length2 = np.maximum((edge ** 2).sum(axis=1), 1e-300)  # degenerate segments act as points
    step = max(1, CHUNK_ELEMENTS // segments.shape[0])
    for lo in range(0, points.shape[0], step):
        p = points[lo:lo + step, None, :]  # (P, 1, 2)
        rel = p - start[None]  # (P, S, 2)
        along = np.clip((rel[..., 0] * edge[:, 0] + rel[..., 1] * edge[:, 1]) / length2, 0.0, 1.0)
        gap_x = rel[..., 0] - along * edge[:, 0]
        gap_z = rel[..., 1] - along * edge[:, 1]
        result[lo:lo + step] = np.sqrt((gap_x ** 2 + gap_z ** 2).min(axis=1))
    return result


def vertical_crossings(x: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the vertical lines at abscissae `x` (P,) cross the segments (S, 2, 2).

    Returns `(depth (P, S), crosses (P, S) bool)`: `depth` is the crossing's z, meaningful only where
    `crosses`. A segment covers the half-open x interval [min, max), so a line through a vertex
    shared by two segments crosses exactly one of them (parity counts stay right); vertical
    segments are never crossed.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    a = segments[:, 0]
    b = segments[:, 1]
    x_lo = np.minimum(a[:, 0], b[:, 0])
    x_hi = np.maximum(a[:, 0], b[:, 0])
    crosses = (x[:, None] >= x_lo) & (x[:, None] < x_hi)
    span = np.where(x_hi > x_lo, b[:, 0] - a[:, 0], 1.0)
    depth = a[:, 1] + (x[:, None] - a[:, 0]) * ((b[:, 1] - a[:, 1]) / span)
    return depth, crosses
