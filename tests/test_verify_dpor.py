"""The dynamic partial-order reduction with sleep sets (aop.verify.dpor, docs/verification.md): races
found from the executed steps' footprints, every end state of the full search reached, the seeded
bug found and the fix proved with fewer runs than the static reduction."""

from __future__ import annotations

from pathlib import Path

import pytest

from aop.cli import main
from aop.scenario.system_schema import load_system
from aop.verify.dpor import Frame, Step, races
from aop.verify.explore import Explorer
from aop.verify.properties import load_properties
from verify_race import end_states, write_race

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "examples" / "verify"


def _frame(*options: str) -> Frame:
    return Frame("ready", len(options), options, 0, {0}, {0})


@pytest.mark.parametrize("second, t, raced", [
    ({("ch", "x")}, 0.0, True),           # both touch channel x at one instant: a race
    ({("ch", "y")}, 0.0, False),          # disjoint footprints: independent
    ({("ch", "x")}, 1.0, False),          # another instant: never co-enabled
    (None, 0.0, True),                    # a step that may touch anything
])
def test_a_race_between_two_steps_puts_the_second_process_in_the_first_decisions_backtrack_set(second, t, raced):
    frame = _frame("a", "b")
    steps = [Step("a", 0.0, 0, {("cpu", "t1"), ("ch", "x")}), Step("b", t, None, second)]
    races(steps, [frame])
    assert frame.backtrack == ({0, 1} if raced else {0})


def test_a_race_already_ordered_by_happens_before_is_not_reversed():
    # a -> c (channel x) and c -> b (cpu t3): b's step depends on a only through c, which the
    # reversal of (c, b) covers; a is not b's race, so decision 0 keeps {a} and decision 1 gets b
    first, second = _frame("a", "b", "c"), _frame("b", "c")
    steps = [Step("a", 0.0, 0, {("cpu", "t1"), ("ch", "x")}), Step("c", 0.0, 1, {("cpu", "t3"), ("ch", "x")}),
             Step("b", 0.0, None, {("cpu", "t3"), ("ch", "x")})]
    races(steps, [first, second])
    assert first.backtrack == {0, 2} and second.backtrack == {0}


def test_a_process_not_ready_at_the_racing_decision_backtracks_every_option():
    frame = _frame("a", "c")
    races([Step("a", 0.0, 0, {("ch", "x")}), Step("b", 0.0, None, {("ch", "x")})], [frame])
    assert frame.backtrack == {0, 1}


@pytest.fixture(scope="module")
def race(tmp_path_factory) -> Path:
    """Two buyers who each choose (an OR) to ask the seller at t = 0 or not: four end states."""
    return write_race(tmp_path_factory.mktemp("race"))


def test_dpor_reaches_every_end_state_the_full_search_reaches(race):
    full_runs, full = end_states(race, until=7e-5, reduction=False)
    dpor_runs, reduced = end_states(race, until=7e-5, dpor=True)
    assert reduced == full and len(full) == 4
    assert dpor_runs < full_runs / 10


def test_dpor_reaches_the_end_states_of_the_static_reduction_on_the_store_over_two_ticks():
    # (the full search does not finish within thousands of runs here; the static one is checked
    # against it in test_verify.py)
    static_runs, static = end_states(FIXTURES / "store.toml", until=2.01, por=True, hashing=False)
    dpor_runs, dynamic = end_states(FIXTURES / "store.toml", until=2.01, dpor=True)
    assert dynamic == static and len(static) == 4
    assert dpor_runs < static_runs


def test_dpor_finds_the_seeded_bug_and_proves_the_fix_in_fewer_runs_than_the_static_reduction():
    buggy = Explorer(load_system(FIXTURES / "store.toml"), load_properties(FIXTURES / "store.props"), dpor=True).explore()
    assert buggy.complete and buggy.counterexample.violation.kind == "never"
    fixed = Explorer(load_system(FIXTURES / "store_fixed.toml"), load_properties(FIXTURES / "store_fixed.props"),
                     dpor=True).explore()
    static = Explorer(load_system(FIXTURES / "store_fixed.toml"), load_properties(FIXTURES / "store_fixed.props"),
                      por=True, hashing=True).explore()
    assert fixed.complete and fixed.counterexample is None and static.counterexample is None
    assert fixed.runs < static.runs


def test_verify_reduction_dpor_on_the_command_line(tmp_path, capsys):
    prefix = tmp_path / "cx"
    status = main(["verify", str(FIXTURES / "store.toml"), "--properties", str(FIXTURES / "store.props"),
                   "--reduction", "dpor", "--no-progress", "--counterexample", str(prefix)])
    out = capsys.readouterr().out
    assert status == 1 and "dynamic partial-order reduction" in out and "?n = -1" in out
    replay = tmp_path / "replay.jsonl"
    assert main(["run", str(FIXTURES / "store.toml"), "--no-progress", "--schedule", f"{prefix}.schedule.json",
                 "--duration", "5", "--trace", str(replay)]) == 0
    assert replay.read_bytes() == Path(f"{prefix}.jsonl").read_bytes()


@pytest.mark.slow
def test_the_dask_executor_splits_the_search_and_reaches_the_local_verdicts(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    prefix = tmp_path / "cx"
    status = main(["verify", str(FIXTURES / "store.toml"), "--properties", str(FIXTURES / "store.props"),
                   "--executor", "dask", "--workers", "2", "--no-progress", "--counterexample", str(prefix)])
    assert status == 1 and "?n = -1" in capsys.readouterr().out
    replay = tmp_path / "replay.jsonl"
    assert main(["run", str(FIXTURES / "store.toml"), "--no-progress", "--schedule", f"{prefix}.schedule.json",
                 "--duration", "5", "--trace", str(replay)]) == 0
    assert replay.read_bytes() == Path(f"{prefix}.jsonl").read_bytes()
    assert main(["verify", str(FIXTURES / "store_fixed.toml"), "--executor", "dask", "--workers", "2",
                 "--no-progress"]) == 0


def test_dask_with_the_dynamic_reduction_is_bad_input(capsys):
    assert main(["verify", str(FIXTURES / "store.toml"), "--executor", "dask", "--reduction", "dpor",
                 "--no-progress"]) == 2
    assert "--reduction dpor runs on this machine" in capsys.readouterr().err
