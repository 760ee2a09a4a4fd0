"""Echo sounders: beam geometry, occlusion, specular misses, noise, determinism, the motor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.plants import geometry
from aop.plants.sonar import (SonarArray, SpecularMissModel, Transducer, TransducerMotor, auv_array,
                              slew, tank_array)
from aop.plants.terrain import Terrain, steep, tank

NEVER_MISS = SpecularMissModel(half_loss_incidence_deg=1000.0, width_deg=1.0)


def flat(depth: float = 30.0, obstacles=()) -> Terrain:
    return Terrain(np.array([-500.0, 500.0]), np.array([depth, depth]), obstacles=obstacles)


def exact_array(angles_deg, rays: int = 1, half_width: float = 5.0, max_range: float = 200.0) -> SonarArray:
    transducers = tuple(Transducer(f"b{i}", a, half_width, max_range, 0.0) for i, a in enumerate(angles_deg))
    return SonarArray(transducers, rays, NEVER_MISS)


@pytest.mark.parametrize("pitch_deg", [0.0, 7.0, -12.0, 20.0])
def test_beam_axis_on_flat_bed_returns_altitude_over_cos(pitch_deg):
    h = 10.0
    angles = [0.0, 30.0, 60.0]
    sonar = exact_array(angles)
    reading = sonar.ping(flat(30.0), (0.0, 30.0 - h), math.radians(pitch_deg), np.random.default_rng(0))
    expected = h / np.cos(np.radians(np.array(angles) + pitch_deg))
    assert np.all(reading.echo)
    assert np.allclose(reading.ranges, expected)
    assert np.allclose(reading.incidence, np.radians(np.abs(np.array(angles) + pitch_deg)))
    assert np.allclose(reading.beam_angles, np.radians(np.array(angles) + pitch_deg))


def test_fan_returns_the_nearest_ray_first_return():
    h, sigma = 10.0, 5.0
    sonar = exact_array([0.0, 30.0, 60.0], rays=7, half_width=sigma)
    reading = sonar.ping(flat(30.0), (0.0, 20.0), math.radians(4.0), np.random.default_rng(0))
    ray_angles = np.array([4.0, 34.0, 64.0])[:, None] + np.linspace(-sigma, sigma, 7)
    nearest = (h / np.cos(np.radians(ray_angles))).min(axis=1)
    assert np.allclose(reading.ranges, nearest)
    assert np.all(reading.ranges < h / np.cos(np.radians([4.0, 34.0, 64.0])))  # shorter than the axis


def test_forward_beam_sees_nothing_on_flat_bed():
    sonar = exact_array([90.0, 60.0], rays=5, max_range=50.0)
    reading = sonar.ping(flat(30.0), (0.0, 20.0), 0.0, np.random.default_rng(0))
    assert not reading.echo[0] and reading.ranges[0] == 50.0 and math.isnan(reading.incidence[0])
    assert math.isinf(reading.true_ranges[0])
    # The 60° beam reaches the bed at 10 / cos 55° < 50 m.
    assert reading.echo[1]


def test_obstacle_occludes_the_bed():
    plate = np.array([[-2.0, 24.0], [2.0, 24.0], [2.0, 24.5], [-2.0, 24.5]])
    sonar = exact_array([0.0], rays=5)
    reading = sonar.ping(flat(30.0, obstacles=(plate,)), (0.0, 20.0), 0.0, np.random.default_rng(0))
    assert reading.ranges[0] == pytest.approx(4.0)
    beside = sonar.ping(flat(30.0, obstacles=(plate,)), (10.0, 20.0), 0.0, np.random.default_rng(0))
    assert beside.ranges[0] == pytest.approx(10.0)


def test_wall_ahead_is_seen_by_the_forward_beam():
    wall = np.array([[30.0, 0.0], [31.0, 0.0], [31.0, 40.0], [30.0, 40.0]])
    sonar = exact_array([90.0])
    reading = sonar.ping(flat(40.0, obstacles=(wall,)), (0.0, 20.0), 0.0, np.random.default_rng(0))
    assert reading.ranges[0] == pytest.approx(30.0)
    assert reading.incidence[0] == pytest.approx(0.0)


def test_missed_echoes_rise_with_incidence():
    model = SpecularMissModel(half_loss_incidence_deg=70.0, width_deg=4.0, floor=0.02)
    incidences = [30.0, 62.0, 70.0, 76.0]
    sonar = SonarArray(tuple(Transducer(f"b{i}", a, 2.0, 200.0, 0.0) for i, a in enumerate(incidences)),
                       rays_per_beam=1, miss_model=model)
    n = 4000
    positions = np.column_stack((np.linspace(-100, 100, n), np.full(n, 20.0)))
    reading = sonar.ping_many(flat(30.0), positions, np.zeros(n), np.random.default_rng(42))
    missed = 1.0 - reading.echo.mean(axis=0)
    assert np.all(np.diff(missed) > 0.05)
    expected = model.probability(np.radians(incidences))
    assert np.allclose(missed, expected, atol=4 * np.sqrt(expected * (1 - expected) / n) + 0.005)


def test_a_rough_facet_keeps_an_echo_a_smooth_surface_loses():
    # A beam at 74–78° incidence on a smooth bed mostly loses its echo; one ray of its fan meeting a
    # facet at low incidence brings it back (the paper's reason for the sinusoidal roughness).
    model = SpecularMissModel(70.0, 2.0)
    sonar = SonarArray((Transducer("b", 76.0, 2.0, 100.0, 0.0),), rays_per_beam=9, miss_model=model)
    n = 500
    positions = np.column_stack((np.zeros(n), np.full(n, 20.0)))
    smooth_bed = sonar.ping_many(flat(30.0), positions, np.zeros(n), np.random.default_rng(1))
    facet = np.array([[36.0, 30.5], [37.5, 25.0], [38.0, 30.5]])  # a steep bump facing the beam
    rough_bed = sonar.ping_many(flat(30.0, (facet,)), positions, np.zeros(n), np.random.default_rng(1))
    assert smooth_bed.echo.mean() < 0.2
    assert rough_bed.echo.mean() > 0.95


def test_noise_is_gaussian_with_the_configured_sigma():
    sonar = SonarArray((Transducer("down", 0.0, 3.0, 50.0, 0.2),), rays_per_beam=3, miss_model=NEVER_MISS)
    n = 5000
    positions = np.column_stack((np.zeros(n), np.full(n, 20.0)))
    reading = sonar.ping_many(flat(30.0), positions, np.zeros(n), np.random.default_rng(9))
    error = reading.ranges[:, 0] - 10.0
    assert abs(error.mean()) < 0.02
    assert error.std() == pytest.approx(0.2, rel=0.05)


def test_seeded_pings_are_deterministic():
    terrain = steep(np.random.default_rng(2))
    sonar = auv_array(range_noise_std=0.3, miss_model=SpecularMissModel(floor=0.1))
    positions = np.column_stack((np.linspace(50, 900, 64), np.full(64, 30.0)))
    pitches = np.linspace(-0.3, 0.3, 64)
    a = sonar.ping_many(terrain, positions, pitches, np.random.default_rng(5))
    b = sonar.ping_many(terrain, positions, pitches, np.random.default_rng(5))
    c = sonar.ping_many(terrain, positions, pitches, np.random.default_rng(6))
    assert np.array_equal(a.ranges, b.ranges) and np.array_equal(a.echo, b.echo)
    assert not np.array_equal(a.ranges, c.ranges)
    assert np.array_equal(a.true_ranges[a.echo & c.echo], a.true_ranges[a.echo & c.echo])


def test_ping_many_matches_single_pings():
    terrain = tank()
    sonar = tank_array(2, range_noise_std=0.0, miss_model=NEVER_MISS)
    positions = np.array([[2.0, 7.0], [12.0, 8.0], [18.0, 5.0], [25.0, 4.0]])
    many = sonar.ping_many(terrain, positions, np.zeros(4), np.random.default_rng(0))
    for v, position in enumerate(positions):
        one = sonar.ping(terrain, position, 0.0, np.random.default_rng(0))
        assert np.array_equal(one.ranges, many.ranges[v])


def test_tank_configurations():
    one, two, three = tank_array(1), tank_array(2), tank_array(3)
    assert one.names == ("forward", "downward", "upward")
    assert one.mount_angles_deg.tolist() == [90.0, 0.0, 180.0]
    assert two.mount_angles_deg.tolist() == [90.0, 0.0, 45.0]
    assert [t.steerable for t in three.transducers] == [True, False]
    with pytest.raises(ValueError):
        tank_array(4)
    # In the tank the upward sounder sees the far side (the ceiling at z = 0).
    reading = tank_array(1, range_noise_std=0.0, miss_model=NEVER_MISS).ping(tank(), (2.0, 7.0), 0.0,
                                                                            np.random.default_rng(0))
    assert reading.by_name("upward") == pytest.approx(7.0)
    assert reading.by_name("downward") == pytest.approx(3.0)


def test_steered_transducer_follows_the_motor_angle():
    sonar = tank_array(3, range_noise_std=0.0, miss_model=NEVER_MISS, rays_per_beam=1)
    terrain = flat(10.0)
    straight = sonar.ping(terrain, (0.0, 7.0), 0.0, np.random.default_rng(0), mount_angles_deg=[90.0, 0.0])
    tilted = sonar.ping(terrain, (0.0, 7.0), 0.0, np.random.default_rng(0), mount_angles_deg=[45.0, 0.0])
    assert not straight.echo[0]
    assert tilted.ranges[0] == pytest.approx(3.0 * math.sqrt(2.0))


def test_motor_respects_its_rate_limit():
    motor = TransducerMotor(angle_deg=90.0, rate_limit_deg_s=20.0)
    motor.command(30.0)
    angles = [motor.advance(0.1) for _ in range(40)]
    steps = np.abs(np.diff([90.0] + angles))
    assert np.all(steps <= 2.0 + 1e-12)
    assert angles[29] == pytest.approx(30.0) and angles[28] > 30.0  # 60° at 20°/s takes 3 s
    assert angles[-1] == 30.0
    motor.command(500.0)  # clamped to the travel
    assert motor.commanded_deg == 180.0
    assert np.allclose(slew([0.0, 0.0, 0.0], [1.0, -5.0, 10.0], 20.0, 0.1), [1.0, -2.0, 2.0])
    with pytest.raises(ValueError):
        TransducerMotor(rate_limit_deg_s=0.0)


def test_vectorised_cast_matches_plain_loop_and_chunking(monkeypatch):
    rng = np.random.default_rng(4)
    segments = rng.uniform(0, 40, size=(60, 2, 2))
    origins = rng.uniform(0, 40, size=(9, 2))
    angles = rng.uniform(0, 2 * np.pi, size=(9, 11))
    directions = geometry.direction_from_angle(angles)
    got = geometry.cast_rays(origins, directions, segments, 25.0)
    want = np.array([[geometry.cast_ray_reference(origins[v], directions[v, r], segments.tolist(), 25.0) for r in range(11)]
                     for v in range(9)])
    assert np.allclose(got, want)
    assert np.isfinite(got).any() and np.isinf(got).any()
    monkeypatch.setattr(geometry, "CHUNK_ELEMENTS", 50)  # forces one vehicle per chunk
    assert np.array_equal(geometry.cast_rays(origins, directions, segments, 25.0), got)
