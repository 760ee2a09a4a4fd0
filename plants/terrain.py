"""The sea bed: a polyline profile plus optional obstacle polygons, with vectorised clearance queries.

Coordinates are the world's vertical plane: x forward (m), z depth positive downwards (m). The bed
is the polyline through (x_i, depth_i), x strictly increasing, and continues flat beyond its two ends
(`EXTENSION_M` on each side), so `bed_depth` and ray casting agree everywhere. Obstacles (walls,
plates) are closed polygons; solid means below the bed or inside an obstacle. An optional `ceiling`
is a horizontal reflector at a fixed depth, seen by the echo sounders. By default it is the sea
surface: not solid and not part of clearance (a vehicle may surface). With `ceiling_solid` it is a
wall (the tank's far side): solid above it, part of `distance`/`clearance`, and a point above it has
a negative `altitude` (a penetration), so reaching it is a collision.

The generators `smooth`, `steep` and `tank` build the terrains of the paper's simulations (Figs. 5
and 8) and of its tank experiments (section 7); see docs/plants.md.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from .errors import InputError
from .geometry import CHUNK_ELEMENTS, point_segment_distance, vertical_crossings

# How far (m) the bed continues flat beyond each end of its profile.
EXTENSION_M = 10_000.0

# Segment owners: obstacle k owns its edges as k ≥ 0; the bed and the ceiling have these tags.
BED = -1
CEILING = -2

CSV_HEADER = "x,depth"


@dataclass(frozen=True, eq=False)
class Terrain:
    """An immutable terrain: bed profile, obstacle polygons, optional ceiling, all as numpy arrays.

    `profile_x`, `profile_depth`: the bed's vertices (m), x strictly increasing, all finite, at least
    two. `obstacles`: polygons, each an (N ≥ 3, 2) array of (x, z) vertices, closed implicitly.
    `ceiling`: depth of a horizontal reflector above everything, or None. `ceiling_solid`: the
    ceiling is a wall (the tank's far side), not the sea surface: everything above it is solid and
    the clearance queries include it (needs a ceiling). Raises ValueError on a malformed argument
    (use `from_csv` for user files; it raises InputError).

    Derived, read-only: `segments` (S, 2, 2) every reflecting segment (bed with its flat extensions,
    obstacle edges, ceiling), `owner` (S,) which part each segment belongs to (BED, CEILING or the
    obstacle's index), `solid_segments` the bed and obstacle segments only (the surfaces below
    the water; a solid ceiling is handled on its own by `is_solid`, `altitude` and `distance`).
    """

    profile_x: np.ndarray
    profile_depth: np.ndarray
    obstacles: tuple[np.ndarray, ...] = ()
    ceiling: float | None = None
    name: str = "terrain"
    ceiling_solid: bool = False
    segments: np.ndarray = field(init=False, repr=False)
    owner: np.ndarray = field(init=False, repr=False)
    solid_segments: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        x = _frozen(np.asarray(self.profile_x, dtype=float).reshape(-1))
        depth = _frozen(np.asarray(self.profile_depth, dtype=float).reshape(-1))
        if x.size < 2 or x.size != depth.size:
            raise ValueError("a terrain needs at least two (x, depth) vertices of equal count")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(depth))):
            raise ValueError("terrain vertices must be finite")
        if np.any(np.diff(x) <= 0):
            raise ValueError("terrain x must be strictly increasing")
        polygons = tuple(_frozen(np.asarray(p, dtype=float).reshape(-1, 2)) for p in self.obstacles)
        for k, polygon in enumerate(polygons):
            if polygon.shape[0] < 3 or not np.all(np.isfinite(polygon)):
                raise ValueError(f"obstacle {k} needs at least three finite vertices")
        if self.ceiling is not None and not math.isfinite(self.ceiling):
            raise ValueError("ceiling must be finite or None")
        if self.ceiling_solid and self.ceiling is None:
            raise ValueError("a solid ceiling needs a ceiling depth")
        object.__setattr__(self, "ceiling_solid", bool(self.ceiling_solid))
        object.__setattr__(self, "profile_x", x)
        object.__setattr__(self, "profile_depth", depth)
        object.__setattr__(self, "obstacles", polygons)

        bed_x = np.concatenate(([x[0] - EXTENSION_M], x, [x[-1] + EXTENSION_M]))
        bed_z = np.concatenate(([depth[0]], depth, [depth[-1]]))
        bed_points = np.stack((bed_x, bed_z), axis=1)
        parts = [np.stack((bed_points[:-1], bed_points[1:]), axis=1)]
        owners = [np.full(bed_x.size - 1, BED)]
        for k, polygon in enumerate(polygons):
            parts.append(np.stack((polygon, np.roll(polygon, -1, axis=0)), axis=1))
            owners.append(np.full(polygon.shape[0], k))
        solid = np.concatenate(parts)
        if self.ceiling is not None:
            c = float(self.ceiling)
            parts.append(np.array([[[bed_x[0], c], [bed_x[-1], c]]]))
            owners.append(np.array([CEILING]))
        object.__setattr__(self, "segments", _frozen(np.concatenate(parts)))
        object.__setattr__(self, "owner", _frozen(np.concatenate(owners)))
        object.__setattr__(self, "solid_segments", _frozen(solid))
        # Obstacle edges grouped by polygon, for the per-polygon parity (inside) test.
        starts = np.cumsum([0] + [p.shape[0] for p in polygons[:-1]]) if polygons else np.zeros(0)
        object.__setattr__(self, "_obstacle_segments", _frozen(solid[bed_x.size - 1:]))
        object.__setattr__(self, "_obstacle_starts", _frozen(np.asarray(starts, dtype=np.intp)))

    # ----------------------------------------------------------------------------------- queries

    @property
    def x_range(self) -> tuple[float, float]:
        """The first and last x of the bed profile (m)."""
        return float(self.profile_x[0]), float(self.profile_x[-1])

    def bed_depth(self, x: np.ndarray | float) -> np.ndarray:
        """Depth (m, positive down) of the bed profile at `x`, flat beyond the profile's ends.

        Obstacles are ignored; see `top_depth` for the shallowest solid surface.
        """
        return np.interp(np.asarray(x, dtype=float), self.profile_x, self.profile_depth)

    def top_depth(self, x: np.ndarray | float) -> np.ndarray:
        """Depth of the shallowest solid surface (bed or obstacle) on the vertical line at `x`."""
        x = np.asarray(x, dtype=float)
        out = np.empty(x.size)
        for lo, hi in _chunks(x.size, self.solid_segments.shape[0]):
            depth, crosses = vertical_crossings(x.reshape(-1)[lo:hi], self.solid_segments)
            out[lo:hi] = np.where(crosses, depth, np.inf).min(axis=1)
        return out.reshape(x.shape)

    def is_solid(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """True where the point (x, z) lies below the bed or inside an obstacle polygon.

        With `ceiling_solid`, points above the ceiling (z < ceiling) are solid too. Points exactly on
        the bed or the ceiling count as not solid; `x` and `z` broadcast together.
        """
        x, z = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
        solid = z > self.bed_depth(x)
        if self.ceiling_solid:
            solid = solid | (z < self.ceiling)
        if not self.obstacles:
            return solid
        flat_x, flat_z = x.reshape(-1), z.reshape(-1)
        inside = np.zeros(flat_x.size, dtype=bool)
        for lo, hi in _chunks(flat_x.size, self._obstacle_segments.shape[0]):
            depth, crosses = vertical_crossings(flat_x[lo:hi], self._obstacle_segments)
            below = (crosses & (depth > flat_z[lo:hi, None])).astype(np.int32)
            # Even–odd rule per polygon: an odd count of edges below the point means inside.
            counts = np.add.reduceat(below, self._obstacle_starts, axis=1)
            inside[lo:hi] = np.any(counts % 2 == 1, axis=1)
        return solid | inside.reshape(x.shape)

    def altitude(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """Vertical clearance (m) below each point (x, z), obstacles included.

        For a point in water: the distance straight down (+z) to the first solid surface it meets —
        the bed, or the top of a wall or plate standing under the point; obstacles above the point
        do not count. For a point inside solid (below the bed or inside an obstacle): minus the
        distance straight up to the nearest surface, so a negative altitude is a penetration.
        Without obstacles this is `bed_depth(x) − z`. With `ceiling_solid`, a point above the
        ceiling has altitude `z − ceiling` (< 0: how far it has gone through the wall); the ceiling
        never limits the clearance *below* a point in water. `x` and `z` broadcast together.
        """
        x, z = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
        solid = self.is_solid(x, z).reshape(-1)
        flat_x, flat_z = x.reshape(-1), z.reshape(-1)
        out = np.empty(flat_x.size)
        for lo, hi in _chunks(flat_x.size, self.solid_segments.shape[0]):
            depth, crosses = vertical_crossings(flat_x[lo:hi], self.solid_segments)
            gap = depth - flat_z[lo:hi, None]  # > 0: surface below the point
            down = np.where(crosses & (gap >= 0), gap, np.inf).min(axis=1)
            up = np.where(crosses & (gap <= 0), -gap, np.inf).min(axis=1)
            out[lo:hi] = np.where(solid[lo:hi], -up, down)
        if self.ceiling_solid:
            above = flat_z < self.ceiling
            out[above] = flat_z[above] - self.ceiling
        return out.reshape(x.shape)

    def distance(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """Euclidean distance (m) from each point to the nearest bed or obstacle segment.

        Unsigned (see `clearance` for the signed version); the ceiling is included only when it is
        solid (`ceiling_solid`), as the distance |z − ceiling| to the horizontal wall.
        """
        x, z = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
        points = np.stack((x.reshape(-1), z.reshape(-1)), axis=1)
        d = point_segment_distance(points, self.solid_segments).reshape(x.shape)
        if self.ceiling_solid:
            d = np.minimum(d, np.abs(z - self.ceiling))
        return d

    def clearance(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """Signed distance (m) to the nearest solid surface: positive in water, negative in solid."""
        d = self.distance(x, z)
        return np.where(self.is_solid(x, z), -d, d)

    def slopes_deg(self) -> np.ndarray:
        """Absolute slope (degrees from horizontal) of each segment of the bed profile."""
        return np.degrees(np.arctan(np.abs(np.diff(self.profile_depth) / np.diff(self.profile_x))))

    @property
    def surface(self) -> float | None:
        """The depth of the sea surface a plant floats at: the ceiling when it is not solid, else None."""
        return None if self.ceiling is None or self.ceiling_solid else float(self.ceiling)

    def with_ceiling(self, depth: float | None, solid: bool = False) -> "Terrain":
        """The same bed and obstacles under another ceiling: the sea surface (`solid` False) or a wall
        (the tank's side) at `depth`, or none (`depth` None)."""
        return Terrain(self.profile_x, self.profile_depth, self.obstacles, ceiling=depth, name=self.name,
                       ceiling_solid=solid)

    # ---------------------------------------------------------------------------------------- CSV

    @classmethod
    def from_csv(cls, path: str | PathLike[str], ceiling: float | None = None) -> "Terrain":
        """Load a bed profile from a CSV file: header `x,depth`, then one `x,depth` row a line.

        Values are metres, x strictly increasing, depth positive downwards and ≥ 0 (a negative depth
        would put the bed above the sea surface), all finite, at least two rows; blank lines are
        skipped. Raises InputError(path, line, message) naming the first offending line (line 0
        when the file cannot be read at all).
        """
        path_text = str(path)
        try:
            raw = Path(path).read_bytes()
        except OSError as exc:
            raise InputError(path_text, 0, f"cannot read the terrain file: {exc.strerror or exc}") from None
        text = _decode_text(raw, path_text)
        lines = text.splitlines()
        if not any(line.strip() for line in lines):
            raise InputError(path_text, 1, f"the terrain file is empty; expected a header line "
                                           f"'{CSV_HEADER}' and at least two rows")
        header_no = next(i for i, line in enumerate(lines, start=1) if line.strip())
        header = [cell.strip() for cell in lines[header_no - 1].lstrip("\ufeff").split(",")]
        if header != ["x", "depth"]:
            raise InputError(path_text, header_no, f"expected the header '{CSV_HEADER}', "
                                                   f"got '{lines[header_no - 1].strip()}'")
        xs: list[float] = []
        depths: list[float] = []
        for number, line in enumerate(lines[header_no:], start=header_no + 1):
            if not line.strip():
                continue
            cells = line.split(",")
            if len(cells) != 2:
                raise InputError(path_text, number, f"expected 2 columns (x,depth), got {len(cells)}")
            x = _parse_number(cells[0], "x", path_text, number)
            depth = _parse_number(cells[1], "depth", path_text, number)
            if depth < 0:
                raise InputError(path_text, number, f"depth must be >= 0 (positive downwards), got {depth:g}")
            if xs and x <= xs[-1]:
                raise InputError(path_text, number, f"x must be strictly increasing: {x:g} follows {xs[-1]:g}")
            xs.append(x)
            depths.append(depth)
        if len(xs) < 2:
            raise InputError(path_text, len(lines), f"a terrain needs at least 2 rows, got {len(xs)}")
        return cls(np.array(xs), np.array(depths), ceiling=ceiling, name=Path(path).stem)

    def to_csv(self, path: str | PathLike[str], drop_obstacles: bool = False) -> None:
        """Write the bed profile in the format `from_csv` reads (floats round-trip exactly).

        The CSV format holds only the bed: a terrain with obstacles raises ValueError unless
        `drop_obstacles` is True. The ceiling is not written either.
        """
        if self.obstacles and not drop_obstacles:
            raise ValueError("the CSV format holds only the bed; pass drop_obstacles=True to write it")
        rows = [CSV_HEADER] + [f"{x!r},{d!r}" for x, d in zip(self.profile_x.tolist(),
                                                               self.profile_depth.tolist())]
        Path(path).write_text("\n".join(rows) + "\n", encoding="utf-8")


# ------------------------------------------------------------------------------------- generators

def _check(generator: str, name: str, value, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, high_open: bool = False, integer: bool = False) -> float:
    """`value` as a float, or ValueError naming the generator's parameter `name` and its bound.

    The generators call this up front, so a bad parameter (a negative or zero length, a NaN) is a
    one-line message instead of numpy RuntimeWarnings and an error from deep inside the build."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral if integer else numbers.Real):
        kind = "an integer" if integer else "a number"
        raise ValueError(f"{generator}: {name} must be {kind}, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{generator}: {name} must be a finite number, got {value!r}")
    if low is not None and (value <= low if low_open else value < low):
        bound = f"greater than {low:g}" if low_open else f"at least {low:g}"
        bound = "positive" if (low == 0 and low_open) else bound
        raise ValueError(f"{generator}: {name} must be {bound}, got {value!r}")
    if high is not None and (value >= high if high_open else value > high):
        bound = f"less than {high:g}" if high_open else f"at most {high:g}"
        raise ValueError(f"{generator}: {name} must be {bound}, got {value!r}")
    return value


def _check_range(generator: str, name: str, pair, *, low: float, high: float | None = None,
                 low_open: bool = False, high_open: bool = False) -> None:
    """A (min, max) pair parameter: two numbers within the bounds, min <= max."""
    if not isinstance(pair, (tuple, list)) or len(pair) != 2:
        raise ValueError(f"{generator}: {name} must be a pair (min, max), got {pair!r}")
    for which, value in zip(("min", "max"), pair):
        _check(generator, f"{name} {which}", value, low=low, high=high, low_open=low_open,
               high_open=high_open)
    if pair[0] > pair[1]:
        raise ValueError(f"{generator}: {name} must be (min, max) with min <= max, got {tuple(pair)!r}")


def _check_length_spacing(generator: str, length, spacing) -> None:
    _check(generator, "length", length, low=0.0, low_open=True)
    _check(generator, "spacing", spacing, low=0.0, low_open=True)
    if spacing > length:
        raise ValueError(f"{generator}: spacing must not exceed length, got spacing {spacing!r} "
                         f"and length {length!r}")

def smooth(rng: np.random.Generator, length: float = 1000.0, mean_depth: float = 60.0,
           relief: float = 24.0, max_slope_deg: float = 8.0, spacing: float = 2.5,
           n_modes: int = 6, wavelengths: tuple[float, float] = (80.0, 600.0)) -> Terrain:
    """A gentle sea bed for the smooth case of Figs. 5 and 8: a sum of random sinusoids.

    `n_modes` sinusoids with wavelengths drawn log-uniformly in `wavelengths` (m) and random phases
    and weights are scaled so the bed's peak-to-peak relief is `relief` (m) around `mean_depth`,
    unless that would make a segment steeper than `max_slope_deg`, in which case the slope bound
    wins. Vertices every `spacing` m over [0, length]. ValueError names a bad parameter.
    """
    _check_length_spacing("smooth", length, spacing)
    _check("smooth", "mean_depth", mean_depth)
    _check("smooth", "relief", relief, low=0.0)
    _check("smooth", "max_slope_deg", max_slope_deg, low=0.0, high=90.0, low_open=True, high_open=True)
    _check("smooth", "n_modes", n_modes, low=1, integer=True)
    _check_range("smooth", "wavelengths", wavelengths, low=0.0, low_open=True)
    x = np.linspace(0.0, length, int(round(length / spacing)) + 1)
    wavelength = np.exp(rng.uniform(*np.log(wavelengths), size=n_modes))
    phase = rng.uniform(0.0, 2 * np.pi, size=n_modes)
    weight = rng.uniform(0.3, 1.0, size=n_modes) * wavelength / wavelength.max()
    shape = (weight * np.sin(2 * np.pi * x[:, None] / wavelength + phase)).sum(axis=1)
    shape -= shape.mean()
    scale = relief / max(np.ptp(shape), 1e-12)
    steepest = np.abs(np.diff(shape) / np.diff(x)).max()
    scale = min(scale, math.tan(math.radians(max_slope_deg)) / max(steepest, 1e-12))
    return Terrain(x, mean_depth + scale * shape, ceiling=0.0, name="smooth")


def steep(rng: np.random.Generator, length: float = 1000.0, mean_depth: float = 60.0,
          spacing: float = 5.0, n_steps: int = 10, step_height: tuple[float, float] = (6.0, 20.0),
          cliff_slope_deg: tuple[float, float] = (60.0, 85.0), max_offset: float = 25.0,
          base_relief: float = 8.0) -> Terrain:
    """A steep, abrupt sea bed for the steep case of Figs. 5 and 8: cliffs and steps on a rolling bed.

    A gentle base (as `smooth`, relief `base_relief`) carries `n_steps` cliffs placed at random in
    the middle 80 % of [0, length], at least 3 % of the length apart. Each cliff changes the depth
    by a height drawn in `step_height` (m) at a slope drawn in `cliff_slope_deg` (up to near
    vertical). Its sign is random, except that the cumulative offset is kept within ±`max_offset` m
    of `mean_depth` (a cliff that would leave the band goes the other way). The cliffs' corners are
    vertices of the profile, so the polyline holds them exactly. ValueError names a bad parameter;
    `n_steps` is at most 26, the most cliffs 3 % of the length apart that fit in the middle 80 %.
    """
    _check_length_spacing("steep", length, spacing)
    _check("steep", "mean_depth", mean_depth)
    _check("steep", "n_steps", n_steps, low=0, high=26, integer=True)
    _check_range("steep", "step_height", step_height, low=0.0)
    _check_range("steep", "cliff_slope_deg", cliff_slope_deg, low=0.0, high=90.0, low_open=True,
                 high_open=True)
    _check("steep", "max_offset", max_offset, low=0.0)
    _check("steep", "base_relief", base_relief, low=0.0)
    base = smooth(rng, length, mean_depth, relief=base_relief, max_slope_deg=6.0, spacing=spacing)
    min_gap = 0.03 * length
    positions = np.sort(rng.uniform(0.1 * length, 0.9 * length - min_gap * n_steps, size=n_steps))
    positions = positions + min_gap * np.arange(n_steps)
    heights = rng.uniform(*step_height, size=n_steps)
    runs = heights / np.tan(np.radians(rng.uniform(*cliff_slope_deg, size=n_steps)))
    signs = np.where(rng.uniform(size=n_steps) < 0.5, -1.0, 1.0)
    offset = 0.0
    for k in range(n_steps):  # sequential by nature: each cliff's sign depends on the offset so far
        if abs(offset + signs[k] * heights[k]) > max_offset:
            signs[k] = -signs[k]
        offset += signs[k] * heights[k]
    corners = np.concatenate((positions, positions + runs))
    x = np.unique(np.round(np.concatenate((base.profile_x, corners)), 9))
    ramps = np.clip((x[:, None] - positions) / runs, 0.0, 1.0)  # 0 before a cliff, 1 after
    depth = base.bed_depth(x) + (ramps * signs * heights).sum(axis=1)
    return Terrain(x, depth, ceiling=0.0, name="steep")


def tank(rng: np.random.Generator | None = None, length: float = 30.0, floor_depth: float = 10.0,
         valley_depth: float = 12.0, hill_top_depth: float = 6.2, plate_slope_deg: float = 66.0,
         roughness_amplitude: float = 0.08, roughness_wavelength: float = 0.4,
         wall_x: float = 26.5, wall_top_depth: float = 6.8, jitter: float = 0.1) -> Terrain:
    """The section-7 tank scenario, in the tank's frame: x west→east, z north→south (m).

    z = 0 is the tank's north side (the `ceiling`, what the upward sounder of configuration 1
    sees): a wall the carriage cannot pass, so the ceiling is solid (`ceiling_solid`) and reaching
    it is a collision. The scenario's "sea bed" lies on the south side at larger z. Along x: a flat floor at
    `floor_depth`, a low curved hill (a water-proof sheet), a curved valley down to `valley_depth`,
    then the highest hill: its west face a wood plate at `plate_slope_deg` covered with sinusoidal
    roughness (`roughness_amplitude`, `roughness_wavelength`, m), rising to `hill_top_depth`; its
    east side falls back to the floor, where a vertical wall (a plate 0.1 m thick) stands at
    `wall_x` up to `wall_top_depth`. A carriage at the paper's 3 m reference altitude over the floor
    (z = 7) faces the plate as it enters the valley, so a pure terrain follower meets the highest
    hill head on (test 1). With `rng`, feature positions and heights are jittered by up to
    ±`jitter` m; without, the layout is the nominal one. ValueError names a bad parameter.
    """
    _check("tank", "length", length, low=0.0, low_open=True)
    for name, value in (("floor_depth", floor_depth), ("valley_depth", valley_depth),
                        ("hill_top_depth", hill_top_depth), ("wall_x", wall_x),
                        ("wall_top_depth", wall_top_depth)):
        _check("tank", name, value)
    _check("tank", "plate_slope_deg", plate_slope_deg, low=0.0, high=90.0, low_open=True, high_open=True)
    _check("tank", "roughness_amplitude", roughness_amplitude, low=0.0)
    _check("tank", "roughness_wavelength", roughness_wavelength, low=0.0, low_open=True)
    _check("tank", "jitter", jitter, low=0.0)
    def j() -> float:
        return float(rng.uniform(-jitter, jitter)) if rng is not None else 0.0

    plate_top_x = 19.0 * length / 30.0 + j()
    top = hill_top_depth + j()
    plate_run = (valley_depth - top) / math.tan(math.radians(plate_slope_deg))
    plate_foot_x = plate_top_x - plate_run
    # Bed profile: (x, depth) knots of curved pieces joined by raised-cosine blends.
    s = length / 30.0
    knots = [(0.0, floor_depth), (6.0 * s, floor_depth), (8.0 * s + j(), floor_depth - 1.5 + j()),
             (10.0 * s, floor_depth), (13.0 * s + j(), valley_depth), (plate_foot_x, valley_depth),
             (plate_top_x, top), (20.5 * s, top - 0.3), (24.5 * s, floor_depth - 0.5),
             (length, floor_depth - 0.5)]
    face = 5  # the piece from the plate's foot to the hill top is straight: the plate lies on it
    x, depth = _cosine_blend(knots, spacing=0.1, linear_pieces={face})
    # The plate: lies on the hill's west face; its exposed side carries the sinusoidal roughness.
    plate = _rough_plate((plate_foot_x, valley_depth), (plate_top_x, top),
                         roughness_amplitude, roughness_wavelength, thickness=0.05, embed=0.15)
    wall_base = float(np.interp(wall_x, x, depth)) + 0.2  # embedded a little in the bed
    wall = np.array([[wall_x, wall_base], [wall_x + 0.1, wall_base],
                     [wall_x + 0.1, wall_top_depth], [wall_x, wall_top_depth]])
    return Terrain(x, depth, obstacles=(plate, wall), ceiling=0.0, name="tank", ceiling_solid=True)


# --------------------------------------------------------------------------------------- helpers

def _cosine_blend(knots: list[tuple[float, float]], spacing: float,
                  linear_pieces: frozenset[int] | set[int] = frozenset()) -> tuple[np.ndarray, np.ndarray]:
    """A profile through `knots` joined by raised-cosine blends (zero slope at each knot), except
    the pieces listed in `linear_pieces` (piece i joins knot i to i + 1), which are straight;
    sampled every `spacing` m and at every knot."""
    kx = np.array([k[0] for k in knots])
    kz = np.array([k[1] for k in knots])
    x = np.unique(np.concatenate((np.arange(kx[0], kx[-1], spacing), kx)))
    i = np.clip(np.searchsorted(kx, x, side="right") - 1, 0, kx.size - 2)
    u = (x - kx[i]) / (kx[i + 1] - kx[i])
    blend = np.where(np.isin(i, list(linear_pieces)), u, 0.5 - 0.5 * np.cos(np.pi * u))
    return x, kz[i] + (kz[i + 1] - kz[i]) * blend


def _rough_plate(foot: tuple[float, float], head: tuple[float, float], amplitude: float,
                 wavelength: float, thickness: float, embed: float) -> np.ndarray:
    """A plate from `foot` to `head` (x, z) as a polygon: its upper side (toward −z) offset by
    `thickness` plus a sinusoid of `amplitude` and `wavelength`, its lower side `embed` below the
    line, so it sits into the bed it lies on."""
    p0, p1 = np.asarray(foot, float), np.asarray(head, float)
    along = p1 - p0
    length = float(np.hypot(*along))
    unit = along / length
    normal = np.array([unit[1], -unit[0]])  # points up (−z) and back toward the foot side
    if normal[1] > 0:
        normal = -normal
    s = np.linspace(0.0, length, max(8, int(math.ceil(8 * length / wavelength))) + 1)
    lift = thickness + amplitude * (1.0 - np.cos(2 * np.pi * s / wavelength)) / 2.0
    upper = p0 + s[:, None] * unit + lift[:, None] * normal
    lower = p0 + s[::-1, None] * unit - embed * normal
    return np.concatenate((upper, lower))


def _decode_text(raw: bytes, path: str) -> str:
    """The file's text as UTF-8, or InputError at the line of the first byte that is not text."""
    bad = raw.find(b"\x00")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = exc.start if bad < 0 else min(bad, exc.start)
        text = None
    if bad >= 0:
        line = raw.count(b"\n", 0, bad) + 1
        raise InputError(path, line, "the terrain file is binary or not UTF-8 text; expected a CSV "
                                     f"with the header '{CSV_HEADER}'")
    return text


def _parse_number(cell: str, column: str, path: str, line: int) -> float:
    """`cell` as a finite float, or InputError naming the column."""
    try:
        value = float(cell.strip())
    except ValueError:
        raise InputError(path, line, f"{column} is not a number: '{cell.strip()}'") from None
    if not math.isfinite(value):
        raise InputError(path, line, f"{column} must be finite, got '{cell.strip()}'")
    return value


def _chunks(n_points: int, n_segments: int):
    """(lo, hi) slices of the points so a (points × segments) temporary stays small."""
    step = max(1, CHUNK_ELEMENTS // max(1, n_segments))
    return [(lo, min(n_points, lo + step)) for lo in range(0, n_points, step)] or [(0, 0)]


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy of `a` (the terrain is immutable, its arrays too)."""
    a = np.array(a)
    a.flags.writeable = False
    return a
