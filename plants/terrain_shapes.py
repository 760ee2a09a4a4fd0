"""The shapes of the terrain kinds: each function draws one bed profile (x, depth) from a generator.

Every function here takes a `numpy.random.Generator` and keyword parameters already validated by
`plants.terrain_kinds` (the registry that documents them, checks their bounds and guarantees room
for the reference altitude), and returns two arrays: x (m, strictly increasing, from 0) and depth
(m, positive down). They are pure: the same generator state and parameters give the same profile.
Sources for each shape are in the registry and in docs/terrain.md.
"""

from __future__ import annotations

import math

import numpy as np

from . import terrain as paper

Profile = tuple[np.ndarray, np.ndarray]


# ------------------------------------------------------------------------------------ the paper's

def smooth(rng: np.random.Generator, *, length: float, mean_depth: float, relief: float,
           max_slope_deg: float, spacing: float, n_modes: int, wavelengths: tuple[float, float]) -> Profile:
    """The paper's smooth bed (plants.terrain.smooth), drawn exactly as a scenario draws it."""
    bed = paper.smooth(rng, length=length, mean_depth=mean_depth, relief=relief, max_slope_deg=max_slope_deg,
                       spacing=spacing, n_modes=n_modes, wavelengths=tuple(wavelengths))
    return np.array(bed.profile_x), np.array(bed.profile_depth)


def steep(rng: np.random.Generator, *, length: float, mean_depth: float, spacing: float, n_steps: int,
          step_height: tuple[float, float], cliff_slope_deg: tuple[float, float], max_offset: float,
          base_relief: float) -> Profile:
    """The paper's steep bed (plants.terrain.steep), drawn exactly as a scenario draws it."""
    bed = paper.steep(rng, length=length, mean_depth=mean_depth, spacing=spacing, n_steps=n_steps,
                      step_height=tuple(step_height), cliff_slope_deg=tuple(cliff_slope_deg),
                      max_offset=max_offset, base_relief=base_relief)
    return np.array(bed.profile_x), np.array(bed.profile_depth)


# ----------------------------------------------------------------------------------- vehicle scale

def ridge_field(rng: np.random.Generator, *, length: float, base_depth: float, n_ridges: int,
                height: tuple[float, float], width: tuple[float, float], base_relief: float,
                run_in: float, spacing: float) -> Profile:
    """Raised-cosine ridges of random height and base width on a gently rolling bed; where two ridges
    overlap the higher one wins (the envelope), so no point rises more than `height` max."""
    x = _grid(length, spacing)
    depth = _rolling(rng, x, base_depth, base_relief)
    heights = rng.uniform(*height, size=n_ridges)
    widths = rng.uniform(*width, size=n_ridges)
    centres = rng.uniform(run_in + widths / 2, np.maximum(run_in + widths / 2, length - widths / 2))
    u = np.abs(x[:, None] - centres) / (widths / 2)
    rise = np.where(u < 1.0, heights * 0.5 * (1.0 + np.cos(np.pi * np.minimum(u, 1.0))), 0.0)
    return x, depth - rise.max(axis=1, initial=0.0)


def canyon(rng: np.random.Generator, *, length: float, shelf_depth: float, n_canyons: int,
           incision: tuple[float, float], wall_slope_deg: tuple[float, float],
           floor_width: tuple[float, float], base_relief: float, run_in: float, spacing: float) -> Profile:
    """A shelf cut by `n_canyons` trapezoidal canyons (flat floor, straight walls) crossed at right
    angles; canyons only deepen the bed, and overlapping ones merge (the deeper cut wins)."""
    x = _grid(length, spacing)
    cuts = rng.uniform(*incision, size=n_canyons)
    runs = cuts / np.tan(np.radians(rng.uniform(*wall_slope_deg, size=n_canyons)))
    floors = rng.uniform(*floor_width, size=n_canyons)
    half = floors / 2 + runs
    centres = _spread(rng, n_canyons, run_in + half, length - half)
    corners = np.concatenate([centres - half, centres - floors / 2, centres + floors / 2, centres + half])
    x = _with_points(x, corners, length)
    depth = _rolling(rng, x, shelf_depth, base_relief)
    cut = np.clip((half - np.abs(x[:, None] - centres)) / runs, 0.0, 1.0) * cuts
    return x, depth + cut.max(axis=1, initial=0.0)


def shelf_break(rng: np.random.Generator, *, length: float, shelf_depth: float, shelf_slope_deg: float,
                slope_deg: tuple[float, float], break_at: tuple[float, float], rounding: float,
                ascending: bool, base_relief: float, spacing: float) -> Profile:
    """A gently inclined shelf that steepens at the shelf break into the slope; the slope's gradient
    turns from the shelf's to the slope's over `rounding` m (a raised-cosine change of gradient).
    `ascending`: the course runs the other way, from the slope up onto the shelf."""
    x = _grid(length, spacing)
    xb = rng.uniform(*break_at) * length
    g0, g1 = math.tan(math.radians(shelf_slope_deg)), math.tan(math.radians(rng.uniform(*slope_deg)))
    # Gradient g(s) rises from g0 to g1 over [xb - r/2, xb + r/2]; depth is its integral.
    s = np.clip((x - (xb - rounding / 2)) / max(rounding, 1e-9), 0.0, 1.0)
    ramp_integral = np.where(s > 0, rounding * (s / 2 - np.sin(np.pi * s) / (2 * np.pi)), 0.0)
    beyond = np.maximum(x - (xb + rounding / 2), 0.0)
    extra = (g1 - g0) * (ramp_integral + beyond)
    profile = g0 * x + extra
    if ascending:
        profile = profile[::-1]
    return x, _rolling(rng, x, shelf_depth, base_relief) + profile


def seamount(rng: np.random.Generator, *, length: float, base_depth: float, height: tuple[float, float],
             flank_slope_deg: tuple[float, float], summit_fraction: tuple[float, float],
             position: tuple[float, float], base_relief: float, run_in: float, spacing: float) -> Profile:
    """One rise with a (possibly flat) summit and raised-cosine flanks whose steepest gradient is the
    drawn flank slope; a mount too wide for the course is made steeper until it fits."""
    x = _grid(length, spacing)
    depth = _rolling(rng, x, base_depth, base_relief)
    h = rng.uniform(*height)
    flank = (math.pi / 2) * h / math.tan(math.radians(rng.uniform(*flank_slope_deg)))
    top = rng.uniform(*summit_fraction) * flank
    room = (length - run_in) / 2 * 0.95
    if flank + top / 2 > room:   # shrink both so the whole mount stands on the course
        shrink = room / (flank + top / 2)
        flank, top = flank * shrink, top * shrink
    half = top / 2 + flank
    centre = float(np.clip(rng.uniform(*position) * length, run_in + half, length - half))
    r = np.abs(x - centre)
    u = np.clip((r - top / 2) / flank, 0.0, 1.0)
    return x, depth - h * 0.5 * (1.0 + np.cos(np.pi * u))


def escarpment(rng: np.random.Generator, *, length: float, base_depth: float, n_cliffs: int,
               height: tuple[float, float], cliff_slope_deg: tuple[float, float], rising: bool,
               base_relief: float, run_in: float, spacing: float) -> Profile:
    """Level sea floor broken by `n_cliffs` straight, steep scarps, each rising (`rising`: the course
    meets the wall face on) or falling by a drawn height at a drawn slope; corners are vertices."""
    heights = rng.uniform(*height, size=n_cliffs)
    runs = heights / np.tan(np.radians(rng.uniform(*cliff_slope_deg, size=n_cliffs)))
    feet = _spread(rng, n_cliffs, np.full(n_cliffs, run_in), np.full(n_cliffs, length - runs.max() - run_in / 2))
    x = _with_points(_grid(length, spacing), np.concatenate([feet, feet + runs]), length)
    ramps = np.clip((x[:, None] - feet) / runs, 0.0, 1.0)
    step = (ramps * heights).sum(axis=1)
    return x, _rolling(rng, x, base_depth, base_relief) + (-step if rising else step)


def fractal(rng: np.random.Generator, *, length: float, mid_depth: float, relief: float, hurst: float,
            min_wavelength: float, spacing: float) -> Profile:
    """A fractional-Brownian profile by spectral synthesis (Voss 1985): Fourier amplitudes Gaussian
    with variance ∝ f^-(2H+1) for wavelengths from the profile's length down to `min_wavelength`,
    random phases, synthesised over twice the length (so the ends are not forced to meet) and
    scaled to a peak-to-peak `relief` centred on `mid_depth`."""
    x = _grid(length, spacing)
    n = 2 * (x.size - 1)                      # samples of the doubled, periodic profile
    f = np.fft.rfftfreq(n, d=spacing)         # cycles per metre
    keep = (f > 0) & (f <= 1.0 / min_wavelength)
    sigma = np.zeros_like(f)
    sigma[keep] = f[keep] ** (-(2 * hurst + 1) / 2)
    coefficients = sigma * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    shape = np.fft.irfft(coefficients, n)[: x.size]
    span = max(float(np.ptp(shape)), 1e-12)
    return x, mid_depth + relief * ((shape - (shape.max() + shape.min()) / 2) / span)


def stairs(rng: np.random.Generator, *, length: float, start_depth: float, n_steps: int,
           riser_height: tuple[float, float], riser_slope_deg: tuple[float, float], ascending: bool,
           base_relief: float, run_in: float, spacing: float) -> Profile:
    """Terraces: `n_steps` steep risers between level treads of random length, climbing
    (`ascending`) or descending from `start_depth`; each riser's corners are vertices."""
    heights = rng.uniform(*riser_height, size=n_steps)
    runs = heights / np.tan(np.radians(rng.uniform(*riser_slope_deg, size=n_steps)))
    treads = rng.uniform(0.5, 1.5, size=n_steps + 1)
    treads *= (length - run_in - runs.sum()) / treads.sum()
    feet = run_in + np.cumsum(treads[:-1]) + np.concatenate(([0.0], np.cumsum(runs)[:-1]))
    x = _with_points(_grid(length, spacing), np.concatenate([feet, feet + runs]), length)
    step = (np.clip((x[:, None] - feet) / runs, 0.0, 1.0) * heights).sum(axis=1)
    return x, _rolling(rng, x, start_depth, base_relief) + (-step if ascending else step)


# -------------------------------------------------------------------------------------- tank scale

def tank(rng: np.random.Generator, *, length: float, floor_depth: float, valley_depth: float,
         hill_top_depth: float, plate_slope_deg: float, roughness_amplitude: float,
         roughness_wavelength: float, wall_top_depth: float, jitter: float, spacing: float) -> Profile:
    """The section-7 tank layout (plants.terrain.tank, features scaled with the length, the wall
    too) with its plates folded into the profile: the bed is the top of whatever is solid at each x
    (`Terrain.top_depth`), sampled every `spacing` m, so the rough plate and the wall become part
    of the polyline (the wall's sides as steep as the sampling allows)."""
    layout = paper.tank(rng, length=length, floor_depth=floor_depth, valley_depth=valley_depth,
                        hill_top_depth=hill_top_depth, plate_slope_deg=plate_slope_deg,
                        roughness_amplitude=roughness_amplitude, roughness_wavelength=roughness_wavelength,
                        wall_x=26.5 * length / 30.0, wall_top_depth=wall_top_depth, jitter=jitter)
    # Sample between grid points too, so a vertex of a plate never sits exactly on a sample.
    x = _grid(length, spacing)
    return x, np.asarray(layout.top_depth(np.clip(x + spacing * 1e-3, 0.0, length)))


def tank_hills(rng: np.random.Generator, *, length: float, floor_depth: float, n_hills: int,
               hill_height: tuple[float, float], valley_depth: tuple[float, float],
               face_slope_deg: tuple[float, float], roughness_amplitude: float,
               roughness_wavelength: float, run_in: float, spacing: float) -> Profile:
    """A tank course of `n_hills` hills, each preceded by a valley below the floor: the valley and
    the hill's back are raised-cosine curves (the waterproof sheets of section 7), the face toward
    the carriage a straight plate at a drawn slope carrying sinusoidal roughness (the wood plates);
    a face too long for its hill's share of the course is made steeper until it fits."""
    slot = (length - run_in) / n_hills
    knots: list[tuple[float, float]] = [(0.0, floor_depth), (run_in, floor_depth)]
    faces = []
    for k in range(n_hills):
        start = run_in + k * slot
        h = rng.uniform(*hill_height)
        v = rng.uniform(*valley_depth)
        # A face too long for its share of the course is made steeper until it fits.
        run = min((h + v) / math.tan(math.radians(rng.uniform(*face_slope_deg))), 0.45 * slot)
        bottom = start + slot * rng.uniform(0.15, 0.25)
        foot = bottom + slot * 0.05
        crest = foot + run
        back = crest + (start + 0.95 * slot - crest) * rng.uniform(0.6, 1.0)
        faces.append(len(knots) + 1)          # the piece from `foot` to `crest`
        knots += [(bottom, floor_depth + v), (foot, floor_depth + v), (crest, floor_depth - h),
                  (back, floor_depth)]
    knots.append((length, floor_depth))
    x, depth = _blend(knots, spacing, set(faces))
    bumps = np.zeros(x.size)
    for piece in faces:   # a whole number of waves on each face, so the roughness meets its ends at 0
        start, end = knots[piece][0], knots[piece + 1][0]
        wave = (end - start) / max(1, round((end - start) / roughness_wavelength))
        on = (x > start) & (x < end)
        bumps[on] = roughness_amplitude * 0.5 * (1.0 - np.cos(2 * np.pi * (x[on] - start) / wave))
    return x, depth - bumps


def tank_walls(rng: np.random.Generator, *, length: float, floor_depth: float, n_walls: int,
               wall_height: tuple[float, float], wall_thickness: float, side_run: float,
               min_gap: float, run_in: float, spacing: float) -> Profile:
    """A level tank floor with `n_walls` thin vertical plates standing on it, like section 7's wall:
    each a flat top `wall_thickness` wide on sides `side_run` wide (the polyline cannot be vertical)."""
    width = wall_thickness + 2 * side_run
    feet = _spread(rng, n_walls, np.full(n_walls, run_in), np.full(n_walls, length - width - run_in / 2),
                   min_gap=min_gap + width)
    heights = rng.uniform(*wall_height, size=n_walls)
    corners = np.concatenate([feet, feet + side_run, feet + side_run + wall_thickness, feet + width])
    x = _with_points(_grid(length, spacing), corners, length)
    rise = np.zeros(x.size)
    for foot, h in zip(feet, heights):
        d = x - foot
        up = np.clip(d / side_run, 0.0, 1.0)
        down = np.clip((width - d) / side_run, 0.0, 1.0)
        rise = np.maximum(rise, h * np.minimum(up, down))
    return x, floor_depth - rise


# ------------------------------------------------------------------------------------------ helpers

def _grid(length: float, spacing: float) -> np.ndarray:
    return np.linspace(0.0, length, int(round(length / spacing)) + 1)


def _with_points(x: np.ndarray, points: np.ndarray, length: float) -> np.ndarray:
    """`x` with `points` (corners of the shape) inserted, kept within [0, length]."""
    return np.unique(np.concatenate((x, np.clip(points, 0.0, length))))


def _rolling(rng: np.random.Generator, x: np.ndarray, depth: float, relief: float) -> np.ndarray:
    """A gently rolling bed around `depth`: the paper's smooth bed with peak-to-peak `relief` at most
    (slopes under 4°), interpolated on `x`; flat at `depth` when `relief` is 0 (no draw then)."""
    if relief <= 0.0:
        return np.full(x.size, float(depth))
    length = float(x[-1])
    base = paper.smooth(rng, length=length, mean_depth=depth, relief=relief, max_slope_deg=4.0,
                        spacing=min(2.5, length / 4), wavelengths=(max(20.0, length / 50), max(40.0, length / 2)))
    return np.asarray(base.bed_depth(x))


def _spread(rng: np.random.Generator, n: int, low: np.ndarray, high: np.ndarray,
            min_gap: float = 0.0) -> np.ndarray:
    """`n` sorted positions, the k-th in its own equal share of [low, high] (so features do not pile
    up), drawn uniformly within the share less `min_gap`."""
    lo, hi = float(np.max(low)), float(np.min(high))
    hi = max(hi, lo)
    share = (hi - lo) / n
    starts = lo + share * np.arange(n)
    return starts + rng.uniform(0.0, 1.0, size=n) * max(share - min_gap, 0.0)


def _blend(knots: list[tuple[float, float]], spacing: float, linear: set[int]) -> Profile:
    """A profile through `knots` joined by raised-cosine blends (zero slope at each knot), except
    the pieces in `linear` (piece i joins knot i to i + 1), which are straight."""
    kx = np.array([k[0] for k in knots])
    kz = np.array([k[1] for k in knots])
    x = np.unique(np.concatenate((np.arange(kx[0], kx[-1], spacing), kx)))
    i = np.clip(np.searchsorted(kx, x, side="right") - 1, 0, kx.size - 2)
    u = (x - kx[i]) / (kx[i + 1] - kx[i])
    blend = np.where(np.isin(i, list(linear)), u, 0.5 - 0.5 * np.cos(np.pi * u))
    return x, kz[i] + (kz[i + 1] - kz[i]) * blend
