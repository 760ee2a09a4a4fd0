"""Run metrics on constructed trajectories whose answers are known."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aop.scenario.metrics import (DEFAULT_MIN_SWING_RAD, altitude_rms_error, collision, distance_travelled,
                                  mean_altitude, min_clearance, pitch_reversals, state_time, summarize)

BED_DEPTH = 50.0


def flat_altitude(x, z):
    """A flat bed at 50 m depth: the altitude is the depth difference."""
    return BED_DEPTH - np.asarray(z)


def flat_distance(x, z):
    return BED_DEPTH - np.asarray(z)


def wall_distance(x, z, wall_x=100.0):
    """A flat bed plus a vertical wall at x = 100 m: the nearer of the two."""
    return np.minimum(BED_DEPTH - np.asarray(z), wall_x - np.asarray(x))


def level_run(altitude_m=10.0, duration=100.0, dt=0.1, speed=1.0):
    t = np.arange(0.0, duration + dt / 2, dt)
    return t, speed * t, np.full_like(t, BED_DEPTH - altitude_m), np.zeros_like(t)


# -- a level run over a flat bed ----------------------------------------------------------------------

def test_level_run_at_constant_altitude():
    t, x, z, pitch = level_run(altitude_m=10.0)
    assert mean_altitude(t, x, z, flat_altitude) == pytest.approx(10.0)
    assert altitude_rms_error(t, x, z, flat_altitude, 10.0) == pytest.approx(0.0, abs=1e-12)
    assert altitude_rms_error(t, x, z, flat_altitude, 8.0) == pytest.approx(2.0)
    assert pitch_reversals(pitch) == 0
    assert collision(t, x, z, flat_altitude, flat_distance) == (False, None)
    assert min_clearance(x, z, flat_distance) == pytest.approx(10.0)
    assert distance_travelled(x, z) == pytest.approx(100.0)


def test_time_weighted_means_do_not_depend_on_uneven_sampling():
    # 10 m altitude for 90 s sampled once a second, then 20 m for 10 s sampled 100 times a second
    t = np.concatenate([np.linspace(0, 90, 91), np.linspace(90.01, 100, 1000)])
    z = np.where(t <= 90, BED_DEPTH - 10.0, BED_DEPTH - 20.0)
    x = t.copy()
    exact = (10.0 * 90 + 20.0 * 10) / 100  # the 0.01 s step between the two parts adds ~1e-3
    assert mean_altitude(t, x, z, flat_altitude) == pytest.approx(exact, abs=2e-3)
    assert np.mean(flat_altitude(x, z)) > 18  # the plain sample mean would be badly biased


def test_rms_error_of_a_sinusoidal_altitude():
    t = np.linspace(0.0, 100.0, 10001)
    z = BED_DEPTH - (10.0 + 2.0 * np.sin(2 * np.pi * 0.1 * t))
    assert altitude_rms_error(t, t, z, flat_altitude, 10.0) == pytest.approx(2.0 / math.sqrt(2), rel=1e-4)


def test_distance_travelled_counts_the_vertical_plane_path():
    x = np.array([0.0, 3.0, 6.0])
    z = np.array([10.0, 14.0, 10.0])
    assert distance_travelled(x, z) == pytest.approx(10.0)


# -- pitch reversals (the fluttering measure) ----------------------------------------------------------

@pytest.mark.parametrize("amplitude_deg, frequency_hz, periods", [(5.0, 0.1, 10), (2.0, 0.5, 7), (10.0, 0.05, 3)])
def test_sinusoidal_pitch_reverses_twice_a_period(amplitude_deg, frequency_hz, periods):
    t = np.arange(0.0, periods / frequency_hz, 0.05)
    pitch = np.deg2rad(amplitude_deg) * np.sin(2 * np.pi * frequency_hz * t)
    assert pitch_reversals(pitch) == 2 * periods


def test_swings_below_the_threshold_do_not_count():
    t = np.arange(0.0, 100.0, 0.05)
    small = np.deg2rad(0.4) * np.sin(2 * np.pi * 0.2 * t)  # 0.8 degree swings
    assert pitch_reversals(small) == 0
    assert pitch_reversals(small, min_swing_rad=np.deg2rad(0.3)) == 2 * 20


def test_noise_below_the_threshold_is_not_counted():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 100.0, 0.05)
    noise = np.deg2rad(rng.uniform(-0.45, 0.45, t.size))  # any two samples differ by < 0.9 degrees
    assert pitch_reversals(np.deg2rad(3.0) + noise) == 0
    signal = np.deg2rad(5.0) * np.sin(2 * np.pi * 0.1 * t)
    assert pitch_reversals(signal + noise) == 20
    # the naive measure, sign changes of the pitch rate, is swamped by the noise
    naive = np.count_nonzero(np.diff(np.sign(np.diff(signal + noise))) != 0)
    assert naive > 500


def test_a_single_dip_is_one_reversal_per_turn():
    pitch = np.deg2rad(np.array([0.0, 2.0, 4.0, 6.0, 3.0, 0.0, -1.0, 2.0, 5.0]))
    assert pitch_reversals(pitch) == 2  # up to 6, down to -1, up again


@given(st.lists(st.floats(-0.5, 0.5), min_size=1, max_size=200), st.floats(0.01, 0.3))
@settings(max_examples=60, deadline=None)
def test_reversals_are_bounded_by_the_number_of_swings(values, threshold):
    pitch = np.array(values)
    count = pitch_reversals(pitch, threshold)
    span = float(pitch.max() - pitch.min())
    assert count >= 0
    if span < threshold:
        assert count == 0
    # every reversal consumes at least one sample and a full swing of total variation
    assert count <= len(values) - 1
    assert count * threshold <= float(np.sum(np.abs(np.diff(pitch)))) + 1e-12


def test_reversals_reject_a_bad_threshold():
    with pytest.raises(ValueError):
        pitch_reversals([0.0, 1.0], min_swing_rad=0.0)


# -- collision --------------------------------------------------------------------------------------

def test_dive_into_the_bed_collides_at_the_right_time():
    t = np.arange(0.0, 20.0, 0.3)
    z = 40.0 + t          # altitude 10 - t: the bed is reached at t = 10 s, between two samples
    collided, when = collision(t, t, z, flat_altitude, flat_distance)
    assert collided and when == pytest.approx(10.0)


def test_hull_radius_brings_the_collision_forward():
    t = np.arange(0.0, 20.0, 0.3)
    z = 40.0 + t
    collided, when = collision(t, t, z, flat_altitude, flat_distance, hull_radius_m=0.5)
    assert collided and when == pytest.approx(9.5)


def test_head_on_wall_collision_uses_the_euclidean_distance():
    t, x, z, _ = level_run(altitude_m=10.0, duration=200.0, dt=0.25)
    collided, when = collision(t, x, z, flat_altitude, wall_distance, hull_radius_m=1.0)
    assert collided and when == pytest.approx(99.0)
    assert min_clearance(x, z, wall_distance) < 0  # the recording runs on past the wall


def test_collision_at_the_first_sample_and_scalar_callables():
    collided, when = collision([5.0, 6.0], [0.0, 1.0], [BED_DEPTH, BED_DEPTH - 1.0],
                               lambda x, z: BED_DEPTH - z, lambda x, z: math.hypot(0.0, BED_DEPTH - z))
    assert collided and when == 5.0


def test_trajectory_arrays_are_checked():
    with pytest.raises(ValueError, match="equally long"):
        collision([0.0, 1.0], [0.0], [0.0, 0.0], flat_altitude, flat_distance)
    with pytest.raises(ValueError, match="non-decreasing"):
        collision([1.0, 0.0], [0.0, 1.0], [0.0, 0.0], flat_altitude, flat_distance)
    with pytest.raises(ValueError, match="at least one sample"):
        distance_travelled([], [])
    with pytest.raises(ValueError, match="finite"):
        pitch_reversals([0.0, float("nan")])


# -- maneuver state time ----------------------------------------------------------------------------

def test_state_time_sums_to_the_duration():
    states = ["q0", "q1", "q2", "q0", "q3", "q0"]
    times = [0.0, 12.0, 20.5, 31.0, 40.0, 47.25]
    totals = state_time(states, times, end=100.0)
    assert totals == pytest.approx({"q0": 12.0 + 9.0 + 52.75, "q1": 8.5, "q2": 10.5, "q3": 7.25})
    assert sum(totals.values()) == pytest.approx(100.0)
    assert list(totals) == ["q0", "q1", "q2", "q3"]


@given(st.lists(st.tuples(st.sampled_from(["q0", "q1", "q2", "q3"]), st.floats(0.0, 10.0)), min_size=1, max_size=40),
       st.floats(0.0, 10.0))
@settings(max_examples=60, deadline=None)
def test_state_time_always_sums_to_the_logged_span(entries, tail):
    states = [s for s, _ in entries]
    times = np.cumsum([gap for _, gap in entries])
    end = float(times[-1] + tail)
    totals = state_time(states, times, end)
    assert sum(totals.values()) == pytest.approx(end - times[0], abs=1e-9)
    assert all(v >= 0 for v in totals.values()) and set(totals) == set(states)


def test_state_time_edge_cases():
    assert state_time([], [], 10.0) == {}
    assert state_time(["q0"], [0.0], 0.0) == {"q0": 0.0}
    with pytest.raises(ValueError, match="earlier"):
        state_time(["q0", "q1"], [0.0, 5.0], 4.0)
    with pytest.raises(ValueError, match="non-decreasing"):
        state_time(["q0", "q1"], [5.0, 1.0], 10.0)
    with pytest.raises(ValueError, match="equally long"):
        state_time(["q0"], [0.0, 1.0], 10.0)


# -- summary ----------------------------------------------------------------------------------------

def test_summary_holds_the_design_keys_it_can_compute():
    t = np.arange(0.0, 60.0 + 1e-9, 0.1)
    pitch = np.deg2rad(4.0) * np.sin(2 * np.pi * 0.1 * t)
    z = np.full_like(t, BED_DEPTH - 10.0)
    summary = summarize(t, t, z, pitch, altitude=flat_altitude, distance=flat_distance, reference_altitude_m=8.0,
                        states=["q0", "q1", "q0"], state_times=[0.0, 20.0, 35.0], hull_radius_m=0.3)
    assert set(summary) == {"sim_time_s", "distance_m", "collided", "collision_time_s", "min_clearance_m",
                            "mean_altitude_m", "altitude_rms_error_m", "pitch_reversals", "state_time_s",
                            "surfaced", "surface_time_s", "altitude_p05_m", "altitude_p50_m",
                            "altitude_p95_m", "max_pitch_deg", "course_fraction"}
    assert summary["max_pitch_deg"] == pytest.approx(4.0, rel=1e-3)
    assert summary["altitude_p05_m"] == summary["altitude_p95_m"] == pytest.approx(10.0)
    assert summary["surfaced"] is False and summary["surface_time_s"] == 0.0
    assert summary["course_fraction"] is None
    assert summary["sim_time_s"] == pytest.approx(60.0)
    assert summary["distance_m"] == pytest.approx(60.0)
    assert summary["collided"] is False and summary["collision_time_s"] is None
    assert summary["mean_altitude_m"] == pytest.approx(10.0)
    assert summary["altitude_rms_error_m"] == pytest.approx(2.0)
    assert summary["pitch_reversals"] == 12
    assert summary["state_time_s"] == pytest.approx({"q0": 45.0, "q1": 15.0})
    assert isinstance(summary["pitch_reversals"], int) and isinstance(summary["min_clearance_m"], float)


def test_summary_of_a_collision():
    t = np.arange(0.0, 12.0, 0.5)
    summary = summarize(t, t, 40.0 + t, np.zeros_like(t), altitude=flat_altitude, distance=flat_distance,
                        reference_altitude_m=10.0)
    assert summary["collided"] is True and summary["collision_time_s"] == pytest.approx(10.0)
    assert summary["state_time_s"] == {}
    assert DEFAULT_MIN_SWING_RAD == pytest.approx(math.radians(1.0))


def test_reaching_a_solid_ceiling_is_a_collision():
    """The tank's far side: a carriage path that climbs through z = 0 collides there."""
    from aop.plants.terrain import tank
    terrain = tank()
    t = np.linspace(0.0, 10.0, 11)
    x = np.full(11, 5.0)
    z = np.linspace(2.0, -3.0, 11)       # climbs 0.5 m a second, through the wall at t = 4 s
    collided, when = collision(t, x, z, terrain.altitude, terrain.distance)
    assert collided and when == pytest.approx(4.0)
    collided, when = collision(t, x, z, terrain.altitude, terrain.distance, hull_radius_m=0.3)
    assert collided and when == pytest.approx(3.4)
    assert min_clearance(x, z, terrain.distance) == pytest.approx(0.0)


@pytest.mark.parametrize("reference", [1e200, 1.7e308, -1.7e308])
def test_rms_error_of_an_extreme_reference_does_not_overflow_or_warn(reference):
    # A scenario's guidance.z0_m may be any positive float; the RMS is then ~|reference|, no warning.
    t, x, z, _ = level_run(altitude_m=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rms = altitude_rms_error(t, x, z, flat_altitude, reference)
    assert rms == pytest.approx(abs(reference), rel=1e-12)
