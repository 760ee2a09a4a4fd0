"""Echo-sounder benchmark: vectorised ray casting against a plain-Python loop."""

from __future__ import annotations

import math

import numpy as np
from common import best_time, row

from aop.plants.geometry import cast_ray_reference, cast_rays, direction_from_angle
from aop.plants.terrain import steep

N_VEHICLES = 100
BEAM_ANGLES = np.radians([0.0, 30.0, 60.0, 90.0])  # Fig. 3
RAYS_PER_BEAM = 7
HALF_WIDTH = math.radians(5.0)
MAX_RANGE = 50.0


def setup(n_vehicles: int):
    """A steep terrain (a few hundred segments) and n vehicles 10–20 m above it along its length."""
    terrain = steep(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    x = np.linspace(20.0, 980.0, n_vehicles)
    z = terrain.bed_depth(x) - rng.uniform(10.0, 20.0, n_vehicles)
    pitch = rng.uniform(-0.2, 0.2, n_vehicles)
    spread = np.linspace(-HALF_WIDTH, HALF_WIDTH, RAYS_PER_BEAM)
    angles = (pitch[:, None, None] + BEAM_ANGLES[None, :, None] + spread).reshape(n_vehicles, -1)
    return np.column_stack((x, z)), direction_from_angle(angles), terrain.segments


def loop_cast(origins, directions, segments, max_range) -> list[list[float]]:
    """The anchor: every ray against every segment in plain Python."""
    seg = segments.tolist()
    return [[cast_ray_reference(origin, ray, seg, max_range) for ray in rays]
            for origin, rays in zip(origins.tolist(), directions.tolist())]


def benchmarks(quick: bool) -> list[dict]:
    """Rows: sonar.raycast (rays/s for 4 beams × 7 rays × 100 vehicles) vs a plain-Python loop."""
    origins, directions, segments = setup(N_VEHICLES)
    n_rays = directions.shape[0] * directions.shape[1]
    ours = n_rays / best_time(lambda: cast_rays(origins, directions, segments, MAX_RANGE), 3 if quick else 10)
    subset = 3 if quick else 20  # the loop is slow: time it on a few vehicles, per ray
    loop = subset * directions.shape[1] / best_time(
        lambda: loop_cast(origins[:subset], directions[:subset], segments, MAX_RANGE), 1 if quick else 2)
    return [row("sonar.raycast", ours, "rays/s",
                f"plain-Python loop over rays and {segments.shape[0]} segments", loop)]
