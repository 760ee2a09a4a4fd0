"""`aop verify` and schedules (docs/verification.md): decisions replayed exactly, the seeded
over-commitment bug found with a replayable counterexample, the fixed store proved over the same
bound, the reductions preserving what a full search reaches, and properties with located errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aop.cli import main
from aop.lang.diagnostics import DiagnosticError
from aop.scenario.system_schema import load_system
from aop.system_run import run_system
from aop.verify.control import Controller, read_schedule, write_schedule
from aop.verify.explore import Explorer
from aop.verify.properties import load_properties, parse_properties
from verify_race import end_states, write_race

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "examples" / "verify"
BUGGY, FIXED = FIXTURES / "store.toml", FIXTURES / "store_fixed.toml"
PROPS, FIXED_PROPS = FIXTURES / "store.props", FIXTURES / "store_fixed.props"
SHOP, PRINTER = ROOT / "examples" / "shop" / "shop.toml", ROOT / "examples" / "interp" / "printer.toml"


def _sha(path: Path, *flags: str, capsys) -> str:
    status = main(["run", str(path), "--no-progress", *flags])
    out = capsys.readouterr()
    assert status == 0, out.err
    return out


# ----- decisions and schedule files --------------------------------------------------------------

@pytest.mark.parametrize("system", [SHOP, PRINTER])
def test_a_controller_taking_the_first_option_runs_exactly_the_fifo_schedule(system):
    scenario = load_system(system)
    plain = run_system(scenario).summary["trace_sha256"]
    controller = Controller()
    controlled = run_system(scenario, schedule=controller).summary["trace_sha256"]
    assert controlled == plain
    assert controller.decisions and all(d.pick == 0 for d in controller.decisions)


def test_a_saved_schedule_replays_byte_for_byte_and_differs_from_the_default(tmp_path, capsys):
    # a schedule that takes other options: the shortest counterexample of the buggy store
    report = Explorer(load_system(BUGGY), load_properties(PROPS)).explore()
    picks = [d.pick for d in report.counterexample.decisions]
    assert any(picks)
    schedule = tmp_path / "s.json"
    controller = Controller(picks)
    first = run_system(load_system(BUGGY), schedule=controller).summary["trace_sha256"]
    write_schedule(schedule, controller.decisions, "store")
    runs = []
    for name in ("a", "b"):
        main(["run", str(BUGGY), "--no-progress", "--schedule", str(schedule), "--summary", str(tmp_path / f"{name}.json"),
              "--trace", str(tmp_path / f"{name}.jsonl"), "--save-schedule", str(tmp_path / f"{name}.schedule.json")])
        capsys.readouterr()
        runs.append(json.loads((tmp_path / f"{name}.json").read_text())["trace_sha256"])
    assert runs[0] == runs[1] == first
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()
    assert read_schedule(tmp_path / "a.schedule.json") == read_schedule(schedule)
    assert first != run_system(load_system(BUGGY)).summary["trace_sha256"]


def test_a_schedule_of_another_system_is_bad_input_and_writes_nothing(tmp_path, capsys):
    schedule = tmp_path / "s.json"
    controller = Controller()
    run_system(load_system(PRINTER), schedule=controller)
    write_schedule(schedule, controller.decisions, "printer")
    trace = tmp_path / "t.jsonl"
    status = main(["run", str(BUGGY), "--no-progress", "--schedule", str(schedule), "--trace", str(trace)])
    err = capsys.readouterr().err
    assert status == 2
    assert "error: --schedule the run left the schedule at decision 1" in err
    assert "Traceback" not in err and not trace.exists()


@pytest.mark.parametrize("text, message", [
    ("not json", "not JSON"),
    ('{"format": "other"}', "not a schedule file"),
    ('{"format": "aop-schedule/1", "decisions": [{"kind": "ready", "n": 2, "pick": 5}]}', "decision 1"),
])
def test_a_malformed_schedule_file_is_one_error_line(tmp_path, capsys, text, message):
    schedule = tmp_path / "s.json"
    schedule.write_text(text)
    status = main(["run", str(BUGGY), "--no-progress", "--schedule", str(schedule)])
    err = capsys.readouterr().err
    assert status == 2 and message in err and err.startswith("error: --schedule ")


# ----- the seeded bug and its fix ----------------------------------------------------------------

def test_verify_finds_the_over_commitment_and_its_counterexample_replays(tmp_path, capsys):
    prefix = tmp_path / "cx"
    status = main(["verify", str(BUGGY), "--properties", str(PROPS), "--no-progress",
                   "--counterexample", str(prefix)])
    out = capsys.readouterr().out
    assert status == 1
    assert "VIOLATED: never store: B(stock(?i), ?n) and ?n < 0" in out and "?n = -1" in out
    schedule, trace = Path(f"{prefix}.schedule.json"), Path(f"{prefix}.jsonl")
    stock = [json.loads(line)["value"] for line in trace.read_text().splitlines()
             if '"stock"' in line and '"belief"' in line]
    assert stock[-1] == -1.0
    # the default (FIFO, "first") run does not show the bug: the counterexample takes another option
    assert any(d.pick for d in read_schedule(schedule))
    default = tmp_path / "default.jsonl"
    assert main(["run", str(BUGGY), "--no-progress", "--trace", str(default)]) == 0
    assert min(json.loads(line)["value"] for line in default.read_text().splitlines()
               if '"stock"' in line and '"belief"' in line) == 0.0
    replay = tmp_path / "replay.jsonl"
    assert main(["run", str(BUGGY), "--no-progress", "--schedule", str(schedule), "--duration", "5",
                 "--trace", str(replay)]) == 0
    capsys.readouterr()
    assert replay.read_bytes() == trace.read_bytes()


def test_verify_proves_the_fixed_store_over_the_same_bound(capsys):
    status = main(["verify", str(FIXED), "--properties", str(FIXED_PROPS), "--no-progress"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "VERIFIED: every schedule up to t=5 s satisfies the properties" in out


# ----- the reductions ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def race(tmp_path_factory) -> Path:
    """Two buyers who each choose (an OR) to ask the seller at t = 0 or not: four end states."""
    return write_race(tmp_path_factory.mktemp("race"))


def test_the_partial_order_reduction_reaches_every_end_state_a_full_search_reaches(race):
    full_runs, full = end_states(race, until=7e-5, reduction=False)
    por_runs, reduced = end_states(race, until=7e-5, por=True, hashing=False)
    assert reduced == full and len(full) == 4          # the four OR combinations of the two buyers
    assert por_runs < full_runs / 10


@pytest.mark.parametrize("text, violated", [
    ("never buyer_b: B(asked(widget))\n", True),      # buyer_b asks at once under one of its OR choices
    ("never buyer_b: B(reserved(widget))\n", False),  # no answer can have come back by then
])
def test_state_pruning_and_reduction_agree_with_the_full_search_on_the_verdict(race, text, violated):
    props = parse_properties(text)
    reduced = Explorer(load_system(race), props, until=7e-5).explore()
    full = Explorer(load_system(race), props, until=7e-5, reduction=False).explore()
    assert reduced.complete and full.complete
    assert (reduced.counterexample is not None) == (full.counterexample is not None) == violated
    assert reduced.runs < full.runs


# ----- properties --------------------------------------------------------------------------------

def test_a_response_bound_shorter_than_a_tick_is_violated_and_a_longer_one_holds():
    scenario = load_system(FIXED)
    tight = Explorer(scenario, parse_properties("respond fixed_store to REQUEST within 0.5 s\n")).explore()
    assert tight.counterexample is not None and tight.counterexample.violation.kind == "respond"
    loose = Explorer(scenario, parse_properties("respond fixed_store to REQUEST within 1.5 s\n")).explore()
    assert loose.counterexample is None and loose.complete


def test_an_always_invariant_is_checked_on_the_live_mind():
    scenario = load_system(FIXED)
    report = Explorer(scenario, parse_properties("always fixed_store: B(stock(widget), ?n) and ?n > 0\n")).explore()
    assert report.counterexample.violation.kind == "always"
    assert report.counterexample.violation.time > 2.0       # the one widget goes in the store's third tick


def test_a_properties_file_with_errors_reports_each_located(tmp_path, capsys):
    props = tmp_path / "bad.props"
    props.write_text("never store: B(stock(?i), ?n) and and\nnever nobody: B(x)\n")
    status = main(["verify", str(FIXED), "--properties", str(props), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2
    assert f"{props}:1:35: error: in the condition:" in err and "Traceback" not in err
    props.write_text("never nobody: B(x)\n")
    status = main(["verify", str(FIXED), "--properties", str(props), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and f"{props}:1:1: error: no agent named 'nobody'" in err


def test_a_property_line_that_is_not_a_property_is_located():
    with pytest.raises(DiagnosticError) as error:
        parse_properties("no deadlock\nsometimes store: B(x)\n", "p.props")
    assert str(error.value).startswith("p.props:2:1: error: unexpected 'sometimes'")


@pytest.mark.parametrize("flags, message", [
    (["--workers", "0"], "--workers must be at least 1"),
    (["--scheduler", "tcp://x:1"], "--scheduler needs --executor dask"),
    (["--until", "soon"], "--until soon: expected a positive time"),
    (["--max-runs", "0"], "--max-runs must be at least 1"),
])
def test_bad_verify_flags_are_one_error_line(capsys, flags, message):
    assert main(["verify", str(FIXED), "--no-progress", *flags]) == 2
    assert message in capsys.readouterr().err


def test_a_search_cut_by_max_runs_says_it_is_incomplete(capsys):
    assert main(["verify", str(FIXED), "--no-progress", "--max-runs", "2"]) == 3
    assert "INCOMPLETE" in capsys.readouterr().out


# ----- properties: sections in programs ----------------------------------------------------------

def _buggy_store_with_section(folder: Path, section: str) -> Path:
    """The seeded-bug store fixture, copied with a properties: section before its rules."""
    for name in ("buyers.aop", "store.toml"):
        (folder / name).write_text((FIXTURES / name).read_text())
    store = (FIXTURES / "store.aop").read_text()
    assert "\nrules:" in store
    (folder / "store.aop").write_text(store.replace("\nrules:", "\nproperties:\n" + section + "\nrules:", 1))
    return folder / "store.toml"


def test_a_properties_section_finds_the_seeded_bug_as_the_file_does(tmp_path, capsys):
    system = _buggy_store_with_section(tmp_path, "    never B(stock(?i), ?n) and ?n < 0\n    no deadlock\n")
    status = main(["verify", str(system), "--no-progress"])
    out = capsys.readouterr().out
    assert status == 1, out
    assert "properties: no deadlock; no runaway; never store: B(stock(?i), ?n) and ?n < 0" in out
    assert "VIOLATED: never store: B(stock(?i), ?n) and ?n < 0 is violated" in out and "?n = -1" in out


def test_the_fixed_store_proves_its_own_properties_section(capsys):
    status = main(["verify", str(FIXED), "--no-progress"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "respond fixed_store to REQUEST within 2 s" in out
    assert "always fixed_store: B(stock(widget), ?n)" in out


def test_a_properties_section_response_bound_is_checked(tmp_path, capsys):
    # the store answers in its next tick (1 s): a 0.5 s bound fails, as the file's does
    system = _buggy_store_with_section(tmp_path, "    respond to REQUEST within 500 ms\n")
    assert main(["verify", str(system), "--no-progress"]) == 1
    assert "VIOLATED: respond store to REQUEST within 0.5 s" in capsys.readouterr().out


def test_a_properties_section_send_bound_is_checked(tmp_path, capsys):
    # the store tells each buyer it sells at t = 0 and answers in later ticks: nothing for 0.5 s after
    system = _buggy_store_with_section(tmp_path, "    send to buyer_a every 500 ms\n")
    assert main(["verify", str(system), "--no-progress", "--reduction", "dpor"]) == 1
    assert "VIOLATED: send store to buyer_a every 0.5 s is violated: nothing from t=" in capsys.readouterr().out


def test_a_properties_section_with_errors_reports_each_located(tmp_path, capsys):
    program = tmp_path / "bad.aop"
    program.write_text("agent a period 1 s\nbeliefs:\n    B(to, 1)\n    B(never, 2)\nproperties:\n"
                       "    never ?m < 0\n    respond to REQUEST within 0 s\n    respond to INFORM within 3 m\n"
                       "    always B(to, ?x)\n")
    status = main(["check", str(program)])
    err = capsys.readouterr().err
    assert status == 2
    assert f"{program}:6:11: error: unbound variable ?m" in err
    assert f"{program}:7:31: error: the response bound must be greater than 0 s" in err
    assert f"{program}:8:30: error: the response bound is a time: write it in s, ms, min or h, not m" in err
    assert err.count("error:") == 3 and "Traceback" not in err      # 'to' and 'never' stay names
    program.write_text("agent a period 1 s\nproperties:\n    sometimes B(x)\n")
    assert main(["check", str(program)]) == 2
    assert f"{program}:3:5: error: unexpected" in capsys.readouterr().err
