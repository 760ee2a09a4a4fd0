"""The airline example (examples/airline) runs with one `aop run` command, and its events — the timed
boarding pass, the UNREQUEST before it is due, the capability that turns false, the refusal — are
visible in the summary, the trace and `aop inspect`."""

from __future__ import annotations

import json
from pathlib import Path

from aop.cli import main
from aop.inspection import mind_at

AIRLINE = Path(__file__).resolve().parent.parent / "examples" / "airline" / "airline.toml"


def _run(tmp_path, capsys):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    status = main(["run", str(AIRLINE), "--trace", str(trace), "--summary", str(summary)])
    capsys.readouterr()
    assert status == 0
    return [json.loads(line) for line in trace.read_text().splitlines()], json.loads(summary.read_text())


def test_the_airline_runs_with_one_command_and_counts_its_outcomes(tmp_path, capsys):
    events, summary = _run(tmp_path, capsys)
    airline = summary["agents"]["airline"]["commitments"]
    assert (airline["refused"], airline["dropped"], airline["failed"]) == (1, 2, 0)
    why = {(e["kind"], e.get("why")) for e in events if e.get("agent") == "airline"}
    assert ("drop", "unrequested by bob") in why
    assert ("drop", "no longer capable") in why
    assert ("refuse", "not capable") in why


def test_the_pass_is_pending_with_its_due_time_then_done_at_it(tmp_path, capsys):
    events, _ = _run(tmp_path, capsys)
    at_830 = mind_at(events, "airline", 8.5 * 3600)
    pending = {tuple(c.action): c.due for c in at_830.commitments}
    assert pending == {("issue.boarding.pass", "alice", "f100"): 9 * 3600.0,
                       ("issue.boarding.pass", "carol", "f200"): 10 * 3600.0}
    done = [e for e in events if e["kind"] == "done" and e.get("agent") == "airline"
            and e["action"][0] == "issue.boarding.pass"]
    # done at the due tick: after the tick's start by its CPU time (all five agents share t0),
    # never a tick (1 min) later
    assert [e["action"][1] for e in done] == ["alice"]
    assert done[0]["due"] == 9 * 3600.0
    assert 9 * 3600.0 <= done[0]["t"] < 9 * 3600.0 + 30.0, done[0]["t"]
