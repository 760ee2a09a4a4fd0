"""The paper's claims (de Barros, Maeda, Miyajima 1995; Figs. 5, 8 and §7) on the bundled scenarios.

Each test names the claim it checks; docs/experiments.md holds the table of claims, figures and
measurements. A regression in the guidance (laws, parameters, Fig. 7, the mapper) fails here. The
full runs take 1-3 s each and are run once per module.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from aop.agents import guidance
from aop.scenario import bundled_names, load
from aop.scenario.runner import run_scenario

TANK = [f"tank-test{i}" for i in range(1, 9)]


@lru_cache(maxsize=None)
def run(name: str):
    """The full run of a bundled scenario (cached: several claims read the same run)."""
    return run_scenario(load(name))


def summary(name: str) -> dict:
    return run(name).summary


def deepest(name: str) -> float:
    """The deepest point of the run's true path (m, z positive down)."""
    return float(np.max(run(name).trajectory["z"]))


# --------------------------------------------------------------------------- one source of truth

@pytest.mark.parametrize("name", [n for n in bundled_names() if n.startswith("sim-")])
def test_simulations_fly_the_derived_guidance_constants(name):
    """The AOP pilot's laws carry guidance.simulation()'s λ, k, K_P, K_D, limits (docs/guidance.md)."""
    laws = run_scenario(load(name).with_overrides({"duration_s": 0.5})).built.pilot.laws
    params, derived = laws.params, guidance.simulation()
    for field in ("z0", "preview", "k_below", "kp", "kd", "survey_range", "collision_range"):
        assert getattr(params, field) == pytest.approx(getattr(derived, field)), field
    assert params.max_pitch_step == pytest.approx(derived.max_pitch_step, rel=1e-5)
    assert laws.speed == 1.0   # the surge speed (m/s) the constants were derived at


@pytest.mark.parametrize("name", TANK)
def test_tank_tests_fly_the_derived_guidance_constants(name):
    params = run_scenario(load(name).with_overrides({"duration_s": 0.5})).built.pilot.laws.params
    derived = guidance.tank()
    for field in ("z0", "preview", "k_below", "kp", "kd"):
        assert getattr(params, field) == pytest.approx(getattr(derived, field)), field


# ------------------------------------------------------------------------------ Figs. 5 and 8

def test_smooth_terrain_cooperative_flies_like_pursuit():
    """Figs. 5, 8: on smooth terrain the cooperative guidance behaves like velocity pursuit."""
    coop, pursuit = summary("sim-smooth-cooperative"), summary("sim-smooth-pursuit")
    assert not coop["collided"] and not pursuit["collided"]
    assert coop["mean_altitude_m"] == pytest.approx(pursuit["mean_altitude_m"], rel=0.10)
    assert abs(coop["pitch_reversals"] - pursuit["pitch_reversals"]) <= 3
    # Both keep near the reference altitude: at least 0.9 z0 from the bed all the way.
    assert min(coop["min_clearance_m"], pursuit["min_clearance_m"]) >= 0.9 * 10.0


def test_steep_terrain_cooperative_keeps_a_safe_distance():
    """Fig. 8: "a safe distance from abrupt changes in the terrain was achieved"."""
    coop, pursuit = summary("sim-steep-cooperative"), summary("sim-steep-pursuit")
    assert not coop["collided"]
    assert coop["min_clearance_m"] >= 0.5 * 10.0
    assert coop["min_clearance_m"] > 3 * pursuit["min_clearance_m"]


def test_steep_terrain_cooperative_flutters_less_than_pursuit():
    """Figs. 5, 8: "the fluttering phenomenon was reduced" (pitch reversals of at least 1°)."""
    coop, pursuit = summary("sim-steep-cooperative"), summary("sim-steep-pursuit")
    assert coop["pitch_reversals"] < pursuit["pitch_reversals"]


def test_steep_terrain_first_version_flutters_most():
    """Fig. 5: the first terrain-following law flutters on steep terrain, pursuit improves on it."""
    tf1, pursuit = summary("sim-steep-tf1"), summary("sim-steep-pursuit")
    assert tf1["pitch_reversals"] > 2 * pursuit["pitch_reversals"]


def test_steep_terrain_cooperative_does_not_dive_deeper_here():
    """Fig. 8's "could usually dive deeper" does NOT reproduce (docs/experiments.md says why):
    the cooperative pilot stays above its q3 LOS targets. Pinned so that a change shows up."""
    assert deepest("sim-steep-cooperative") < deepest("sim-steep-pursuit")
    assert summary("sim-steep-cooperative")["mean_altitude_m"] > summary("sim-steep-pursuit")["mean_altitude_m"]


def test_steep_terrain_cooperative_spends_time_in_avoidance():
    """§4.3: on steep terrain the mapper's detections keep the pilot in collision avoidance."""
    states = summary("sim-steep-cooperative")["state_time_s"]
    assert states.get("q3", 0.0) > 0.25 * summary("sim-steep-cooperative")["sim_time_s"]
    assert set(summary("sim-steep-pursuit")["state_time_s"]) == {"q0"}


# ----------------------------------------------------------------------------------- §7, tank

def test_tank_test1_comes_closest_to_collision():
    """Test 1 (Fig. 12): pure terrain following with configuration 1 ended at an imminent collision."""
    clearances = {name: summary(name)["min_clearance_m"] for name in TANK}
    assert min(clearances, key=clearances.get) == "tank-test1"
    assert clearances["tank-test1"] < 3.0 / 3     # "imminent": within a third of z0 of the bed


def test_tank_tests_2_and_3_do_better_than_test_1():
    """Tests 2-3 (configuration 2, the 45° beam): better than test 1."""
    one = summary("tank-test1")["min_clearance_m"]
    for name in ("tank-test2", "tank-test3"):
        assert not summary(name)["collided"]
        assert summary(name)["min_clearance_m"] > one + 0.3


def closest_to_plate(name: str) -> float:
    """The run's minimum clearance (m) while passing the highest hill's plate: from 2 m before the
    plate's foot to 1 m past its top (the plate is the tank terrain's first obstacle)."""
    result = run(name)
    terrain = result.built.world.terrain
    plate = terrain.obstacles[0]
    x, z = result.trajectory["x"], result.trajectory["z"]
    near = (x >= plate[:, 0].min() - 2.0) & (x <= plate[:, 0].max() + 1.0)
    return float(np.min(terrain.clearance(x[near], z[near])))


def test_tank_test3_collision_limit_3m_is_critical():
    """§7: with the collision limit at 3 m (test 3) the carriage passes closer to the plate than with
    5 m (test 2). Over the whole run both come closest at the wall (same distance): the claim is
    about the hill's plate, where eq. 5's override acts."""
    assert closest_to_plate("tank-test3") < closest_to_plate("tank-test2") - 0.2
    assert closest_to_plate("tank-test1") < closest_to_plate("tank-test3")


@pytest.mark.parametrize("name", ["tank-test4", "tank-test5", "tank-test6"])
def test_cooperative_tank_tests_keep_a_safe_distance(name):
    """Tests 4-6: the cooperative guidance keeps a safe distance (at least 0.4 z0 = 1.2 m)."""
    s = summary(name)
    assert not s["collided"]
    assert s["min_clearance_m"] >= 0.4 * 3.0
    assert s["min_clearance_m"] > summary("tank-test1")["min_clearance_m"] + 0.3


def test_tank_test5_has_no_survey_when_both_limits_are_5m():
    """Fig. 7 input 1 needs a forward echo between the collision and the survey limit: with both at
    5 m (test 5) the pilot goes straight to collision avoidance."""
    states = summary("tank-test5")["state_time_s"]
    assert "q1" not in states and states.get("q3", 0.0) > 0.0
    assert summary("tank-test6")["state_time_s"].get("q1", 0.0) > 0.0


# "Enters the valley": the tank terrain's valley is the stretch between the low hill and the plate
# where the bed lies below the flat floor; a run enters it when, over that stretch, it goes deeper
# than the reference altitude above the floor (floor depth − z0), i.e. it follows the bed down.
def valley_entry_depth(name: str) -> tuple[float, float]:
    """(the run's deepest z over the valley, the threshold floor − z0) (m)."""
    result = run(name)
    terrain = result.built.world.terrain
    x, z = result.trajectory["x"], result.trajectory["z"]
    bed = np.interp(x, terrain.profile_x, terrain.profile_depth)
    floor = float(terrain.profile_depth[0])
    plate_foot = float(terrain.profile_x[np.argmax(terrain.profile_depth)])
    dip = (bed > floor + 0.5) & (x > 0.3 * x.max()) & (x <= plate_foot + 1.0)
    assert dip.any(), "the tank terrain has no valley"
    return float(z[dip].max()), floor - 3.0


def enters_valley(name: str) -> bool:
    deepest_z, threshold = valley_entry_depth(name)
    return deepest_z > threshold


def test_tank_test8_fixed_beams_13m_does_not_enter_the_valley():
    """Test 8 (Fig. 16): with fixed beams and the 13 m survey limit the carriage keeps out of the
    valley — while test 6, the same sonar with the 5 m limit, follows the bed into it."""
    assert not enters_valley("tank-test8")
    assert enters_valley("tank-test6")


@pytest.mark.xfail(strict=True, reason="not reproduced: the map never reports z0 of free space over "
                   "the hill's (ideal-sensor) top before the carriage climbs (docs/experiments.md)")
def test_tank_test7_steerable_beam_enters_the_valley():
    """Test 7 (Fig. 15): the steered forward beam finds free space and the carriage enters the
    valley — which test 8, the same 13 m survey limit with fixed beams, does not (Fig. 16)."""
    assert enters_valley("tank-test7")
    assert not enters_valley("tank-test8")


@pytest.mark.xfail(strict=True, reason="not reproduced: the map never reports z0 of free space over "
                   "the hill's (ideal-sensor) top before the carriage climbs (docs/experiments.md)")
def test_tank_test7_survey_ends_when_enough_free_space_is_reported():
    """§7: "the search for free spaces is activated and finishes as soon as enough free spaces are
    found", and the beam "returns to the original direction after enough free space is reported by
    the mapper": the first survey (q1) ends by input 2 on the mapper's report of free space (z0
    over the reference), the beam is back at 90° within a few samples, and the survey is short —
    shorter than test 8's, whose fixed beams never see over the hill."""
    events = run_scenario(load("tank-test7"), keep_trace=True).trace.events
    pilot = [e for e in events if e["kind"] == "pilot"]
    first = next(i for i, e in enumerate(pilot) if e["state"] == "q1")
    end = next(i for i in range(first, len(pilot)) if pilot[i]["state"] != "q1")
    assert pilot[end]["symbol"] == 2 and pilot[end]["mapper_free"] is True
    pings = [e["msg"]["content"][1] for e in events
             if e["kind"] == "send" and e["msg"]["from"] == "plant"]
    steered = [p["mount_deg"][1] for p in pings if pilot[first]["t"] <= p["time"] <= pilot[end]["t"] + 2.0]
    assert max(steered) > 95.0                    # the beam did turn up over the obstacle
    after = [p["mount_deg"][1] for p in pings if pilot[end]["t"] + 2.0 < p["time"] < pilot[end]["t"] + 4.0]
    assert after and all(abs(a - 90.0) < 1.0 for a in after)
    q1 = {name: summary(name)["state_time_s"].get("q1", 0.0) for name in ("tank-test7", "tank-test8")}
    assert q1["tank-test7"] < q1["tank-test8"]
    assert math.isclose(sum(summary("tank-test7")["state_time_s"].values()), 150.0, abs_tol=0.5)


def test_tank_test7_steered_beam_looks_over_the_obstacle_not_at_the_far_side():
    """The survey's beam aims over the reference obstacle inside the mapper's window (Fig. 6), so
    the tank's far side does not become the highest obstacle and the carriage does not climb to
    it (before: the beam aimed z0 above the hill top, the reference jumped to the far side's echo
    and the path ended at z = -3 m, through the wall)."""
    s = summary("tank-test7")
    assert not s["collided"] and s["min_clearance_m"] > 0.4 * 3.0
    assert float(np.min(run("tank-test7").trajectory["z"])) > 3.0 - 1.0   # near the hill top - z0


@pytest.mark.parametrize("name", TANK)
def test_tank_runs_stay_inside_the_tank(name):
    """The tank's far side (z = 0) is a wall (a solid ceiling): no run reaches or passes it."""
    result = run(name)
    assert not result.summary["collided"]
    assert float(np.min(result.trajectory["z"])) > 0.5
