"""Metrics of a run: pure numpy functions over a recorded trajectory and the maneuver-state log.

A trajectory is a set of equally long 1-D arrays sampled at non-decreasing times `t` (s): forward
position `x` (m), depth `z` (m, positive downwards), pitch `pitch_rad` (rad, nose up positive). The
terrain enters through two callables so that this module does not depend on the terrain model:

- `altitude(x, z)`: the vertical clearance, depth of the bed below the point minus the point's depth
  (m; ≤ 0 means at or under the bed);
- `distance(x, z)`: the Euclidean distance from the point to the nearest point of the bed or of an
  obstacle (m).

Both take arrays of points and return an array of the same shape (a scalar-only callable also works,
more slowly). The maneuver-state log is a sequence of state names (`"q0"`, ...) with the times at
which each was entered. docs/metrics.md defines every metric and justifies the fluttering measure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Clearance = Callable[[NDArray[np.float64], NDArray[np.float64]], ArrayLike]

DEFAULT_MIN_SWING_RAD = float(np.deg2rad(1.0))
"""Pitch reversals smaller than 1° are sensor noise or autopilot ripple, not fluttering."""


def collision(t: ArrayLike, x: ArrayLike, z: ArrayLike, altitude: Clearance, distance: Clearance,
              hull_radius_m: float = 0.0) -> tuple[bool, float | None]:
    """Whether and when the vehicle reaches the bed or an obstacle: `(collided, time_s)`.

    A sample collides when `distance(x, z) <= hull_radius_m` or `altitude(x, z) <= 0`. The time is
    the first colliding sample's, refined by linear interpolation of the clearance margin
    `min(distance - hull_radius_m, altitude)` from the sample before it; `(False, None)` when no
    sample collides.
    """
    t, x, z = _samples(t, x, z)
    _check_times(t)
    if hull_radius_m < 0:
        raise ValueError(f"hull_radius_m must be at least 0, got {hull_radius_m}")
    margin = np.minimum(_clearance(distance, x, z) - hull_radius_m, _clearance(altitude, x, z))
    hits = np.flatnonzero(margin <= 0.0)
    if hits.size == 0:
        return False, None
    first = int(hits[0])
    if first == 0:
        return True, float(t[0])
    before, after = margin[first - 1], margin[first]
    fraction = before / (before - after)  # before > 0 >= after, so 0 < fraction <= 1
    return True, float(t[first - 1] + fraction * (t[first] - t[first - 1]))


def min_clearance(x: ArrayLike, z: ArrayLike, distance: Clearance) -> float:
    """The smallest Euclidean distance from the vehicle to the bed or an obstacle over the run (m)."""
    x, z = _samples(x, z)
    return float(np.min(_clearance(distance, x, z)))


def mean_altitude(t: ArrayLike, x: ArrayLike, z: ArrayLike, altitude: Clearance) -> float:
    """The time average of the altitude over the run (m); trapezoidal in time, so uneven sampling
    does not bias it; the sample's own altitude for a single sample."""
    t, x, z = _samples(t, x, z)
    return _time_average(t, _clearance(altitude, x, z))


def altitude_rms_error(t: ArrayLike, x: ArrayLike, z: ArrayLike, altitude: Clearance,
                       reference_m: float) -> float:
    """The root of the time-averaged squared difference between altitude and `reference_m` (m).

    Computed on the values divided by the largest magnitude among them and the reference, so an
    extreme `reference_m` (a scenario's `guidance.z0_m` of 1e200) neither overflows in the square
    nor in the difference; the result is then multiplied back (inf only if the RMS itself is)."""
    t, x, z = _samples(t, x, z)
    values = _clearance(altitude, x, z)
    scale = max(float(np.max(np.abs(values))), abs(float(reference_m)))
    if not scale > 0:
        return 0.0
    error = values / scale - float(reference_m) / scale
    return scale * float(np.sqrt(_time_average(t, error * error)))


def pitch_reversals(pitch_rad: ArrayLike, min_swing_rad: float = DEFAULT_MIN_SWING_RAD) -> int:
    """The fluttering measure: how often the pitch turns back by at least `min_swing_rad`.

    The pitch is followed with hysteresis: once it has moved `min_swing_rad` one way, that is the
    current direction and its running extreme is tracked; a reversal is counted when the pitch has
    come back `min_swing_rad` from that extreme, which becomes the new direction. So every counted
    reversal is a pitch extremum whose swing to the next extremum is at least `min_swing_rad`, and
    wiggles smaller than that (noise, autopilot ripple) never count. A sinusoid of amplitude A with
    2A > min_swing_rad gives two reversals per period. Only the order of the samples matters, not
    their times.
    """
    (pitch,) = _samples(pitch_rad)
    if not min_swing_rad > 0:
        raise ValueError(f"min_swing_rad must be positive, got {min_swing_rad}")
    reversals = 0
    direction = 0  # +1 rising, -1 falling, 0 not yet moved by a full swing
    high = low = extreme = float(pitch[0])
    for value in pitch[1:].tolist():
        if direction == 0:
            high, low = max(high, value), min(low, value)
            if high - low >= min_swing_rad:
                direction = 1 if value == high else -1
                extreme = value
        elif direction > 0:
            if value > extreme:
                extreme = value
            elif extreme - value >= min_swing_rad:
                reversals, direction, extreme = reversals + 1, -1, value
        else:
            if value < extreme:
                extreme = value
            elif value - extreme >= min_swing_rad:
                reversals, direction, extreme = reversals + 1, 1, value
    return reversals


def distance_travelled(x: ArrayLike, z: ArrayLike) -> float:
    """The length of the path in the vertical plane (m): the sum of the straight segments between
    successive samples."""
    x, z = _samples(x, z)
    return float(np.sum(np.hypot(np.diff(x), np.diff(z))))


def at_surface(z: ArrayLike, surface_depth_m: float | None) -> NDArray[np.bool_]:
    """Which samples are held at the sea surface: z at or above `surface_depth_m` (the plant clamps its
    depth to exactly that value there); all False without a surface."""
    (z,) = _samples(z)
    if surface_depth_m is None:
        return np.zeros(z.shape, dtype=bool)
    return z <= surface_depth_m


def surface_time(t: ArrayLike, z: ArrayLike, surface_depth_m: float | None) -> float:
    """Seconds at the surface: the sum of the intervals [t_i, t_i+1] that start at a sample at the
    surface, i.e. from each arrival (the first sample held there) to the departure (the first sample
    below it) or the end of the run."""
    t, z = _samples(t, z)
    _check_times(t)
    held = at_surface(z, surface_depth_m)
    return float(np.sum(np.diff(t)[held[:-1]]))


def in_water(x: ArrayLike, z: ArrayLike, altitude: Clearance, surface_depth_m: float | None
             ) -> NDArray[np.bool_]:
    """Which samples are in the water: not at the surface and with a positive altitude (not on or
    inside the bed, an obstacle or a solid ceiling)."""
    x, z = _samples(x, z)
    return ~at_surface(z, surface_depth_m) & (_clearance(altitude, x, z) > 0.0)


def altitude_percentiles(x: ArrayLike, z: ArrayLike, altitude: Clearance, surface_depth_m: float | None,
                         percents: Sequence[float] = (5.0, 50.0, 95.0)) -> list[float | None]:
    """The `percents` percentiles of the altitude over the samples in water (numpy's linear
    interpolation between order statistics); None for each when no sample is in water."""
    x, z = _samples(x, z)
    values = _clearance(altitude, x, z)[in_water(x, z, altitude, surface_depth_m)]
    if values.size == 0:
        return [None for _ in percents]
    return [float(v) for v in np.percentile(values, list(percents))]


def max_pitch_deg(pitch_rad: ArrayLike) -> float:
    """The largest |pitch| over the run, in degrees."""
    (pitch,) = _samples(pitch_rad)
    return float(np.degrees(np.max(np.abs(pitch))))


def course_fraction(x: ArrayLike, course_x: tuple[float, float]) -> float:
    """The fraction of the terrain's length [x_first, x_last] that the run's x interval [min x, max x]
    covers: 0 when it lies outside the terrain, 1 when it spans all of it."""
    (x,) = _samples(x)
    first, last = float(course_x[0]), float(course_x[1])
    if not last > first:
        raise ValueError(f"a course needs x_last > x_first, got {course_x!r}")
    covered = min(float(np.max(x)), last) - max(float(np.min(x)), first)
    return float(min(1.0, max(0.0, covered / (last - first))))


def signed_min_clearance(x: ArrayLike, z: ArrayLike, clearance: Clearance) -> float:
    """The smallest signed clearance over the run (m): the distance to the nearest solid surface,
    negative for a sample inside solid (how deep it went in)."""
    x, z = _samples(x, z)
    return float(np.min(_clearance(clearance, x, z)))


def state_time(states: Sequence[str], times: ArrayLike, end: float) -> dict[str, float]:
    """Seconds spent in each maneuver state: `states[i]` holds from `times[i]` until `times[i + 1]`
    (the last until `end`). The values sum to `end - times[0]`; an empty log gives `{}`.

    `times` must be non-decreasing and `end` no earlier than the last of them. The order of the keys
    is the order in which the states were first entered.
    """
    times = np.asarray(times, dtype=float)
    if len(states) != times.size or times.ndim != 1:
        raise ValueError(f"states and times must be equally long 1-D sequences, got {len(states)} and {times.shape}")
    if times.size == 0:
        return {}
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise ValueError("state times must be finite and non-decreasing")
    if end < times[-1]:
        raise ValueError(f"end ({end}) is earlier than the last state change ({times[-1]})")
    durations = np.diff(np.append(times, float(end)))
    totals: dict[str, float] = {}
    for state, seconds in zip(states, durations.tolist()):
        totals[str(state)] = totals.get(str(state), 0.0) + seconds
    return totals


def summarize(t: ArrayLike, x: ArrayLike, z: ArrayLike, pitch_rad: ArrayLike, *, altitude: Clearance,
              distance: Clearance, reference_altitude_m: float, states: Sequence[str] = (),
              state_times: ArrayLike = (), hull_radius_m: float = 0.0,
              min_swing_rad: float = DEFAULT_MIN_SWING_RAD, clearance: Clearance | None = None,
              surface_depth_m: float | None = None,
              course_x: tuple[float, float] | None = None) -> dict[str, object]:
    """The DESIGN.md section 6 summary keys that follow from a trajectory and its state log.

    Returns `sim_time_s` (the last sample's time), `distance_m`, `collided`, `collision_time_s`
    (None when not collided), `min_clearance_m`, `mean_altitude_m`, `altitude_rms_error_m`,
    `pitch_reversals`, `state_time_s` (state → seconds until `sim_time_s`), `surfaced`,
    `surface_time_s`, `altitude_p05_m`, `altitude_p50_m`, `altitude_p95_m`, `max_pitch_deg` and, with
    `course_x` (the terrain's first and last x), `course_fraction` (else None). `clearance`: the
    signed clearance (negative inside solid); when given, `min_clearance_m` is its minimum, so a
    sample inside solid can never show a positive minimum — else the unsigned `distance`'s.
    `surface_depth_m`: the sea surface's depth, or None. The metrics cover the whole recording: the
    runner stops recording at a collision. The remaining summary keys (scenario, seed, wall time,
    messages, deadline misses, faults, trace hash) come from the runner.
    """
    t, x, z, pitch = _samples(t, x, z, pitch_rad)
    collided, when = collision(t, x, z, altitude, distance, hull_radius_m)
    end = float(t[-1])
    p05, p50, p95 = altitude_percentiles(x, z, altitude, surface_depth_m)
    return {
        "sim_time_s": end,
        "distance_m": distance_travelled(x, z),
        "collided": collided,
        "collision_time_s": when,
        "min_clearance_m": signed_min_clearance(x, z, clearance) if clearance is not None
        else min_clearance(x, z, distance),
        "mean_altitude_m": mean_altitude(t, x, z, altitude),
        "altitude_rms_error_m": altitude_rms_error(t, x, z, altitude, reference_altitude_m),
        "pitch_reversals": pitch_reversals(pitch, min_swing_rad),
        "state_time_s": state_time(list(states), state_times, end),
        "surfaced": bool(np.any(at_surface(z, surface_depth_m))),
        "surface_time_s": surface_time(t, z, surface_depth_m),
        "altitude_p05_m": p05,
        "altitude_p50_m": p50,
        "altitude_p95_m": p95,
        "max_pitch_deg": max_pitch_deg(pitch),
        "course_fraction": course_fraction(x, course_x) if course_x is not None else None,
    }


# Slack for comparing floats computed along different paths (interpolated times, percentiles).
_SLACK = 1e-9


def contradictions(summary: Mapping[str, object], *, hull_radius_m: float | None = None,
                   max_pitch_deg_limit: float | None = None,
                   course_length_m: float | None = None) -> list[str]:
    """Every way in which the summary's keys contradict each other (docs/metrics.md, "Consistency");
    [] for a consistent summary. `hull_radius_m` defaults to the summary's own key of that name
    (a run's summary carries it). The rules:

    1. `collided` ⇔ `min_clearance_m` ≤ `hull_radius_m` (the signed clearance) ⇔ `collision_time_s`
       is not None, and then `collision_time_s` ≤ `sim_time_s`;
    2. not `collided` ⇒ `mean_altitude_m` ≥ `min_clearance_m` > `hull_radius_m`;
    3. `surface_time_s` in [0, `sim_time_s`], and not `surfaced` ⇒ `surface_time_s` = 0;
    4. the altitude percentiles are all None or all numbers, positive, p05 ≤ p50 ≤ p95, and
       `min_clearance_m` ≤ p05 (in water the clearance never exceeds the altitude);
    5. `max_pitch_deg` in [0, `max_pitch_deg_limit`] (the model's envelope, when given);
    6. `course_fraction` in [0, 1] and, with `course_length_m`, `distance_m` ≥ its share of it."""
    s = summary
    if hull_radius_m is None:
        hull_radius_m = float(s["hull_radius_m"])
    found: list[str] = []
    collided, clearance, when, end = s["collided"], s["min_clearance_m"], s["collision_time_s"], s["sim_time_s"]
    if clearance is not None and collided != (clearance <= hull_radius_m):
        found.append(f"collided is {collided} but min_clearance_m {clearance:.6g} m is "
                     f"{'above' if clearance > hull_radius_m else 'at or below'} the hull radius {hull_radius_m:g} m")
    if collided != (when is not None):
        found.append(f"collided is {collided} but collision_time_s is {when}")
    if when is not None and when > end + _SLACK:
        found.append(f"collision_time_s {when:.6g} s is after the end of the run ({end:.6g} s)")
    mean = s["mean_altitude_m"]
    if not collided and clearance is not None and mean is not None and mean < clearance - _SLACK:
        found.append(f"no collision, but mean_altitude_m {mean:.6g} m is below min_clearance_m {clearance:.6g} m")
    surface = s["surface_time_s"]
    if not 0.0 <= surface <= end + _SLACK:
        found.append(f"surface_time_s {surface:.6g} s is outside [0, sim_time_s = {end:.6g} s]")
    if not s["surfaced"] and surface != 0.0:
        found.append(f"surfaced is false but surface_time_s is {surface:.6g} s")
    percentiles = [s["altitude_p05_m"], s["altitude_p50_m"], s["altitude_p95_m"]]
    if any(p is None for p in percentiles):
        if not all(p is None for p in percentiles):
            found.append(f"altitude percentiles partly missing: {percentiles}")
    else:
        p05, p50, p95 = percentiles
        if not 0.0 < p05 <= p50 <= p95:
            found.append(f"altitude percentiles not positive and ordered: {percentiles}")
        if clearance is not None and clearance > p05 + _SLACK:
            found.append(f"min_clearance_m {clearance:.6g} m exceeds altitude_p05_m {p05:.6g} m")
    pitch = s["max_pitch_deg"]
    if pitch is None or pitch < 0 or (max_pitch_deg_limit is not None and pitch > max_pitch_deg_limit + _SLACK):
        found.append(f"max_pitch_deg {pitch} is outside [0, {max_pitch_deg_limit}]")
    fraction = s["course_fraction"]
    if fraction is not None:
        if not 0.0 <= fraction <= 1.0:
            found.append(f"course_fraction {fraction} is outside [0, 1]")
        elif course_length_m is not None and s["distance_m"] < fraction * course_length_m - 1e-6:
            found.append(f"distance_m {s['distance_m']:.6g} m is shorter than the course covered "
                         f"({fraction:.6g} of {course_length_m:g} m)")
    return found


def _samples(*arrays: ArrayLike) -> list[NDArray[np.float64]]:
    """The arrays as finite 1-D float arrays of one common, non-zero length."""
    converted = [np.asarray(a, dtype=float) for a in arrays]
    length = converted[0].shape
    for array in converted:
        if array.ndim != 1 or array.shape != length:
            raise ValueError(f"trajectory arrays must be 1-D and equally long, got shapes {[a.shape for a in converted]}")
        if not np.all(np.isfinite(array)):
            raise ValueError("trajectory arrays must be finite")
    if length[0] == 0:
        raise ValueError("a trajectory needs at least one sample")
    return converted


def _clearance(function: Clearance, x: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Evaluate a clearance callable on all samples, vectorised if it can be."""
    try:
        values = np.asarray(function(x, z), dtype=float)
    except (TypeError, ValueError):
        values = None
    if values is None or values.shape != x.shape:
        values = np.array([float(function(a, b)) for a, b in zip(x.tolist(), z.tolist())])
    return values


def _check_times(t: NDArray[np.float64]) -> None:
    if np.any(np.diff(t) < 0):
        raise ValueError("trajectory times must be non-decreasing")


def _time_average(t: NDArray[np.float64], values: NDArray[np.float64]) -> float:
    """The trapezoidal time average of `values` sampled at `t`; their mean when no time passes."""
    _check_times(t)
    span = t[-1] - t[0]
    if span <= 0:
        return float(np.mean(values))
    segments = 0.5 * (values[1:] + values[:-1]) * np.diff(t)
    return float(np.sum(segments) / span)
