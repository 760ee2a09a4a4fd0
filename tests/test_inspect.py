"""`aop inspect` and aop.inspection: an agent's mind at a time, rebuilt from a recorded trace."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from aop.cli import main
from aop.inspection import InspectError, agents_in, mind_at, read_trace
from aop.scenario.system_schema import load_system
from aop.system_run import run_system

ROOT = Path(__file__).resolve().parents[1]
SHOP = ROOT / "examples" / "shop" / "shop.toml"
PRINTER = ROOT / "examples" / "interp" / "printer.toml"


def _live_beliefs(mind) -> dict:
    return {json.dumps(_plain(r.fact)): (_plain(r.value), r.source, r.time, r.at) for r in mind.beliefs}


def _plain(value):
    return [_plain(v) for v in value] if isinstance(value, (list, tuple)) else value


def _traced_beliefs(rebuilt) -> dict:
    return {json.dumps(b.fact): (b.value, b.source, b.since, b.at) for b in rebuilt.beliefs}


@pytest.mark.parametrize("toml,until", [(SHOP, 12.5), (SHOP, 20.0), (PRINTER, 0.4), (PRINTER, 1.5)])
def test_rebuilt_mind_equals_the_live_mind(toml, until):
    scenario = replace(load_system(toml), duration=until, trace_minds=True)
    result = run_system(scenario, keep_trace=True)
    for name, agent in result.system.agents.items():
        rebuilt = mind_at(result.trace.events, name, until)
        live = agent.mind
        assert _traced_beliefs(rebuilt) == _live_beliefs(live)
        assert [c.id for c in rebuilt.commitments] == [c.ident for c in live.commitments.held]
        assert [_plain(c.action) for c in rebuilt.commitments] == [_plain(c.action) for c in live.commitments.held]
        ended_live = [(c.ident, c.status) for c in live.commitments.ended]
        assert [(e.id, e.status) for e in rebuilt.ended][-len(ended_live):] == ended_live
        assert list(rebuilt.capabilities) == [_plain(a) for a in live.capabilities]


@pytest.fixture(scope="module")
def printer_trace(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("inspect") / "printer.jsonl"
    run_system(load_system(PRINTER), trace_path=path)
    return path


def test_printer_job_is_held_then_dropped_by_the_unrequest(printer_trace):
    events = read_trace(printer_trace)
    assert agents_in(events) == ["client", "printer"]
    during = mind_at(events, "printer", 0.4)
    job = during.committed("print.job", to="client")
    assert job is not None and job.made == pytest.approx(0.1, abs=1e-3)
    assert during.belief("pages.wanted") == 3.0 and during.belief("printed") == 1.0
    [wanted] = [b for b in during.beliefs if b.fact == "pages.wanted"]
    assert wanted.source == "client" and wanted.since == pytest.approx(0.1, abs=1e-3)
    after = mind_at(printer_trace, "printer", 1.5)          # a path works as well as the events
    assert after.committed("print.job") is None
    [dropped] = [e for e in after.ended if e.status == "dropped"]
    assert dropped.action == "print.job" and "unrequested by client" in dropped.why
    assert during.capabilities is None and "not recorded" in during.text()


def test_beliefs_before_the_first_event_and_at_the_end(printer_trace):
    start = mind_at(printer_trace, "printer", 0.0)
    assert start.belief("paper") == 10.0 and start.belief("pages.wanted") is None
    assert mind_at(printer_trace, "printer").t == read_trace(printer_trace)[-1]["t"]


def test_repr_and_html_show_the_mind(printer_trace):
    mind = mind_at(printer_trace, "printer", 0.4)
    text = repr(mind)
    assert text.startswith("mind of printer at t=0.4 s")
    assert "B(pages.wanted, 3.0)  [from client, since t=0.1" in text and "OBL(client, print.job)" in text
    assert "<td>pages.wanted</td>" in mind._repr_html_()
    assert json.loads(mind.to_json())["agent"] == "printer"


def test_cli_text_and_json(capsys, printer_trace):
    assert main(["inspect", str(printer_trace), "--agent", "printer", "--at", "0.4"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "OBL(client, print.job)" in out
    assert main(["inspect", str(printer_trace), "--agent", "printer", "--at", "1.5 s", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["agent"] == "printer" and data["commitments"] == []
    assert main(["inspect", str(printer_trace)]) == 0
    out = capsys.readouterr().out
    assert "mind of client" in out and "mind of printer" in out


def test_cli_capabilities_with_mind_snapshots(capsys, tmp_path):
    trace = tmp_path / "t.jsonl"
    assert main(["run", str(PRINTER), "--minds", "--trace", str(trace), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["inspect", str(trace), "--agent", "printer", "--at", "0.4"]) == 0
    out = capsys.readouterr().out
    assert "capabilities (snapshot at t=0.3" in out and "CAN(print.page)" in out


@pytest.mark.parametrize("argv,message", [
    (["--agent", "printr"], "did you mean 'printer'"),
    (["--at", "-1"], "expected a time >= 0"),
    (["--at", "soon"], "expected a time >= 0"),
])
def test_cli_bad_questions(capsys, printer_trace, argv, message):
    assert main(["inspect", str(printer_trace), *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: ") and message in err and "Traceback" not in err


def test_cli_bad_trace_files(capsys, tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "seq": 0, "kind": "belief", "agent": "a", "fact": "x", "value": 1}\nnot json\n')
    assert main(["inspect", str(bad)]) == 2
    assert f"error: {bad}:2: not a trace line" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "none.jsonl")]) == 2
    assert "cannot read the trace" in capsys.readouterr().err
    with pytest.raises(InspectError):
        mind_at([], "a", 1.0)


def test_due_times_and_unknown_fields_of_the_trace_are_kept():
    events = [
        {"t": 0.0, "seq": 0, "kind": "belief", "agent": "a", "fact": ["departs", "f1"], "value": 36000.0,
         "source": "initial", "at": 3600.0, "about": "flight"},
        {"t": 1.0, "seq": 1, "kind": "commit", "agent": "a", "id": 1, "to": "b", "action": ["board", "f1"],
         "standing": False, "commitment_kind": "do", "due": 32400.0, "reason": "asked"},
        {"t": 2.0, "seq": 2, "kind": "commit", "agent": "a", "id": 2, "to": "b", "action": "greet",
         "standing": False, "commitment_kind": "do"},
        {"t": 3.0, "seq": 3, "kind": "failed", "agent": "a", "id": 2, "to": "b", "action": "greet",
         "why": "step greet could not run"},
    ]
    mind = mind_at(events, "a", 5.0)
    [held] = mind.commitments
    assert held.due == 32400.0 and held.extra == {"reason": "asked"}
    assert "due t=32400" in mind.text() and "reason=asked" in mind.text()
    [belief] = mind.beliefs
    assert belief.at == 3600.0 and belief.extra == {"about": "flight"} and "at 3600.0" in mind.text()
    assert [(e.id, e.status) for e in mind.ended] == [(2, "failed")]
    assert mind.belief(("departs", "f1")) == 36000.0 and mind.committed(("board", "f1")) is held
    assert mind_at(events, "a", 2.5).committed("greet") is not None
