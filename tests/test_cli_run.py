"""`aop run`: exit statuses, one-line errors, no output left behind, --list, the new user's command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aop.cli import main, run_main
from aop.scenario import bundled_dir, bundled_names

SHORT = ["--duration", "4", "--no-progress"]


def run(capsys, *argv):
    status = main(["run", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.strip()]


def test_list_prints_every_bundled_name(capsys):
    status, out, err = run(capsys, "--list")
    assert status == 0 and err == ""
    assert out.split() == bundled_names() and len(bundled_names()) == 13


def test_unknown_bundled_name_is_one_error_line(capsys):
    status, out, err = run(capsys, "no-such-scenario", *SHORT)
    assert status == 2 and out == ""
    [line] = error_lines(err)
    assert "no-such-scenario" in line and "error:" in line and "sim-steep-cooperative" in line


def test_missing_scenario_file(capsys, tmp_path):
    status, _, err = run(capsys, str(tmp_path / "nope.toml"), *SHORT)
    assert status == 2
    [line] = error_lines(err)
    assert line.startswith(f"{tmp_path / 'nope.toml'}: error:") and "Traceback" not in err


def test_scenario_file_error_names_file_and_line(capsys, tmp_path):
    text = (bundled_dir() / "tank-test4.toml").read_text()
    text = text.replace('mode = "cooperative"', 'mode = "tf2"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    line_no = next(i for i, line in enumerate(text.splitlines(), 1) if 'mode = "tf2"' in line)
    status, _, err = run(capsys, str(bad), *SHORT)
    assert status == 2
    [line] = error_lines(err)
    assert line.startswith(f"{bad}:{line_no}: error: guidance.mode")


def test_bad_csv_terrain_is_located(capsys, tmp_path):
    csv = tmp_path / "bed.csv"
    csv.write_text("x,depth\n0,50\n10,abc\n")
    trace = tmp_path / "t.jsonl"
    status, _, err = run(capsys, "sim-smooth-pursuit", "--terrain", str(csv), "--trace", str(trace), *SHORT)
    assert status == 2
    [line] = error_lines(err)
    assert line.startswith(f"{csv}:3: error:") and "depth" in line
    assert list(tmp_path.iterdir()) == [csv]        # no trace, no temporary file


@pytest.mark.parametrize("flag, value, word", [("--seed", "1.5", "--seed"), ("--seed", "-3", "--seed"),
                                               ("--duration", "-1", "--duration"),
                                               ("--duration", "soon", "--duration")])
def test_bad_flag_values(capsys, flag, value, word):
    status, _, err = run(capsys, "tank-test1", flag, value)
    assert status == 2
    [line] = error_lines(err)
    assert line.startswith("error:") and word in line and value in line


def test_fault_on_an_agent_the_scenario_lacks_is_one_error_line(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, "tank-test1", "--fault", "kill:mapper@1", "--summary", str(summary), *SHORT)
    assert status == 2 and out == "" and not summary.exists()
    [line] = error_lines(err)
    assert line.startswith("error: fault 'kill:mapper@1': unknown agent 'mapper'")


def test_fault_flag_is_applied_and_summarised(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, _, _ = run(capsys, "tank-test1", "--fault", "kill:sonar@2", "--summary", str(summary), *SHORT)
    assert status == 0
    [fault] = json.loads(summary.read_text())["faults"]
    assert fault["spec"] == "kill:sonar@2" and fault["activated_at"] == 2.0


def test_rerun_writes_a_recording_beside_the_summary(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("CI", "true")  # rerun sends no analytics under CI
    recording, summary = tmp_path / "run.rrd", tmp_path / "s.json"
    status, out, _ = run(capsys, "tank-test1", "--rerun", str(recording), "--summary", str(summary), *SHORT)
    assert status == 0 and ("no collision" in out or "COLLIDED" in out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd", "s.json"]
    assert recording.read_bytes()[:4] == b"RRF2"


def test_rerun_into_a_missing_folder_fails_and_leaves_nothing(capsys, tmp_path):
    status, _, err = run(capsys, "tank-test1", "--rerun", str(tmp_path / "no" / "r.rrd"), *SHORT)
    assert status == 2
    [line] = error_lines(err)
    assert "no such folder" in line
    assert list(tmp_path.iterdir()) == []


def test_run_failing_in_its_build_leaves_no_recording(capsys, tmp_path):
    # the recording is opened before the agents are loaded; a bad .aop file must remove it again
    source = (Path(__import__("aop.agents").agents.__path__[0]) / "pilot.aop").read_text()
    (tmp_path / "pilot.aop").write_text(source.replace("DO assess.maneuvers THEN", "DO asess.maneuvers THEN"))
    text = (bundled_dir() / "tank-test1.toml").read_text().replace('program = "pilot"', 'program = "./pilot.aop"')
    (tmp_path / "s.toml").write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    status, _, err = run(capsys, str(tmp_path / "s.toml"), "--rerun", str(out / "r.rrd"), *SHORT)
    assert status == 2 and "error:" in err
    assert list(out.iterdir()) == []


def test_spawn_needs_rerun(capsys):
    status, _, err = run(capsys, "tank-test1", "--spawn", *SHORT)
    assert status == 2 and error_lines(err) == ["error: --spawn needs --rerun OUT.rrd"]


def test_unwritable_output_is_an_error_and_leaves_nothing(capsys, tmp_path):
    summary = tmp_path / "out.json"
    status, _, err = run(capsys, "tank-test1", "--summary", str(summary),
                         "--trace", str(tmp_path / "missing" / "t.jsonl"), *SHORT)
    assert status == 2 and error_lines(err) == [
        f"error: --trace {tmp_path / 'missing' / 't.jsonl'}: no such folder '{tmp_path / 'missing'}'"]
    assert list(tmp_path.iterdir()) == []


def test_output_paths_and_terrain_are_checked_before_the_run(capsys, tmp_path):
    folder = tmp_path / "d"
    folder.mkdir()
    status, out, err = run(capsys, "tank-test1", "--summary", str(folder), "--rerun", str(folder),
                           "--terrain", str(tmp_path / "bed.csv"), *SHORT)
    assert status == 2 and out == ""                      # refused before the run: no summary printed
    assert error_lines(err) == [f"error: --terrain {tmp_path / 'bed.csv'}: no such file",
                                f"error: --summary {folder}: is a directory; give a file name",
                                f"error: --rerun {folder}: is a directory; give a file name"]
    assert list(folder.iterdir()) == []


def test_aop_diagnostic_fails_the_run_with_its_location(capsys, tmp_path):
    text = (bundled_dir() / "tank-test1.toml").read_text()
    program = tmp_path / "pilot.aop"
    source = (Path(__import__("aop.agents").agents.__path__[0]) / "pilot.aop").read_text()
    program.write_text(source.replace("DO assess.maneuvers THEN", "DO asess.maneuvers THEN"))
    text = text.replace('program = "pilot"', 'program = "./pilot.aop"')
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    status, _, err = run(capsys, str(scenario), *SHORT)
    assert status == 2 and f"{program}:" in err and "error:" in err and "Traceback" not in err


def test_successful_run_prints_summary_and_writes_outputs(capsys, tmp_path):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    status, out, err = run(capsys, "tank-test4", "--seed", "3", "--duration", "6", "--no-progress",
                           "--trace", str(trace), "--summary", str(summary))
    assert status == 0
    for label in ("min clearance", "mean altitude", "pitch reversals", "time per state", "messages",
                  "realtime factor"):
        assert label in out
    data = json.loads(summary.read_text())
    assert data["seed"] == 3 and data["sim_time_s"] == pytest.approx(6.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "t.jsonl"]


def test_aop_run_is_aop_dash_run(capsys, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert run_main(["tank-test2", "--duration", "3", "--no-progress", "--summary", str(a)]) == 0
    assert main(["run", "tank-test2", "--duration", "3", "--no-progress", "--summary", str(b)]) == 0
    sha = [json.loads(p.read_text())["trace_sha256"] for p in (a, b)]
    assert sha[0] == sha[1]


def test_new_user_runs_sim_steep_cooperative_in_a_subprocess(tmp_path):
    exe = Path(sys.executable).with_name("aop")
    result = subprocess.run([str(exe), "run", "sim-steep-cooperative", "--no-progress", "--duration", "30"],
                            capture_output=True, text=True, cwd=tmp_path, timeout=120,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert result.returncode == 0, result.stderr
    assert "min clearance" in result.stdout and result.stderr == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("old,new,message", [
    ('module = "aop.agents.sonar"', 'module = "os"',
     "agents.sonar.module: module 'os' is not one of the package's agent modules"),
    ("cells = 500", "cells = 100000000", "mapper.cells: must be at most 10000"),
])
def test_scenario_values_that_would_crash_the_build_are_located_errors(capsys, tmp_path, old, new, message):
    text = (bundled_dir() / "sim-steep-cooperative.toml").read_text()
    assert old in text
    (tmp_path / "s.toml").write_text(text.replace(old, new))
    status, out, err = run(capsys, str(tmp_path / "s.toml"), *SHORT)
    assert status == 2 and out == "" and "Traceback" not in err
    [line] = error_lines(err)
    assert line.startswith(f"{tmp_path / 's.toml'}:") and message in line


def test_the_printed_summary_shows_a_null_metric_as_a_dash():
    from aop.cli_run import format_summary
    summary = {"scenario": "s", "seed": 1, "sim_time_s": 2.0, "wall_time_s": 0.01, "realtime_factor": 200.0,
               "distance_m": 2.0, "collided": True, "collision_time_s": 1.5, "min_clearance_m": None,
               "mean_altitude_m": 10.0, "altitude_rms_error_m": None, "pitch_reversals": 0, "messages": 3,
               "deadline_misses": 0, "state_time_s": {"q0": 2.0}}
    text = format_summary(summary)
    assert "COLLIDED at t = 1.5 s" in text and "min clearance    - m" in text and "(rms error - m)" in text


@pytest.mark.parametrize("value", ["-5.0", "0.0"])
def test_a_bad_terrain_generator_parameter_is_one_located_error_naming_it(capsys, tmp_path, value):
    import warnings
    text = (bundled_dir() / "sim-steep-cooperative.toml").read_text()
    old = "params = { length = 500.0 }"
    assert old in text
    (tmp_path / "s.toml").write_text(text.replace(old, f"params = {{ length = {value} }}"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # no numpy RuntimeWarning leaks
        status, out, err = run(capsys, str(tmp_path / "s.toml"), *SHORT)
    assert status == 2 and out == "" and "Traceback" not in err
    [line] = error_lines(err)
    assert line.startswith(f"{tmp_path / 's.toml'}:")
    assert f"error: terrain.params: steep: length must be positive, got {value}" in line


def test_the_run_progress_bar_draws_the_same_line_as_ever_with_the_sweeps_shared_bar():
    import io

    from aop.progress import LineBar
    from aop.scenario.progress import ProgressBar
    from aop.sweep.progress import SweepProgress

    assert issubclass(ProgressBar, LineBar) and issubclass(SweepProgress, LineBar)
    stream = io.StringIO()
    bar = ProgressBar(stream, "tank-test2 ")
    bar(3.0, 10.0, 0.5)
    bar(10.0, 10.0, 2.0)                                   # the end is always drawn
    bar.close()
    bar.close()                                            # a second close writes nothing
    assert stream.getvalue() == (
        "\rtank-test2 [" + "#" * 9 + "." * 21 + "]     3.0/10.0 s         6x real time"
        "\rtank-test2 [" + "#" * 30 + "]    10.0/10.0 s         5x real time\n")
    silent = io.StringIO()
    ProgressBar(silent).close()                            # never drew: no newline
    assert silent.getvalue() == ""
