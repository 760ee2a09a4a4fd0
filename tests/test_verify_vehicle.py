"""`aop verify` on a vehicle scenario (docs/verification.md): a `drop` fault's lose-or-keep draw is a
decision a schedule file records and `aop run --schedule` replays; the sonar-pilot-mapper system is
explored over a few guidance samples with message loss as a choice."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aop.cli import main
from aop.verify.control import read_schedule

DROP = "drop:sonar->pilot:0.5"
SCENARIO = "sim-smooth-cooperative"


def _run(tmp_path: Path, name: str, *flags: str) -> tuple[dict, bytes]:
    summary, trace = tmp_path / f"{name}.json", tmp_path / f"{name}.jsonl"
    status = main(["run", SCENARIO, "--duration", "2", "--no-progress", "--fault", DROP,
                   "--summary", str(summary), "--trace", str(trace), *flags])
    assert status == 0
    return json.loads(summary.read_text()), trace.read_bytes()


def _lost(summary: dict) -> int:
    return sum(f.get("counts", {}).get("lost", 0) for f in summary["faults"]) if summary["faults"] else 0


def test_a_drop_fault_is_a_decision_and_the_recorded_run_is_the_seeded_one(tmp_path, capsys):
    plain, plain_trace = _run(tmp_path, "plain")
    saved, saved_trace = _run(tmp_path, "saved", "--save-schedule", str(tmp_path / "s.json"))
    capsys.readouterr()
    assert saved_trace == plain_trace
    drops = [d for d in read_schedule(tmp_path / "s.json") if d.kind == "drop"]
    assert drops and all(d.who == "sonar->pilot" and d.options == ("keep", "lose") for d in drops)
    assert sum(d.pick for d in drops) == plain_trace.count(b'"effect":"lost"') >= 1


def test_flipping_a_drop_decision_replays_the_other_outcome_exactly(tmp_path, capsys):
    _run(tmp_path, "saved", "--save-schedule", str(tmp_path / "s.json"))
    data = json.loads((tmp_path / "s.json").read_text())
    # the decisions up to the first drop, flipped there; after a schedule's end the run takes the defaults
    index = next(i for i, d in enumerate(data["decisions"]) if d["kind"] == "drop")
    data["decisions"] = data["decisions"][:index + 1]
    first = data["decisions"][index]
    first["pick"] = 1 - first["pick"]
    flipped = tmp_path / "flipped.json"
    flipped.write_text(json.dumps(data))
    a = _run(tmp_path, "a", "--schedule", str(flipped))[1]
    b = _run(tmp_path, "b", "--schedule", str(flipped))[1]
    capsys.readouterr()
    original = (tmp_path / "saved.jsonl").read_bytes()
    assert a == b != original
    lost_at = [json.loads(line)["t"] for line in a.splitlines() if b'"effect":"lost"' in line]
    original_lost = [json.loads(line)["t"] for line in original.splitlines() if b'"effect":"lost"' in line]
    # the first message of the pair goes the other way; the later draws are the fault's own
    assert (first["t"] in lost_at) == (first["pick"] == 1) and (first["t"] in original_lost) != (first["pick"] == 1)


def test_a_schedule_without_the_fault_it_was_made_with_is_bad_input(tmp_path, capsys):
    _run(tmp_path, "saved", "--save-schedule", str(tmp_path / "s.json"))
    trace = tmp_path / "t.jsonl"
    status = main(["run", SCENARIO, "--duration", "2", "--no-progress", "--schedule", str(tmp_path / "s.json"),
                   "--trace", str(trace)])
    err = capsys.readouterr().err
    assert status == 2 and "error: --schedule the run left the schedule at decision" in err
    assert "Traceback" not in err and not trace.exists()
