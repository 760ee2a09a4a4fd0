"""The reference pilots and the plain-Python closed loop: behaviour on our terrains and the paper's claims."""

import math

import numpy as np
import pytest

from aop.agents import guidance as g
from aop.agents import reference_loop as rl
from aop.agents.cooperative import BeamLayout, CooperativePilot, Percept
from aop.plants import sonar as S
from aop.plants import terrain as T
from aop.plants.grid import WindowSearchResult
from aop.scenario import metrics

SIM = BeamLayout.from_angles([0.0, 30.0, 60.0, 90.0])


def answer(x, z, free):
    return WindowSearchResult(True, x, z, 0, 0, free, 5.0 if free else 0.0, 0, 0, 1)


class FakeMapper:
    def __init__(self, result):
        self.result, self.origins = result, []

    def __call__(self, origin):
        self.origins.append(origin)
        return self.result


def percept(forward, echo=True, x=0.0, z=50.0, angles=(0.0, 30.0, 60.0, 90.0)):
    r = np.array([10.0, 10 / math.cos(math.radians(25)), 10 / math.cos(math.radians(55)), forward])
    return Percept(x, z, 0.0, 0.0, r, np.array([True, True, True, echo]), np.array(angles))


def test_terrain_following_state_never_asks_the_mapper_without_a_forward_obstacle():
    mapper = FakeMapper(answer(0, 0, True))
    pilot = CooperativePilot(g.simulation(), SIM, mapper)
    out = pilot.step(percept(50.0, echo=False))
    assert (out.state, out.symbol, out.asked_mapper, mapper.origins) == ("q0", 0, False, [])


def test_input_1_asks_about_the_forward_obstacle_and_turns_up_when_not_free():
    mapper = FakeMapper(answer(40.0, 45.0, free=False))
    pilot = CooperativePilot(g.simulation(), SIM, mapper)
    out = pilot.step(percept(40.0))
    assert out.symbol == 1 and out.asked_mapper and out.next_state == "q1"
    assert mapper.origins[0] == pytest.approx((40.0, 50.0))
    assert out.reference == (40.0, 45.0) and out.los_target == (40.0, 35.0)
    # the LOS is flown as a line: its angle over the vehicle's steady flight-path gain
    assert out.angle == pytest.approx(math.atan2(15.0, 40.0) / g.flight_path_gain(1.0))
    assert out.angle > out.law.delta


def test_input_1_with_free_space_keeps_following_the_terrain():
    pilot = CooperativePilot(g.simulation(), SIM, FakeMapper(answer(40.0, 45.0, free=True)))
    out = pilot.step(percept(40.0))
    assert out.next_state == "q1" and out.los_target is None
    assert out.angle == pytest.approx(g.pitch_command(0.0, out.law.delta, g.simulation()))
    out = pilot.step(percept(50.0, echo=False, x=1.0))     # survey: mapper reports free → attention
    assert out.asked_mapper and out.symbol == 2 and out.next_state == "q2"


def test_input_5_aims_the_los_at_the_obstacle_less_z0_and_passing_it_ends_the_maneuver():
    mapper = FakeMapper(answer(0, 0, True))
    pilot = CooperativePilot(g.simulation(), SIM, mapper)
    out = pilot.step(percept(20.0))
    assert out.symbol == 5 and out.next_state == "q3" and not out.asked_mapper
    assert out.los_target == pytest.approx((20.0, 40.0))
    # the line (26.6°) over the flight-path gain is beyond the pitch limit: the steepest climb
    assert out.angle == pytest.approx(min(g.simulation().pitch_limit, math.atan2(10.0, 20.0) / g.flight_path_gain(1.0)))
    mapper.result = WindowSearchResult(False, math.nan, math.nan, -1, -1, False, 0.0, 0, 0, 0)
    out = pilot.step(percept(50.0, echo=False, x=21.0))
    assert out.symbol == 4 and out.next_state == "q0" and out.reference is None


def test_survey_steers_the_forward_beam_and_returns_it_when_free_space_is_reported():
    layout = BeamLayout.from_angles([90.0, 0.0])
    mapper = FakeMapper(answer(5.0, 47.0, free=False))
    pilot = CooperativePilot(g.tank(13.0, 3.0), layout, mapper, law="tf1", platform="carriage",
                             speed=0.2, steerable=True)
    p = Percept(0.0, 47.0, 0.0, 0.0, np.array([8.0, 3.0]), np.array([True, True]), np.array([90.0, 0.0]))
    out = pilot.step(p)
    assert out.next_state == "q1" and out.beam_command_deg > 90.0 and out.speed < 0
    mapper.result = answer(5.0, 47.0, free=True)
    steered = Percept(0.4, 47.0, 0.0, 0.0, np.array([20.0, 3.0]), np.array([False, True]),
                      np.array([out.beam_command_deg, 0.0]))
    out = pilot.step(steered)
    assert out.symbol == 2 and out.next_state == "q2" and out.beam_command_deg == 90.0


def test_flat_bed_converges_to_z0_without_reversals_after_the_transient():
    for mode in ("tf1", "pursuit"):
        tr = rl.run_reference(rl.flat(), mode, duration=120.0, seed=2, start_altitude=16.0)
        late = tr.t > 60.0
        altitude = 60.0 - tr.z[late]
        assert np.all(np.abs(altitude - 10.0) < 0.3), mode
        assert metrics.pitch_reversals(tr.theta[late]) == 0, mode


def test_same_seed_same_trajectory():
    a = rl.run_reference(rl.step(), "cooperative", duration=30.0, seed=4)
    b = rl.run_reference(rl.step(), "cooperative", duration=30.0, seed=4)
    np.testing.assert_array_equal(a.z, b.z)
    assert list(a.state) == list(b.state)


@pytest.mark.parametrize("terrain", [rl.step(), rl.ramp(), rl.ramp(slope_deg=45.0, height=20.0)])
def test_cooperative_clears_steps_and_ramps_with_margin(terrain):
    tr = rl.run_reference(terrain, "cooperative", duration=150.0, seed=1)
    s = tr.summary(terrain, 10.0)
    assert not s["collided"] and s["min_clearance_m"] > 5.0
    assert tr.asked.any() and "q3" in set(tr.state)


def test_smooth_terrain_cooperative_matches_pursuit():
    terrain = T.smooth(np.random.default_rng(3), length=600.0)
    runs = [rl.run_reference(terrain, m, duration=120.0, seed=1).summary(terrain, 10.0)
            for m in ("pursuit", "cooperative")]
    assert abs(runs[0]["mean_altitude_m"] - runs[1]["mean_altitude_m"]) < 0.5
    assert abs(runs[0]["pitch_reversals"] - runs[1]["pitch_reversals"]) <= 2


def test_steep_terrain_cooperative_keeps_clearance_and_flutters_less_than_pursuit():
    terrain = T.steep(np.random.default_rng(5), length=400.0)
    pursuit, coop = [rl.run_reference(terrain, m, duration=300.0, seed=1).summary(terrain, 10.0)
                     for m in ("pursuit", "cooperative")]
    assert not coop["collided"]
    assert coop["min_clearance_m"] > 2 * pursuit["min_clearance_m"]
    assert coop["pitch_reversals"] < pursuit["pitch_reversals"]


def test_tank_pure_terrain_following_comes_closest_and_cooperative_tests_4_to_6_do_not_collide():
    terrain = T.tank()

    def run(mode, config, survey, collision):
        return rl.run_reference(terrain, mode, plant="carriage", sonar=S.tank_array(config),
                                params=g.tank(survey, collision), duration=150.0, seed=1).summary(terrain, 3.0)

    test1 = run("tf1", 1, 5.0, 5.0)
    cooperative = [run("cooperative", 1, 5.0, 3.0), run("cooperative", 2, 5.0, 5.0), run("cooperative", 2, 5.0, 3.0)]
    assert not any(s["collided"] for s in cooperative)
    assert test1["min_clearance_m"] < 1.0
    assert all(s["min_clearance_m"] > test1["min_clearance_m"] + 0.4 for s in cooperative)
