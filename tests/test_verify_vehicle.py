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


# ----- aop verify on the sonar-pilot-mapper vehicle ---------------------------------------------

def test_verify_finds_the_pilot_silent_when_the_first_ping_is_lost_and_the_counterexample_is_viewable(tmp_path, capsys):
    props = tmp_path / "p.props"
    props.write_text("no deadlock\nsend pilot to plant every 0.4 s\n")
    prefix, rrd = tmp_path / "cx", tmp_path / "cx.rrd"
    status = main(["verify", SCENARIO, "--properties", str(props), "--until", "0.42", "--fault", DROP,
                   "--reduction", "dpor", "--no-progress", "--counterexample", str(prefix), "--rerun", str(rrd)])
    out = capsys.readouterr().out
    assert status == 1, out
    assert "VIOLATED: send pilot to plant every 0.4 s is violated: nothing from the start of the run" in out
    # the counterexample loses the first ping to the pilot (the default run keeps it)
    drops = [d for d in read_schedule(f"{prefix}.schedule.json") if d.kind == "drop"]
    assert drops[0].pick == 1
    replay = tmp_path / "replay.jsonl"
    assert main(["run", SCENARIO, "--schedule", f"{prefix}.schedule.json", "--duration", "0.42", "--fault", DROP,
                 "--no-progress", "--trace", str(replay)]) == 0
    assert replay.read_bytes() == Path(f"{prefix}.jsonl").read_bytes()
    assert rrd.stat().st_size > 0
    figures = tmp_path / "figures"
    assert main(["plot", f"{prefix}.jsonl", "--out", str(figures), "--kind", "pitch"]) == 0
    assert (figures / "cx-pitch.png").stat().st_size > 0


def test_rerun_without_a_counterexample_or_for_an_agent_system_is_bad_input(capsys):
    assert main(["verify", SCENARIO, "--rerun", "x.rrd", "--no-progress"]) == 2
    assert "--rerun records the counterexample" in capsys.readouterr().err
    store = Path(__file__).resolve().parent.parent / "examples" / "verify" / "store.toml"
    assert main(["verify", str(store), "--counterexample", "cx", "--rerun", "x.rrd", "--no-progress"]) == 2
    assert "--rerun records a vehicle scenario's run" in capsys.readouterr().err


def test_a_fault_for_an_agent_system_or_a_bad_fault_is_bad_input(capsys):
    store = Path(__file__).resolve().parent.parent / "examples" / "verify" / "store.toml"
    assert main(["verify", str(store), "--fault", DROP, "--no-progress"]) == 2
    assert "--fault applies to a vehicle scenario" in capsys.readouterr().err
    assert main(["verify", SCENARIO, "--fault", "drop:sonar->nobody:0.5", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "Traceback" not in err


@pytest.mark.slow
def test_verify_proves_the_pilot_commands_every_two_periods_when_the_mapper_link_is_lossy(capsys):
    status = main(["verify", SCENARIO, "--properties", str(Path(__file__).resolve().parent.parent / "examples" / "verify" / "auv.props"), "--until", "0.45",
                   "--fault", "drop:sonar->mapper:0.5", "--reduction", "dpor", "--no-progress"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "send pilot to plant every 0.8 s" in out and "VERIFIED" in out
