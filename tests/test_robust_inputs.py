"""Robust input surfaces: mutated scenario files, terrain CSVs, fault specs and command lines give
their own clear error (or run), never another exception; outputs are never left half written."""

from __future__ import annotations

import json
import string
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from aop.cli import main
from aop.plants.errors import InputError
from aop.plants.terrain import Terrain
from aop.scenario import ScenarioError, bundled_dir, bundled_names, load
from aop.scenario.faults import FaultSpecError, check_faults, parse_fault
from aop.scenario.schema import parse_scenario

FAST = settings(max_examples=150, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

BUNDLED_TEXTS = [(Path(bundled_dir()) / f"{name}.toml").read_text(encoding="utf-8") for name in bundled_names()]
TOML_PIECES = ["=", "[", "]", "[[faults]]", '"', "'", "\n", "-1", "1e9", "nan", "inf", "true", "{", "}",
               ",", ".", "x = 1", "spec = \"kill:pilot@-1\"", "0", "#", "\\", "é", "\x00"]


@st.composite
def mutated_toml(draw):
    """A bundled scenario with a few lines deleted, duplicated or spliced with TOML-ish junk."""
    lines = draw(st.sampled_from(BUNDLED_TEXTS)).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "splice", "truncate"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "splice":
            at = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:at] + draw(st.sampled_from(TOML_PIECES)) + lines[i][at:]
        else:
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
    return "\n".join(lines)


@FAST
@given(mutated_toml())
def test_mutated_scenarios_give_only_scenario_errors(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("s") / "mutated.toml"
    try:
        scenario = parse_scenario(text, path)
    except ScenarioError as error:
        assert error.problems and all(p.render() for p in error.problems)
        return
    try:
        check_faults(scenario)
    except FaultSpecError as error:
        assert "error: fault" in str(error)


CSV_PIECES = ["x,depth", "0,10", "1,11", "2,9", "1,5", "-3,2", "a,b", "nan,1", "1,inf", ",", "", "0", "1;2",
              "x,depth,z", "5,-1", "1e3,4", "\ufeff"]


@FAST
@given(st.lists(st.sampled_from(CSV_PIECES) | st.text(string.printable, max_size=12), max_size=8))
def test_random_terrain_csvs_give_only_input_errors(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("t") / "bed.csv"
    path.write_text("\n".join(rows), encoding="utf-8")
    try:
        terrain = Terrain.from_csv(path, ceiling=0.0)
    except InputError as error:
        assert str(path) in str(error)
        return
    assert terrain is not None


@FAST
@given(st.text(max_size=40) | st.builds(lambda a, b: f"{a}:{b}", st.sampled_from(
    ["kill", "drop", "delay", "sonar", "sonar:60", "sonar:b1", "drop:pilot->mapper"]), st.text(max_size=12)))
def test_random_fault_specs_give_only_the_spec_error(spec):
    scenario = load("sim-steep-cooperative")
    try:
        check_faults(scenario, [spec])
    except FaultSpecError as error:
        assert str(error).startswith("error: fault ")


FLAGS = ["--seed", "--duration", "--fault", "--terrain", "--trace", "--summary", "--list", "--no-progress",
         "--spawn", "--rerun", "--bogus", "-x", "--"]
VALUES = ["0", "-1", "abc", "1e9", "nan", "0.5", "tank-test1", "no-such", "kill:pilot@0.1", "drop:a->b:2",
          "sonar:0:stuck@0", "/nonexistent/dir/out.json", ""]


@FAST
@given(st.lists(st.sampled_from(FLAGS) | st.sampled_from(VALUES), max_size=6))
def test_random_command_lines_exit_0_or_2_without_a_traceback(capsys, argv):
    # Keep each run short: a short duration appended last wins over any in argv.
    status = main(["run", *argv, "--duration", "0.5", "--no-progress"])
    out, err = capsys.readouterr()
    assert status in (0, 2), (argv, err)
    assert "Traceback" not in err
    if status == 2:
        assert any(line.startswith("error:") or ": error: " in line or line.startswith("usage:")
                   for line in err.splitlines())


# ------------------------------------------------------------------------------- atomic outputs

@pytest.mark.parametrize("kind", ["--trace", "--summary"])
def test_a_failed_run_leaves_no_output_of_either_kind(monkeypatch, capsys, tmp_path, kind):
    import aop.scenario.runner as runner

    def fail(kernel, until):
        raise KeyboardInterrupt
    monkeypatch.setattr(runner, "_run_slice", fail)
    out = tmp_path / "out.file"
    out.write_text("older", encoding="utf-8")
    status = main(["run", "tank-test1", "--no-progress", "--duration", "2", kind, str(out)])
    assert status == 130
    assert out.read_text(encoding="utf-8") == "older"           # the older file is kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.file"]   # no temporary left
    assert "no output file was written" in capsys.readouterr().err


def test_a_recording_is_not_left_by_an_interrupted_run(monkeypatch, capsys, tmp_path):
    import aop.scenario.runner as runner

    monkeypatch.setenv("CI", "true")
    monkeypatch.setattr(runner, "_run_slice", lambda kernel, until: (_ for _ in ()).throw(KeyboardInterrupt))
    out = tmp_path / "run.rrd"
    status = main(["run", "tank-test1", "--no-progress", "--duration", "2", "--rerun", str(out)])
    assert status == 130 and list(tmp_path.iterdir()) == []


def test_a_finished_run_writes_whole_files(capsys, tmp_path):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    status = main(["run", "tank-test1", "--no-progress", "--duration", "2", "--trace", str(trace),
                   "--summary", str(summary)])
    assert status == 0
    lines = trace.read_text(encoding="utf-8").splitlines()
    assert lines and all(json.loads(line) for line in lines)
    assert json.loads(summary.read_text(encoding="utf-8"))["sim_time_s"] == pytest.approx(2.0)
