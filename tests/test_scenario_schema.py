"""The scenario format: strict validation with located errors, overrides, and the bundled scenarios."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from aop.scenario import (OVERRIDE_SOURCE, Scenario, ScenarioError, bundled_dir, bundled_names, load,
                          load_scenario, parse_scenario, resolve)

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

EXPECTED_BUNDLED = sorted(
    ["sim-smooth-pursuit", "sim-smooth-cooperative", "sim-steep-tf1", "sim-steep-pursuit",
     "sim-steep-cooperative"] + [f"tank-test{n}" for n in range(1, 9)])


def problems_of(text: str, path: str = "s.toml") -> list[tuple[int, str, str]]:
    """(line, key, message) of every problem `text` has."""
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, path)
    return [(p.line, p.key, p.message) for p in caught.value.problems]


def single_problem(text: str) -> tuple[int, str, str]:
    found = problems_of(text)
    assert len(found) == 1, found
    return found[0]


def test_minimal_scenario_loads_with_defaults():
    scenario = parse_scenario(MINIMAL, "s.toml")
    assert scenario.name == "minimal"
    assert scenario.seed == 0
    assert scenario.plant.params.forward_speed_m_s == 0.2
    assert scenario.plant.params.transversal_limit_m_s == 0.3
    assert scenario.sonar.beams_deg == (0.0, 30.0, 60.0, 90.0)
    assert scenario.sonar.max_range_m == 50.0
    assert scenario.mapper.cells == 500 and scenario.mapper.window_cells == 50
    assert scenario.network.bandwidth_mbit_s == 20.0
    assert scenario.agents["pilot"].program.name == "pilot.aop"
    assert scenario.agents["pilot"].period_s is None


def test_scenario_tree_is_frozen():
    scenario = parse_scenario(MINIMAL)
    with pytest.raises(AttributeError):
        scenario.guidance.z0_m = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        scenario.agents["x"] = scenario.agents["pilot"]  # type: ignore[index]


# -- unknown keys, located ---------------------------------------------------------------------------

def test_unknown_top_level_key_names_its_line():
    text = MINIMAL.replace('duration_s = 60.0\n', 'duration_s = 60.0\ncolour = "red"\n')
    line, key, message = single_problem(text)
    assert (line, key) == (3, "colour")
    assert "unknown key 'colour'" in message


def test_unknown_nested_key_suggests_the_right_one():
    text = MINIMAL.replace('mode = "tf1"\n', 'mode = "tf1"\nz0 = 8.0\n')
    line, key, message = single_problem(text)
    assert (line, key) == (13, "guidance.z0")
    assert "did you mean 'z0_m'" in message


def test_unknown_key_in_inline_table_and_dotted_key():
    text = MINIMAL.replace("processors = { t0 = {} }", "processors = { t0 = { mipz = 3 } }")
    assert single_problem(text)[:2] == (19, "network.processors.t0.mipz")
    text = MINIMAL.replace('kind = "carriage"\n', 'kind = "carriage"\ncarriage.speed = 1\n')
    assert single_problem(text)[:2] == (6, "plant.carriage.speed")


def test_unknown_key_in_array_of_tables_names_the_element():
    text = MINIMAL + '\n[[faults]]\nspec = "kill:mapper@60"\n\n[[faults]]\nspec = "x"\nwhen = 3\n'
    line, key, _ = single_problem(text)
    assert (line, key) == (26, "faults[1].when")


# -- wrong types, ranges, choices -----------------------------------------------------------------------

@pytest.mark.parametrize("old, new, line, key, words", [
    ('duration_s = 60.0', 'duration_s = "long"', 2, "duration_s", "expected a number, got string"),
    ('duration_s = 60.0', 'duration_s = true', 2, "duration_s", "expected a number, got boolean"),
    ('duration_s = 60.0', 'duration_s = 60.0\nseed = 2.0', 3, "seed", "expected an integer, got float"),
    ('duration_s = 60.0', 'duration_s = nan', 2, "duration_s", "finite"),
    ('name = "minimal"', 'name = 3', 1, "name", "expected a string, got integer"),
    ('[terrain]\ngenerator = "tank"\n', '', 3, "terrain", "expected a table"),
    ('processors = { t0 = {} }', 'processors = { t0 = {} }\nlinks = [["t0"]]', 20, "network.links[0]",
     "expected an array of 2 items"),
])
def test_wrong_types_are_located(old, new, line, key, words):
    text = MINIMAL.replace(old, new) if new else MINIMAL.replace(old, "").replace("duration_s = 60.0", "duration_s = 60.0\nterrain = 5")
    found_line, found_key, message = single_problem(text)
    assert (found_line, found_key) == (line, key)
    assert words in message


@pytest.mark.parametrize("old, new, line, key, words", [
    ('duration_s = 60.0', 'duration_s = -1', 2, "duration_s", "greater than 0"),
    ('duration_s = 60.0', 'duration_s = 60.0\nseed = -3', 3, "seed", "at least 0"),
    ('altitude_m = 3.0', 'altitude_m = 3.0\nhull_radius_m = -0.1', 7, "plant.hull_radius_m", "at least 0"),
    ('mode = "tf1"', 'mode = "tf1"\nk = 0.5', 13, "guidance.k", "at least 1"),
    ('[terrain]', '[sonar]\nmax_range_m = 0\n\n[terrain]', 9, "sonar.max_range_m", "greater than 0"),
    ('[terrain]', '[sonar]\nperiod_s = -0.1\n\n[terrain]', 9, "sonar.period_s", "at least 0.001"),
    ('transputer = "t0"', 'transputer = "t0"\nperiod_s = -0.4', 17, "agents.pilot.period_s", "at least 0.001"),
])
def test_out_of_range_values_are_located(old, new, line, key, words):
    found_line, found_key, message = single_problem(MINIMAL.replace(old, new))
    assert (found_line, found_key) == (line, key)
    assert words in message


@pytest.mark.parametrize("old, new, line, key, words", [
    ('generator = "tank"', 'generator = "rocky"', 9, "terrain.generator", "unknown terrain generator 'rocky'"),
    ('kind = "carriage"', 'kind = "submarine"', 5, "plant.kind", "unknown plant kind 'submarine'"),
    ('mode = "tf1"', 'mode = "tf2"', 12, "guidance.mode", "unknown guidance mode 'tf2'"),
    ('[terrain]', '[sonar]\nconfig = "tank9"\n\n[terrain]', 9, "sonar.config", "unknown sonar configuration"),
    ('[terrain]', '[mapper]\nmode = "fuzzy"\n\n[terrain]', 9, "mapper.mode", "unknown mapper mode"),
])
def test_unknown_names_list_the_choices(old, new, line, key, words):
    found_line, found_key, message = single_problem(MINIMAL.replace(old, new))
    assert (found_line, found_key) == (line, key)
    assert words in message and "expected one of" in message


def test_missing_required_keys_point_at_their_table():
    text = MINIMAL.replace('altitude_m = 3.0\n', '').replace('mode = "tf1"\n', '')
    found = problems_of(text)
    assert (4, "plant.altitude_m") in [(line, key) for line, key, _ in found]
    assert (10, "guidance.mode") in [(line, key) for line, key, _ in found]
    assert all("missing required" in message for _, _, message in found)


def test_missing_required_top_level_key_and_table():
    text = MINIMAL.replace('name = "minimal"\n', '').replace('[guidance]\nmode = "tf1"\n', '')
    found = {key: (line, message) for line, key, message in problems_of(text)}
    assert found["name"][0] == 0 and "missing required key" in found["name"][1]
    assert "missing required table" in found["guidance"][1]


def test_all_problems_of_a_file_are_reported_at_once_in_line_order():
    text = (MINIMAL.replace('duration_s = 60.0', 'duration_s = -5')
            .replace('kind = "carriage"', 'kind = "boat"')
            .replace('mode = "tf1"', 'mode = "tf9"\nextra = 1'))
    found = problems_of(text)
    assert [key for _, key, _ in found] == ["duration_s", "plant.kind", "guidance.mode", "guidance.extra"]
    assert [line for line, _, _ in found] == sorted(line for line, _, _ in found)


def test_error_renders_path_line_error_message():
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(MINIMAL.replace('mode = "tf1"', 'mode = "tf2"'), "missions/a.toml")
    assert str(caught.value).startswith("missions/a.toml:12: error: guidance.mode: unknown guidance mode")
    assert caught.value.items[0][:2] == ("missions/a.toml", 12)
    assert caught.value.items[0][2].startswith("guidance.mode: unknown guidance mode")
    again = pickle.loads(pickle.dumps(caught.value))
    assert str(again) == str(caught.value)


# -- cross-field checks ------------------------------------------------------------------------------

def test_terrain_needs_exactly_one_source(tmp_path):
    neither = MINIMAL.replace('generator = "tank"\n', '')
    assert single_problem(neither)[1:] == ("terrain", "give terrain.generator or terrain.csv")
    (tmp_path / "bed.csv").write_text("x,depth\n0,10\n1,10\n")
    both = MINIMAL.replace('generator = "tank"', 'generator = "tank"\ncsv = "bed.csv"')
    with pytest.raises(ScenarioError, match="not both"):
        parse_scenario(both, tmp_path / "s.toml")


def test_terrain_csv_is_relative_to_the_scenario_and_must_exist(tmp_path):
    (tmp_path / "beds").mkdir()
    (tmp_path / "beds" / "bed.csv").write_text("x,depth\n0,10\n1,10\n")
    text = MINIMAL.replace('generator = "tank"', 'csv = "beds/bed.csv"')
    scenario = parse_scenario(text, tmp_path / "s.toml")
    assert scenario.terrain.csv == tmp_path / "beds" / "bed.csv"
    line, key, message = single_problem(text.replace("beds/bed.csv", "beds/none.csv"))
    assert (line, key) == (9, "terrain.csv") and "no such file" in message


def test_placement_must_name_a_declared_processor():
    line, key, message = single_problem(MINIMAL.replace('transputer = "t0"', 'transputer = "t7"'))
    assert (line, key) == (16, "agents.pilot.transputer")
    assert "unknown processor 't7'" in message and "t0" in message


def test_network_links_are_checked():
    text = MINIMAL.replace("processors = { t0 = {} }",
                           'processors = { t0 = {}, t1 = {} }\nlinks = [\n  ["t0", "t1"],\n  ["t1", "t0"],\n'
                           '  ["t1", "t1"],\n  ["t0", "t9"],\n]')
    found = {key: (line, message) for line, key, message in problems_of(text)}
    assert found["network.links[1]"] == (22, "duplicate link between 't1' and 't0'")
    assert found["network.links[2]"][0] == 23 and "itself" in found["network.links[2]"][1]
    assert found["network.links[3][1]"][0] == 24 and "unknown processor 't9'" in found["network.links[3][1]"][1]


def test_link_limit_and_connectivity():
    star = ", ".join(f"p{i} = {{}}" for i in range(6))
    links = ", ".join(f'["p0", "p{i}"]' for i in range(1, 6))
    text = MINIMAL.replace("processors = { t0 = {} }", f"processors = {{ t0 = {{}}, {star} }}\nlinks = [{links}]")
    assert "'p0' has 5 links, more than its 4" in str(pytest.raises(ScenarioError, parse_scenario, text).value)
    cut = MINIMAL.replace("processors = { t0 = {} }", "processors = { t0 = {}, t1 = {} }").replace(
        'altitude_m = 3.0', 'altitude_m = 3.0\ntransputer = "t1"')
    line, key, message = single_problem(cut)
    assert key == "network.links" and "no route from 't0' to 't1'" in message


def test_plant_tables_must_match_the_kind():
    text = MINIMAL.replace('altitude_m = 3.0', 'altitude_m = 3.0\n\n[plant.vehicle]\nsurge_speed_m_s = 1.0')
    line, key, message = single_problem(text)
    assert (line, key) == (8, "plant.vehicle") and "kind = 'vehicle'" in message
    assert "does not pitch" in single_problem(MINIMAL.replace('altitude_m = 3.0', 'altitude_m = 3.0\npitch_deg = 4'))[2]


def test_guidance_limits_against_each_other_and_the_sonar():
    text = MINIMAL.replace('mode = "tf1"', 'mode = "tf1"\nlimit_survey_m = 5.0\nlimit_collision_m = 6.0')
    assert single_problem(text)[1] == "guidance.limit_collision_m"
    text = MINIMAL.replace('mode = "tf1"', 'mode = "tf1"\nlimit_survey_m = 60.0')
    line, key, message = single_problem(text)
    assert key == "guidance.limit_survey_m" and "beyond the sonar's reach" in message


def test_cooperative_guidance_needs_a_mapper():
    line, key, message = single_problem(MINIMAL.replace('mode = "tf1"', 'mode = "cooperative"'))
    assert key == "agents" and "mapper" in message


def test_sonar_config_and_steering():
    both = MINIMAL.replace('[terrain]', '[sonar]\nconfig = "sim"\nangles_deg = [0, 90]\n\n[terrain]')
    assert "not both" in single_problem(both)[2]
    fixed = MINIMAL.replace('[terrain]', '[sonar]\nconfig = "tank2"\n\n[sonar.steerable]\nrate_deg_s = 10\n\n[terrain]')
    assert "fixed beams" in single_problem(fixed)[2]
    scenario = parse_scenario(MINIMAL.replace('[terrain]', '[sonar]\nconfig = "tank3"\n\n[terrain]'))
    assert scenario.sonar.steering is not None and scenario.sonar.steering.beam_deg == 90.0
    explicit = MINIMAL.replace('[terrain]', '[sonar]\nangles_deg = [0, 200]\n\n[terrain]')
    assert single_problem(explicit)[1] == "sonar.angles_deg[1]"


def test_faults_accept_strings_and_tables():
    text = 'faults = []\n' + MINIMAL
    assert parse_scenario(text).faults == ()
    text = MINIMAL.replace('name = "minimal"', 'name = "minimal"\nfaults = ["kill:mapper@60"]')
    assert [f.spec for f in parse_scenario(text).faults] == ["kill:mapper@60"]
    text = MINIMAL + '\n[[faults]]\nspec = "drop:sonar@30"\ndescription = "lose the sonar"\n'
    assert parse_scenario(text).faults[0].description == "lose the sonar"
    bad = MINIMAL.replace('name = "minimal"', 'name = "minimal"\nfaults = [3]')
    assert single_problem(bad)[1] == "faults[0]"


def test_agent_program_resolution(tmp_path):
    (tmp_path / "mine.aop").write_text("agent x\n")
    text = MINIMAL.replace('program = "pilot"', 'program = "./mine.aop"\nmodule = "my.actions"')
    scenario = parse_scenario(text, tmp_path / "s.toml")
    assert scenario.agents["pilot"].program == tmp_path / "mine.aop"
    assert scenario.agents["pilot"].module == "my.actions"
    missing = text.replace("./mine.aop", "./absent.aop")
    with pytest.raises(ScenarioError, match="agents.pilot.program: no such file"):
        parse_scenario(missing, tmp_path / "s.toml")
    with pytest.raises(ScenarioError, match="agents.pilot.module: expected a dotted Python module"):
        parse_scenario(text.replace("my.actions", "my actions"), tmp_path / "s.toml")
    with pytest.raises(ScenarioError, match="invalid name"):
        parse_scenario(MINIMAL.replace("[agents.pilot]", '[agents."9 lives"]'))


def test_params_tables_take_scalars_only():
    text = MINIMAL.replace('generator = "tank"', 'generator = "tank"\nparams = { length_m = 30, rough = true, name = "a" }')
    assert dict(parse_scenario(text).terrain.params) == {"length_m": 30, "rough": True, "name": "a"}
    bad = MINIMAL.replace('generator = "tank"', 'generator = "tank"\nparams = { hills = [1, 2] }')
    line, key, message = single_problem(bad)
    assert (line, key) == (10, "terrain.params.hills") and "number, boolean or string" in message


# -- TOML syntax and encoding ------------------------------------------------------------------------

def test_toml_syntax_error_has_its_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(MINIMAL.replace('mode = "tf1"', 'mode = '))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (problem,) = caught.value.problems
    assert problem.line == 12 and problem.message.startswith("invalid TOML:")
    assert str(caught.value).startswith(f"{path}:12: error: invalid TOML")


def test_duplicate_key_is_a_syntax_error_with_its_line():
    (problem,) = pytest.raises(ScenarioError, parse_scenario, MINIMAL + "[guidance]\nmode = 'x'\n").value.problems
    assert problem.line > 0 and "invalid TOML" in problem.message


def test_invalid_utf8_has_its_line(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(MINIMAL.replace('description', 'x').encode().replace(b'"minimal"', b'"minimal"\ndescription = "caf\xe9"'))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (problem,) = caught.value.problems
    assert problem.line == 2 and "invalid UTF-8: byte 0xe9 at column 19" in problem.message


def test_unreadable_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read the scenario"):
        load_scenario(tmp_path / "none.toml")


# -- overrides ---------------------------------------------------------------------------------------

def test_overrides_return_a_new_validated_scenario():
    scenario = parse_scenario(MINIMAL)
    changed = scenario.with_overrides({"guidance.z0_m": 8.0, "seed": 3, "duration_s": 10})
    assert (changed.guidance.z0_m, changed.seed, changed.duration_s) == (8.0, 3, 10.0)
    assert (scenario.guidance.z0_m, scenario.seed) == (3.0, 0)
    assert changed.with_overrides({}) == changed
    assert changed.with_overrides({"seed": None}).seed == 0


def test_override_terrain_csv_replaces_the_generator(tmp_path):
    (tmp_path / "bed.csv").write_text("x,depth\n0,10\n1,10\n")
    scenario = parse_scenario(MINIMAL.replace('generator = "tank"', 'generator = "tank"\nseed = 4'), tmp_path / "s.toml")
    changed = scenario.with_overrides({"terrain.csv": tmp_path / "bed.csv"})
    assert changed.terrain.generator is None and changed.terrain.csv == tmp_path / "bed.csv"
    back = changed.with_overrides({"terrain.generator": "steep"})
    assert back.terrain.csv is None and back.terrain.generator == "steep"


def test_bad_overrides_are_clear_errors():
    scenario = parse_scenario(MINIMAL, "s.toml")
    with pytest.raises(ScenarioError) as caught:
        scenario.with_overrides({"guidance.z0": 8.0, "seed": -1, "guidance.mode": "tf9"})
    found = {p.key: p for p in caught.value.problems}
    assert set(found) == {"guidance.z0", "seed", "guidance.mode"}
    assert all(p.path == OVERRIDE_SOURCE and p.line == 0 for p in found.values())
    assert "did you mean 'z0_m'" in found["guidance.z0"].message
    assert str(caught.value).splitlines()[0].startswith("<override>: error: ")
    with pytest.raises(ScenarioError, match="name is not a table"):
        scenario.with_overrides({"name.x": 1})
    with pytest.raises(ScenarioError, match="^<override>: error: seed: expected an integer, got table"):
        scenario.with_overrides({"seed.x": 1})


def test_override_problem_next_to_a_file_problem_keeps_both_sources():
    scenario = parse_scenario(MINIMAL.replace('mode = "tf1"', 'mode = "tf1"\nlimit_survey_m = 30.0'), "s.toml")
    with pytest.raises(ScenarioError) as caught:
        scenario.with_overrides({"guidance.limit_collision_m": 40.0})
    (problem,) = caught.value.problems
    assert problem.path == OVERRIDE_SOURCE and problem.key == "guidance.limit_collision_m"


def test_numpy_override_values_are_accepted():
    np = pytest.importorskip("numpy")
    changed = parse_scenario(MINIMAL).with_overrides({"seed": np.int64(5), "guidance.z0_m": np.float64(2.5)})
    assert changed.seed == 5 and type(changed.seed) is int and changed.guidance.z0_m == 2.5


# -- bundled scenarios -------------------------------------------------------------------------------

def test_bundled_names_are_the_thirteen_stable_names():
    assert bundled_names() == EXPECTED_BUNDLED


@pytest.mark.parametrize("name", EXPECTED_BUNDLED)
def test_every_bundled_scenario_validates(name):
    scenario = load(name)
    assert isinstance(scenario, Scenario) and scenario.name == name
    assert scenario.source == str(bundled_dir() / f"{name}.toml")


def test_bundled_scenarios_follow_the_paper():
    for name in bundled_names():
        scenario = load(name)
        if name.startswith("sim-"):
            assert scenario.plant.kind == "vehicle" and scenario.sonar.beams_deg == (0.0, 30.0, 60.0, 90.0)
            assert scenario.sonar.max_range_m == 50.0
            # input 1: any forward echo within the sonar's 50 m; inputs 3 and 5 at 25 m (section 4.3)
            assert scenario.guidance.limit_survey_m == 50.0 and scenario.guidance.limit_collision_m == 25.0
        else:
            carriage = scenario.plant.params
            assert scenario.plant.kind == "carriage"
            assert (carriage.forward_speed_m_s, carriage.transversal_limit_m_s, carriage.control_period_s) == (0.2, 0.3, 0.1)
            assert scenario.guidance.z0_m == 3.0
            assert (scenario.mapper.cells, scenario.mapper.cell_m, scenario.mapper.window_cells) == (500, 0.1, 50)
            assert scenario.agents["pilot"].period_s == 0.4
    table = {n: load(f"tank-test{n}") for n in range(1, 9)}
    assert [table[n].guidance.mode for n in range(1, 9)] == ["tf1"] * 3 + ["cooperative"] * 5
    assert [table[n].sonar.config for n in range(1, 9)] == ["tank1", "tank2", "tank2", "tank1", "tank2", "tank2", "tank3", "tank2"]
    assert [table[n].guidance.limit_collision_m for n in (2, 3, 5, 6)] == [5.0, 3.0, 5.0, 3.0]
    assert [table[n].guidance.limit_survey_m for n in (4, 7, 8)] == [5.0, 13.0, 13.0]
    assert table[7].sonar.steering is not None and table[8].sonar.steering is None
    assert load("sim-steep-pursuit").terrain == load("sim-steep-cooperative").terrain


def test_resolve_names_and_paths(tmp_path):
    assert resolve("tank-test7") == bundled_dir() / "tank-test7.toml"
    path = tmp_path / "mine.toml"
    path.write_text(MINIMAL)
    assert resolve(str(path)) == path and load(path).name == "minimal"
    with pytest.raises(ScenarioError, match="no such scenario file"):
        resolve(tmp_path / "other.toml")


def test_unknown_bundled_name_lists_the_bundled_names():
    with pytest.raises(ScenarioError) as caught:
        resolve("tank-test9")
    message = str(caught.value)
    assert message.startswith("tank-test9: error: unknown scenario name")
    assert all(name in message for name in EXPECTED_BUNDLED)


def test_docs_describe_every_key():
    """docs/scenarios.md documents every key of every section (a new key must be documented)."""
    import dataclasses
    import re

    from aop.scenario import schema
    from aop.scenario.validation import toml_fields
    docs = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    sections = [schema.Scenario, schema.PlantSection, schema.VehicleParams, schema.CarriageParams,
                schema.TerrainSection, schema.SonarSection, schema.SteerableBeam, schema.NavigationSection,
                schema.GuidanceSection, schema.MapperSection, schema.AgentSpec, schema.NetworkSection,
                schema.ProcessorSpec, schema.FaultSpec]
    def documented(name: str) -> bool:  # as a key `name` or as a table header [a.name] / [[name]]
        return f"`{name}`" in docs or re.search(rf"\[\[?([a-z_]+\.)*{name}(\.NAME)?\]", docs) is not None

    missing = [f"{cls.__name__}.{f.name}" for cls in sections for f in toml_fields(cls) if not documented(f.name)]
    assert not missing
    assert all(dataclasses.is_dataclass(cls) for cls in sections)


@pytest.mark.parametrize("new, key, words", [
    ('[mapper]\ncells = 100000000', "mapper.cells", "must be at most 10000, got 100000000"),
    ('[mapper]\ncell_m = 0', "mapper.cell_m", "must be greater than 0, got 0"),
    ('[sonar]\nmax_range_m = -1.5e8', "sonar.max_range_m", "must be greater than 0, got -1.5e+08"),
])
def test_out_of_range_integers_are_printed_as_integers_and_floats_as_g(new, key, words):
    _, found_key, message = single_problem(MINIMAL.replace('[terrain]', f'{new}\n\n[terrain]'))
    assert found_key == key
    assert words in message
