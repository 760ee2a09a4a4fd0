"""The world's new inputs and outputs at the front doors: terrain.ceiling, duration_s = "course",
aop run --duration course / --set, the diverged plant's exit status, and what --seed does not change."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aop.cli import main
from aop.plants.carriage import Carriage
from aop.plants.terrain import Terrain
from aop.scenario import ScenarioError, load, parse_scenario
from aop.scenario.build import RunInputError, build, course_end_of, derive_seeds, make_terrain

MINIMAL = """\
name = "minimal"
duration_s = 60.0

[plant]
kind = "carriage"
altitude_m = 3.0

[terrain]
generator = "tank"

[guidance]
mode = "tf1"

[agents.pilot]
program = "pilot"
transputer = "t0"

[network]
processors = { t0 = {} }
"""


def run(capsys, *argv):
    status = main(["run", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def terrain_of(scenario):
    return make_terrain(scenario, derive_seeds(scenario.seed)["terrain"])


# -- terrain.ceiling ----------------------------------------------------------------------------------

@pytest.fixture
def bed_csv(tmp_path):
    path = tmp_path / "bed.csv"
    path.write_text("x,depth\n0,12\n20,11\n40,12\n")
    return path


def test_a_csv_terrain_keeps_the_tank_walls_under_a_carriage(bed_csv):
    tank = terrain_of(load("tank-test1").with_overrides({"terrain.csv": str(bed_csv)}))
    assert tank.ceiling == 0.0 and tank.ceiling_solid and tank.surface is None
    sea = terrain_of(load("sim-steep-tf1").with_overrides({"terrain.csv": str(bed_csv)}))
    assert sea.ceiling == 0.0 and not sea.ceiling_solid and sea.surface == 0.0


def test_the_ceiling_key_overrides_the_default(bed_csv):
    vehicle_in_a_box = load("sim-steep-tf1").with_overrides({"terrain.ceiling": "solid"})
    assert terrain_of(vehicle_in_a_box).ceiling_solid
    open_tank = load("tank-test1").with_overrides({"terrain.ceiling": "surface", "terrain.ceiling_depth_m": -1.0})
    terrain = terrain_of(open_tank)
    assert terrain.surface == -1.0 and not terrain.ceiling_solid


def test_bad_ceiling_values_are_located():
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(MINIMAL.replace('generator = "tank"', 'generator = "tank"\nceiling = "glass"'), "s.toml")
    assert "s.toml:10: error: terrain.ceiling: unknown ceiling 'glass'" in str(caught.value)


def test_a_start_above_the_ceiling_is_bad_input():
    scenario = load("sim-steep-tf1").with_overrides({"terrain.ceiling_depth_m": 80.0})
    with pytest.raises(RunInputError, match="not below the sea surface"):
        build(scenario)


def test_with_ceiling_keeps_bed_and_obstacles():
    bed = Terrain(np.array([0.0, 10.0]), np.array([5.0, 5.0]),
                  obstacles=(np.array([[4.0, 5.0], [5.0, 5.0], [5.0, 3.0]]),), ceiling=0.0)
    walled = bed.with_ceiling(1.0, solid=True)
    assert walled.is_solid(2.0, 0.5) and not bed.is_solid(2.0, 0.5)
    assert np.array_equal(walled.profile_depth, bed.profile_depth) and len(walled.obstacles) == 1
    assert bed.with_ceiling(None).ceiling is None and bed.with_ceiling(None).surface is None


def test_the_carriage_is_held_at_an_open_ceiling():
    carriage = Carriage(x=0.0, z=0.5, surface=0.0)
    carriage.command(-0.3)
    for _ in range(40):
        carriage.step(0.1)
    assert carriage.at_surface and carriage.position[1] == 0.0 and carriage.state.vz == 0.0
    carriage.command(0.3)
    for _ in range(10):
        carriage.step(0.1)
    assert not carriage.at_surface and carriage.position[1] > 0.1


# -- duration = "course" ------------------------------------------------------------------------------

def test_course_duration_in_a_scenario_file():
    scenario = parse_scenario(MINIMAL.replace("duration_s = 60.0", 'duration_s = "course"'))
    assert scenario.duration_s == "course"
    with pytest.raises(ScenarioError, match='or "course"'):
        parse_scenario(MINIMAL.replace("duration_s = 60.0", 'duration_s = "whole"'))


def test_course_end_is_the_end_less_the_sonar_range_capped_at_five_percent():
    tank = load("tank-test1")                   # 30 m tank, 20 m sounders: 5 % of 30 m wins
    assert course_end_of(tank, terrain_of(tank)) == pytest.approx(30.0 - 1.5)
    sim = load("sim-steep-tf1").with_overrides({"terrain.params": {"length": 2000.0}})
    assert course_end_of(sim, terrain_of(sim)) == pytest.approx(2000.0 - 50.0)


def test_aop_run_duration_course_flies_to_the_course_end(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, "tank-test4", "--duration", "course", "--no-progress", "--summary", str(summary))
    assert status == 0, err
    data = json.loads(summary.read_text())
    # 28.5 m at 0.2 m/s: stopped at the course end, far before the 285 s hard cap
    assert data["sim_time_s"] == pytest.approx(28.5 / 0.2, abs=0.2)
    assert data["course_fraction"] == pytest.approx(0.95, abs=0.01)
    assert "95 % of the terrain's length flown" in out


def test_a_start_beyond_the_course_end_is_bad_input(capsys):
    status, _, err = run(capsys, "tank-test4", "--duration", "course", "--set", "plant.x_m=29", "--no-progress")
    assert status == 2 and "duration_s: the course ends at x = 28.5 m" in err and "Traceback" not in err


# -- --set --------------------------------------------------------------------------------------------

def test_set_changes_a_key(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, _, err = run(capsys, "tank-test4", "--duration", "2", "--no-progress", "--summary", str(summary),
                         "--set", "guidance.z0_m=2.5", "--set", "plant.altitude_m=2.5")
    assert status == 0, err
    assert json.loads(summary.read_text())["mean_altitude_m"] == pytest.approx(2.5, abs=0.05)


@pytest.mark.parametrize("argv, words", [
    (["--set", "guidance.z0_m=2,3"], "aop run takes one value, got 2"),
    (["--set", "seed=3", "--seed", "4"], "also given as --seed"),
    (["--set", "guidance.z0_m=2", "--set", "guidance.z0_m=3"], "given twice"),
    (["--set", "guidance.z0=2"], "unknown key 'z0'"),
    (["--set", "nokey"], "expected KEY="),
])
def test_bad_set_is_one_error_and_exit_2(capsys, argv, words):
    status, out, err = run(capsys, "tank-test4", "--duration", "1", "--no-progress", *argv)
    assert status == 2 and out == "" and words in err and "Traceback" not in err


# -- a diverged plant ---------------------------------------------------------------------------------

def test_the_issue_pitch_case_stops_with_exit_5_and_no_output(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, "sim-steep-cooperative", "--set", "plant.pitch_deg=89.9999",
                           "--duration", "60", "--no-progress", "--summary", str(summary))
    assert status == 5 and out == ""
    assert "error: the vehicle left its model's envelope at t = " in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# -- --seed and the terrain ---------------------------------------------------------------------------

def test_seed_does_not_change_a_pinned_terrain_but_terrain_seed_does():
    base = load("sim-steep-pursuit")
    assert base.terrain.seed is not None          # the bundled scenarios pin it (docs/scenarios.md)
    same = terrain_of(base.with_overrides({"seed": 7}))
    other = terrain_of(base.with_overrides({"terrain.seed": 7}))
    reference = terrain_of(base)
    assert np.array_equal(same.profile_depth, reference.profile_depth)
    assert not np.array_equal(other.profile_depth[: min(other.profile_depth.size, reference.profile_depth.size)],
                              reference.profile_depth[: min(other.profile_depth.size, reference.profile_depth.size)])


def test_the_printed_summary_shows_surfacing_and_faults():
    from aop.cli_run import format_summary

    summary = {"scenario": "s", "seed": 1, "sim_time_s": 100.0, "distance_m": 99.0, "collided": False,
               "collision_time_s": None, "min_clearance_m": 8.0, "hull_radius_m": 0.3,
               "mean_altitude_m": 10.0, "altitude_rms_error_m": 1.0, "pitch_reversals": 3,
               "state_time_s": {"q0": 100.0}, "messages": 10, "deadline_misses": 0,
               "realtime_factor": 100.0, "wall_time_s": 1.0, "surfaced": True, "surface_time_s": 42.5,
               "altitude_p05_m": 9.0, "altitude_p50_m": 10.0, "altitude_p95_m": 12.0,
               "max_pitch_deg": 26.5, "course_fraction": 0.95,
               "faults": [{"spec": "kill:mapper@5", "kind": "kill", "activated_at": 5.0, "processes_killed": 6},
                          {"spec": "drop:sonar->pilot:0.3", "kind": "drop", "activated_at": None, "lost": 0}]}
    text = format_summary(summary)
    assert "SURFACED: 42.5 s at the sea surface" in text
    assert "kill:mapper@5 (acted at 5.0 s; processes_killed 6)" in text
    assert "drop:sonar->pilot:0.3 (never acted; lost 0)" in text
    assert "p05 / p50 / p95 9.00 / 10.00 / 12.00 m in water" in text and "26.5 deg" in text
    assert "(hull radius 0.30 m)" in text
    quiet = format_summary(summary | {"surfaced": False, "surface_time_s": 0.0, "faults": []})
    assert "never surfaced" in quiet and "faults           none" in quiet
