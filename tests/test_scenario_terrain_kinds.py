"""A scenario names any terrain kind of the registry (`terrain.generator = "canyon"` with its params),
validated by the registry's own checks with located errors; `aop run --terrain corpus:NAME`; a
terrain of the other scale (tank under the vehicle, vehicle under the carriage) is refused."""

from __future__ import annotations

import numpy as np
import pytest

from aop.cli import main
from aop.plants import terrain_kinds
from aop.scenario import ScenarioError, corpus, load, parse_scenario
from aop.scenario.build import make_terrain
from aop.scenario.runner import run_scenario

VEHICLE = """\
name = "canyon-run"
duration_s = 20.0

[plant]
kind = "vehicle"
altitude_m = 10.0

[terrain]
generator = "canyon"
seed = 3
params = { length = 600, n_canyons = 2, incision = "20,30" }

[guidance]
mode = "pursuit"

[agents.pilot]
program = "pilot"
transputer = "t0"

[network]
processors = { t0 = {} }
"""


def problems_of(text: str) -> list[tuple[int, str, str]]:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, "s.toml")
    return [(p.line, p.key, p.message) for p in caught.value.problems]


def test_a_scenario_draws_a_registry_kind_as_aop_terrain_make_does():
    scenario = parse_scenario(VEHICLE, "s.toml")
    bed = make_terrain(scenario, np.random.SeedSequence(0))
    made = terrain_kinds.make("canyon", 3, length=600.0, n_canyons=2, incision=(20.0, 30.0))
    assert np.array_equal(bed.profile_x, made.profile_x)
    assert np.array_equal(bed.profile_depth, made.profile_depth)
    assert bed.ceiling == 0.0 and not bed.ceiling_solid          # the vehicle's sea surface


def test_without_terrain_seed_the_kind_draws_from_the_scenario_seed():
    text = VEHICLE.replace("seed = 3\n", "")
    a = make_terrain(parse_scenario(text, "s.toml"), np.random.SeedSequence(1))
    b = make_terrain(parse_scenario(text, "s.toml"), np.random.SeedSequence(1))
    c = make_terrain(parse_scenario(text, "s.toml"), np.random.SeedSequence(2))
    assert np.array_equal(a.profile_depth, b.profile_depth)
    assert not np.array_equal(a.profile_depth, c.profile_depth)


def test_a_registry_kind_flies():
    result = run_scenario(load("sim-steep-pursuit").with_overrides(
        {"terrain.generator": "seamount", "terrain.seed": 2, "terrain.params": {"length": 500.0},
         "duration_s": 15.0}))
    assert result.built.world.terrain.name == "seamount"
    assert not result.summary["collided"]


@pytest.mark.parametrize("params, key, fragment", [
    ('{ length = 600, incision = "a,b" }', "terrain.params.incision", "MIN,MAX"),
    ('{ length = 600, wall_slope_deg = "20,95" }', "terrain.params.wall_slope_deg", "less than 90"),
    ('{ length = 600, n_canyons = 2.5 }', "terrain.params.n_canyons", "an integer"),
    ('{ length = 600, bogus = 1 }', "terrain.params.bogus", "unknown parameter 'bogus'"),
    ('{ length = 600, shelf_depth = 5 }', "terrain.params", "leaves room for z0"),
])
def test_bad_kind_parameters_are_located_errors(params, key, fragment):
    text = VEHICLE.replace('{ length = 600, n_canyons = 2, incision = "20,30" }', params)
    (line, where, message), = problems_of(text)
    assert where == key and line == 11 and fragment in message


def test_an_unknown_generator_lists_the_kinds():
    (line, key, message), = problems_of(VEHICLE.replace('"canyon"', '"rocky"'))
    assert key == "terrain.generator" and "rocky" in message and "canyon" in message


@pytest.mark.parametrize("scenario, override, scale", [
    ("sim-steep-cooperative", {"terrain.generator": "tank_walls"}, "tank"),
    ("sim-steep-cooperative", {"terrain.csv": str(corpus.path("tank/tank-1"))}, "tank"),
    ("tank-test4", {"terrain.generator": "canyon"}, "vehicle"),
    ("tank-test4", {"terrain.csv": str(corpus.path("vehicle/canyon-1"))}, "vehicle"),
])
def test_a_terrain_of_the_other_scale_is_refused(scenario, override, scale):
    with pytest.raises(ScenarioError) as caught:
        load(scenario).with_overrides(override)
    message = caught.value.problems[0].render()
    assert f"is a {scale}-scale terrain" in message and "but the plant is the" in message


def test_a_sweep_over_the_other_scale_is_an_error_before_any_run(tmp_path, capsys):
    out = tmp_path / "rows.csv"
    status = main(["sweep", "sim-steep-pursuit", "--seeds", "0", "--terrain", "corpus:tank/tank-1",
                   "--out", str(out), "--no-progress"])
    assert status == 2 and not out.exists()
    assert "tank/tank-1 is a tank-scale terrain, but the plant is the vehicle" in capsys.readouterr().err


def test_aop_run_takes_a_corpus_profile(tmp_path, capsys):
    summary = tmp_path / "s.json"
    status = main(["run", "tank-test1", "--terrain", "corpus:tank/tank_walls-1", "--duration", "5",
                   "--summary", str(summary), "--no-progress"])
    assert status == 0 and summary.exists()
    assert main(["run", "tank-test1", "--terrain", "corpus:tank/tank_walls-*", "--no-progress"]) == 2
    assert "names 4 corpus profiles" in capsys.readouterr().err
    assert main(["run", "tank-test1", "--terrain", "corpus:nowhere", "--no-progress"]) == 2
    assert "matches no corpus profile" in capsys.readouterr().err
