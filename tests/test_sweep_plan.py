"""The plan of a sweep: parsing of seeds and settings, the product's order, validation up front, and
run specs that travel to other processes."""

from __future__ import annotations

import pickle
import shutil

import pytest

from aop.scenario import bundled_dir, load, parse_scenario
from aop.sweep import RunSpec, SweepError, parse_seed_range, parse_setting, plan
from aop.sweep.plan import MAX_RUNS


# --------------------------------------------------------------------------------------- parsing

def test_seed_range_is_inclusive():
    assert parse_seed_range("0-9") == list(range(10))
    assert parse_seed_range("3") == [3]
    assert parse_seed_range(" 4 - 6 ") == [4, 5, 6]


@pytest.mark.parametrize("text", ["5-2", "-1", "a-b", "1.5", "1-", "", "1-2-3"])
def test_bad_seed_ranges_are_refused(text):
    with pytest.raises(SweepError) as caught:
        parse_seed_range(text)
    assert caught.value.problems[0].startswith("error: --seeds: ")


def test_setting_values_are_read_as_toml():
    assert parse_setting("guidance.z0_m=8,10.5") == ("guidance.z0_m", [8, 10.5])
    assert parse_setting("navigation.enabled=true,false") == ("navigation.enabled", [True, False])
    assert parse_setting("sonar.angles_deg=[0, 30],[0,90]") == ("sonar.angles_deg", [[0, 30], [0, 90]])
    assert parse_setting('name="a,b","c"') == ("name", ["a,b", "c"])


def test_bare_words_are_strings():
    assert parse_setting("guidance.mode=pursuit,cooperative") == ("guidance.mode", ["pursuit", "cooperative"])


@pytest.mark.parametrize("text", ["guidance.z0_m", "=1,2", "guidance.z0_m=", "guidance.z0_m=1,,2"])
def test_bad_settings_are_refused(text):
    with pytest.raises(SweepError) as caught:
        parse_setting(text)
    assert caught.value.problems[0].startswith("error: --set")


# ------------------------------------------------------------------------------------------ plans

def test_plan_is_settings_by_seeds_by_terrains_in_order(tmp_path):
    bed_a, bed_b = tmp_path / "a.csv", tmp_path / "b.csv"
    bed_a.write_text("x,depth\n-50,5\n500,5\n")
    bed_b.write_text("x,depth\n-50,6\n500,6.5\n")
    specs = plan(load("tank-test4"), seeds=[3, 4],
                 settings={"guidance.z0_m": [2.5, 3.0], "guidance.lambda_m": [2.0, 3.0, 4.0]},
                 terrains=[str(bed_a), str(bed_b)])
    assert len(specs) == 2 * 3 * 2 * 2
    assert [s.index for s in specs] == list(range(24))
    first = specs[:4]
    assert [(s.seed, s.terrain) for s in first] == [(3, str(bed_a)), (3, str(bed_b)), (4, str(bed_a)),
                                                    (4, str(bed_b))]
    assert all(s.settings == {"guidance.z0_m": 2.5, "guidance.lambda_m": 2.0} for s in first)
    assert specs[4].settings == {"guidance.z0_m": 2.5, "guidance.lambda_m": 3.0}
    assert specs[-1].settings == {"guidance.z0_m": 3.0, "guidance.lambda_m": 4.0}
    scenario = specs[5].load()
    assert (scenario.seed, scenario.guidance.lambda_m, scenario.terrain.csv.name) == (3, 3.0, "b.csv")


def test_plan_without_terrains_keeps_the_scenarios_own():
    specs = plan("tank-test4", seeds=range(2))
    assert [(s.seed, s.terrain, s.settings) for s in specs] == [(0, None, {}), (1, None, {})]
    assert specs[0].load().terrain.generator == load("tank-test4").terrain.generator


def test_an_overridden_scenario_is_reproduced_by_its_specs():
    base = load("tank-test4").with_overrides({"guidance.z0_m": 2.0, "duration_s": 7.0})
    spec = plan(base, seeds=[1], settings={"guidance.lambda_m": [4.0]})[0]
    assert spec.scenario == "tank-test4" and spec.text is None
    scenario = spec.load()
    assert (scenario.guidance.z0_m, scenario.duration_s, scenario.guidance.lambda_m) == (2.0, 7.0, 4.0)


def test_a_scenario_file_travels_as_its_text(tmp_path):
    path = tmp_path / "mission.toml"
    shutil.copy(bundled_dir() / "tank-test4.toml", path)
    spec = plan(str(path), seeds=[2])[0]
    path.unlink()    # the worker needs the text, not the file
    assert spec.text is not None
    assert spec.load().name == "tank-test4" and spec.load().seed == 2


def test_specs_pickle():
    spec = plan("tank-test4", seeds=[0], settings={"guidance.z0_m": [2.5]})[0]
    copy = pickle.loads(pickle.dumps(spec))
    assert isinstance(copy, RunSpec) and copy == spec
    assert copy.overrides() == {"guidance.z0_m": 2.5, "seed": 0}


def test_a_scenario_without_a_file_is_refused():
    text = (bundled_dir() / "tank-test4.toml").read_text()
    with pytest.raises(SweepError, match="save it as a .toml file"):
        plan(parse_scenario(text), seeds=[0])


def test_every_problem_is_reported_before_anything_runs(tmp_path):
    bad_bed = tmp_path / "bed.csv"
    bad_bed.write_text("x,depth\n0,5\n0,6\n")
    with pytest.raises(SweepError) as caught:
        plan("tank-test4", seeds=[0, 1], terrains=[str(tmp_path / "missing.csv"), str(bad_bed)],
             settings={"guidance.z0": [3.0], "guidance.z0_m": [-1.0, 2.0], "seed": [1]})
    problems = caught.value.problems
    assert "error: --set seed: give seeds with --seeds (plan(seeds=...)), not as a setting" in problems
    assert any("missing.csv: error: cannot read the terrain file" in p for p in problems)
    assert any(p.startswith(f"{bad_bed}:3: error: x must be strictly increasing") for p in problems)
    assert any("guidance.z0: unknown key 'z0'; did you mean 'z0_m'?" in p for p in problems)
    assert "<override>: error: guidance.z0_m: must be greater than 0, got -1" in problems
    assert len(problems) == len(set(problems)), "each problem once, not once per run"


def test_bad_seeds_are_refused():
    with pytest.raises(SweepError, match="expected integers >= 0"):
        plan("tank-test4", seeds=[0, -1])
    with pytest.raises(SweepError, match="no seeds given"):
        plan("tank-test4", seeds=[])


def test_a_sweep_too_large_to_plan_is_refused_before_it_is_built():
    with pytest.raises(SweepError, match=f"holds 100000000 seeds; a sweep runs at most {MAX_RUNS}"):
        parse_seed_range("1-100000000")
    assert len(parse_seed_range(f"1-{MAX_RUNS}")) == MAX_RUNS
    with pytest.raises(SweepError, match=f"has {MAX_RUNS + 1000} runs"):
        plan("tank-test4", seeds=range(MAX_RUNS // 100 + 10), settings={"guidance.z0_m": list(range(1, 101))})
    many = {f"k{i}": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10] for i in range(6)}
    with pytest.raises(SweepError, match="more than 100000 combinations"):
        plan("tank-test4", seeds=[0], settings=many)
