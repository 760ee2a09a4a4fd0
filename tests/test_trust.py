"""A scenario file is data: it names only registered agent modules unless the user allows one by
name (`--bindings`), and the files it names are read only as what they claim to be."""

from __future__ import annotations

import sys

import pytest

from aop.cli import main
from aop.scenario import bundled_dir, load, trust
from aop.sweep.plan import SweepError, plan

SHORT = ["--duration", "2", "--no-progress"]

PLANTED = "import pathlib\npathlib.Path(__file__).with_name('RAN').write_text('yes')\n"


def scenario_with_module(tmp_path, module: str) -> str:
    text = (bundled_dir() / "tank-test1.toml").read_text()
    assert 'module = "aop.agents.sonar"' in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace('module = "aop.agents.sonar"', f'module = "{module}"'))
    return str(path)


@pytest.fixture
def planted(tmp_path, monkeypatch):
    """A module `planted_evil` on the path (as a file in the current folder would be) that leaves
    a file RAN beside itself when imported."""
    (tmp_path / "planted_evil.py").write_text(PLANTED)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    sys.modules.pop("planted_evil", None)


def test_a_scenario_naming_an_unregistered_module_is_refused_before_importing_it(planted, capsys):
    status = main(["run", scenario_with_module(planted, "planted_evil"), *SHORT])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err
    assert "agents.sonar.module: module 'planted_evil' is not one of the package's agent modules" in err
    assert "--bindings planted_evil" in err
    assert not (planted / "RAN").exists() and "planted_evil" not in sys.modules


def test_module_this_prints_no_zen(tmp_path, capsys):
    status = main(["run", scenario_with_module(tmp_path, "this"), *SHORT])
    out, err = capsys.readouterr()
    assert status == 2 and "Beautiful is better" not in out + err


def test_bindings_on_the_command_line_allow_the_named_module_only(planted, capsys):
    status = main(["run", scenario_with_module(planted, "planted_evil"), *SHORT, "--bindings", "planted_evil"])
    err = capsys.readouterr().err
    assert (planted / "RAN").exists()          # imported because the user named it
    assert status == 2 and "module planted_evil holds no Actions registry for agent 'sonar'" in err
    (planted / "RAN").unlink()
    sys.modules.pop("planted_evil", None)
    main(["run", scenario_with_module(planted, "planted_evil"), *SHORT, "--bindings", "other"])
    assert not (planted / "RAN").exists()


def test_the_allowance_ends_with_its_block():
    assert trust.module_refusal("aop.agents.pilot") is None
    assert trust.module_refusal("my.actions") is not None
    with trust.allowing(["my.actions"]):
        assert trust.module_refusal("my.actions") is None
    assert trust.module_refusal("my.actions") is not None
    with pytest.raises(ValueError):
        with trust.allowing(["not a module"]):
            pass


def test_a_sweep_refuses_the_module_before_any_run_and_carries_the_allowance_to_its_workers(planted):
    path = scenario_with_module(planted, "planted_evil")
    with pytest.raises(SweepError, match="agents.sonar.module: module 'planted_evil' is not one"):
        plan(load(path), seeds=[0, 1])
    with trust.allowing(["planted_evil"]):
        specs = plan(load(path), seeds=[0, 1])
    assert [spec.bindings for spec in specs] == [("planted_evil",)] * 2
    assert not (planted / "RAN").exists()
    # a module set by --set is checked too
    with pytest.raises(SweepError, match="module 'os' is not one"):
        plan(load("tank-test1"), seeds=[0], settings={"agents.pilot.module": ["os"]})


def test_the_sweep_command_refuses_it_with_exit_2(planted, capsys):
    status = main(["sweep", scenario_with_module(planted, "planted_evil"), "--seeds", "0",
                   "--out", str(planted / "r.csv"), "--no-progress"])
    assert status == 2 and "is not one of the package's agent modules" in capsys.readouterr().err
    assert not (planted / "RAN").exists() and not (planted / "r.csv").exists()


def test_a_worker_applies_the_allowance_it_was_sent(planted):
    from aop.sweep.worker import execute
    with trust.allowing(["planted_evil"]):
        [spec] = plan(load(scenario_with_module(planted, "planted_evil")), seeds=[0])
    row = execute(spec)                       # outside the block: only spec.bindings allows it
    assert row["status"] == "failed" and "holds no Actions registry" in row["error"]
    assert (planted / "RAN").exists()


@pytest.mark.parametrize("key,value", [("program", "/etc/passwd"), ("csv", "/etc/passwd")])
def test_files_a_scenario_names_are_not_quoted_when_they_are_not_what_they_claim(tmp_path, capsys, key, value):
    secret = tmp_path / "secret"
    secret.write_text("TOP-SECRET first line\n")
    text = (bundled_dir() / "tank-test1.toml").read_text()
    if key == "program":
        text = text.replace('program = "pilot"', f'program = "{secret}"')
    else:
        text = text.replace('generator = "tank"', f'csv = "{secret}"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    status = main(["run", str(path), *SHORT])
    err = capsys.readouterr().err
    assert status == 2 and "TOP-SECRET" not in err
    assert ("is not a .aop file" if key == "program" else "is not a .csv file") in err


def test_a_terrain_flag_naming_another_kind_of_file_is_not_quoted(tmp_path, capsys):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET first line\n")
    status = main(["run", "tank-test1", "--terrain", str(secret), *SHORT])
    err = capsys.readouterr().err
    assert status == 2 and "TOP-SECRET" not in err and "is not a .csv file" in err


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_bindings_value_that_is_no_module_name_is_a_usage_error(tmp_path, capsys, command):
    extra = ["--seeds", "0", "--out", str(tmp_path / "r.csv")] if command == "sweep" else []
    status = main([command, "tank-test1", *extra, "--bindings", "os; rm -rf /"])
    err = capsys.readouterr().err
    assert status == 2 and "expected a dotted Python module name" in err and "Traceback" not in err
