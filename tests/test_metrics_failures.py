"""The summary keys that make every failure visible (docs/metrics.md): their definitions on
hand-made trajectories, and `contradictions`, the rules that hold the keys together."""

import math

import numpy as np
import pytest

from aop.plants.terrain import Terrain, tank
from aop.scenario.metrics import (altitude_percentiles, contradictions, course_fraction, in_water,
                                  max_pitch_deg, summarize, surface_time)

BED = 50.0
FLAT = Terrain(np.array([0.0, 100.0]), np.array([BED, BED]), ceiling=0.0)


def summary_of(t, x, z, terrain=FLAT, hull=0.3, pitch=None):
    pitch = np.zeros_like(t) if pitch is None else pitch
    return summarize(t, x, z, pitch, altitude=terrain.altitude, distance=terrain.distance,
                     reference_altitude_m=10.0, hull_radius_m=hull, clearance=terrain.clearance,
                     surface_depth_m=terrain.surface, course_x=terrain.x_range)


def test_surface_time_runs_from_arrival_to_departure():
    t = np.arange(0.0, 10.01, 1.0)
    z = np.array([3, 2, 1, 0, 0, 0, 0, 1, 2, 0, 0], dtype=float)
    # at the surface from t = 3 until it leaves at t = 7 (4 s), again from t = 9 to the end (1 s)
    assert surface_time(t, z, 0.0) == pytest.approx(5.0)
    assert surface_time(t, z, None) == 0.0
    s = summary_of(t, t, z)
    assert s["surfaced"] is True and s["surface_time_s"] == pytest.approx(5.0)


def test_percentiles_use_the_samples_in_water_only():
    t = np.arange(0.0, 10.0, 1.0)
    z = np.array([40, 40, 40, 40, 40, 0, 0, 0, 0, 0], dtype=float)  # half the run floating
    assert in_water(t, z, FLAT.altitude, 0.0).tolist() == [True] * 5 + [False] * 5
    assert altitude_percentiles(t, z, FLAT.altitude, 0.0) == pytest.approx([10.0, 10.0, 10.0])
    # counting the surfaced samples would put the median at 30 m, hiding that half the run was spent
    # at the surface
    assert altitude_percentiles(t, z, FLAT.altitude, None)[1] == pytest.approx(30.0)
    assert altitude_percentiles(t, np.zeros(10), FLAT.altitude, 0.0) == [None, None, None]


def test_max_pitch_and_course_fraction():
    assert max_pitch_deg(np.radians([3.0, -12.5, 7.0])) == pytest.approx(12.5)
    assert course_fraction(np.array([0.0, 25.0, 40.0]), (0.0, 100.0)) == pytest.approx(0.4)
    assert course_fraction(np.array([-5.0, 150.0]), (0.0, 100.0)) == 1.0
    assert course_fraction(np.array([120.0, 130.0]), (0.0, 100.0)) == 0.0


def test_a_sample_inside_the_bed_has_a_negative_min_clearance():
    # the contradiction: a collision reported together with a positive minimum clearance
    t = np.arange(0.0, 5.0, 1.0)
    z = np.array([45.0, 48.0, 49.5, 50.5, 52.0])   # ends 2 m inside the bed
    s = summary_of(t, t, z)
    assert s["collided"] is True
    assert s["min_clearance_m"] == pytest.approx(-2.0)
    assert contradictions(s, hull_radius_m=0.3) == []


def test_reaching_the_tank_wall_is_a_collision_with_no_positive_clearance():
    terrain = tank()
    t = np.linspace(0.0, 6.0, 7)
    z = np.linspace(2.0, -1.0, 7)    # through the solid north side at z = 0
    s = summary_of(t, np.full(7, 5.0), z, terrain=terrain)
    assert s["collided"] and s["min_clearance_m"] < 0 and s["surfaced"] is False
    assert contradictions(s, hull_radius_m=0.3) == []


def consistent_summary():
    t = np.arange(0.0, 20.0, 0.5)
    return summary_of(t, t, np.full(t.shape, 40.0), pitch=np.radians(5) * np.sin(t))


@pytest.mark.parametrize("change, words", [
    ({"collided": True, "collision_time_s": 3.0}, "min_clearance_m"),
    ({"min_clearance_m": 0.1}, "hull radius"),
    ({"collision_time_s": 4.0}, "collision_time_s"),
    ({"surface_time_s": 2.0}, "surfaced is false"),
    ({"surface_time_s": 99.0, "surfaced": True}, "outside [0, sim_time_s"),
    ({"altitude_p05_m": 12.0}, "not positive and ordered"),
    ({"altitude_p50_m": None}, "partly missing"),
    ({"min_clearance_m": 11.0, "altitude_p05_m": 10.5}, "exceeds altitude_p05_m"),
    ({"mean_altitude_m": 5.0}, "mean_altitude_m"),
    ({"max_pitch_deg": 129398.0}, "max_pitch_deg"),
    ({"course_fraction": 1.5}, "course_fraction"),
    ({"course_fraction": 0.9}, "shorter than the course"),
])
def test_each_contradiction_is_found(change, words):
    s = consistent_summary()
    assert contradictions(s, hull_radius_m=0.3, max_pitch_deg_limit=90.0, course_length_m=100.0) == []
    s.update(change)
    found = contradictions(s, hull_radius_m=0.3, max_pitch_deg_limit=90.0, course_length_m=100.0)
    assert found and any(words in line for line in found), found


@pytest.mark.parametrize("seed", range(20))
def test_random_trajectories_never_give_a_contradiction(seed):
    """Random paths over the tank (walls, plates, a solid side) and a flat sea bed, cut at their
    first collision as the runner does: the keys computed from them always agree."""
    rng = np.random.default_rng(seed)
    terrain = tank() if seed % 2 else FLAT
    n = 200
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    x = np.cumsum(rng.uniform(0.0, 0.3, n))
    top = 0.0 if terrain is FLAT else 0.5
    z = np.clip(np.cumsum(rng.normal(0, 0.4, n)) + 5.0, top, None)
    hull = 0.3
    margin = terrain.clearance(x, z) - hull
    hits = np.flatnonzero(margin <= 0)
    end = int(hits[0]) + 1 if hits.size else n
    s = summary_of(t[:end], x[:end], z[:end], terrain=terrain, hull=hull)
    assert contradictions(s, hull_radius_m=hull, max_pitch_deg_limit=90.0,
                          course_length_m=float(np.ptp(terrain.x_range))) == []
