"""Fault injection: each kind acts at its time, is in the summary and the trace; bad specs are
located errors; the pilot degrades without the mapper and recovers; deadlock and runaway through
the CLI."""

from __future__ import annotations

import json
import math

import pytest

from aop.cli import main
from aop.runtime import Kernel
from aop.scenario import load
from aop.scenario.faults import FaultSpecError, check_faults, parse_fault
from aop.scenario.runner import run_scenario


def short(name: str, duration: float = 12.0):
    return load(name).with_overrides({"duration_s": duration})


def events(result, kind):
    return [e for e in result.trace.events if e["kind"] == kind]


# ------------------------------------------------------------------------------------ parsing

@pytest.mark.parametrize("spec, kind", [
    ("kill:mapper@60", "kill"), ("drop:mapper->pilot:0.5", "drop"), ("delay:sonar->pilot:0.25", "delay"),
    ("sonar:60:dropout:0.3", "dropout"), ("sonar:60:miss:0.3", "miss"), ("sonar:b1:stuck@20", "stuck"), ("sonar:90.0:stuck@0", "stuck"),
])
def test_good_specs_parse(spec, kind):
    assert parse_fault(spec).kind == kind


@pytest.mark.parametrize("spec, words", [
    ("explode:mapper@3", "unknown fault kind 'explode'"),
    ("kill:mapper", "malformed kill fault"),
    ("kill:mapper@-1", "time -1 must be a non-negative number"),
    ("drop:mapper->pilot:1.5", "outside [0, 1]"),
    ("drop:mapper->pilot:-0.1", "outside [0, 1]"),
    ("delay:mapper->pilot:", "malformed delay fault"),
    ("sonar:60:dropout:2", "outside [0, 1]"),
    ("sonar:60:melt", "malformed sonar fault"),
    ("drop:pilot->pilot:0.1", "both 'pilot'"),
    ("", "empty fault spec"),
    ("kill:mapper@1e999", "non-negative number"),
])
def test_bad_specs_are_errors_naming_the_spec(spec, words):
    with pytest.raises(FaultSpecError) as info:
        parse_fault(spec)
    assert words in str(info.value) and f"fault {spec.strip()!r}" in str(info.value)


def test_unknown_agent_and_beam_are_named_against_the_scenario():
    scenario = load("sim-steep-cooperative")
    with pytest.raises(FaultSpecError, match="unknown agent 'navigator'; agents: sonar, pilot, mapper"):
        check_faults(scenario, ["kill:navigator@3"])
    with pytest.raises(FaultSpecError, match=r"unknown beam '45'; beams: 0 \(b0\), 30 \(b1\)"):
        check_faults(scenario, ["sonar:45:dropout:0.1"])
    with pytest.raises(FaultSpecError, match="unknown beam 'b7'"):
        check_faults(scenario, ["sonar:b7:stuck@1"])


def test_a_bad_scenario_fault_names_the_file_and_line(tmp_path, capsys):
    text = load("tank-test4").source
    path = tmp_path / "faulty.toml"
    body = open(text, encoding="utf-8").read()
    path.write_text(body + '\n[[faults]]\nspec = "drop:mapper->pilot:7"\n', encoding="utf-8")
    line = len((body + "\n[[faults]]\n").splitlines()) + 1
    status = main(["run", str(path), "--no-progress", "--duration", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert err == [f"{path}:{line}: error: fault 'drop:mapper->pilot:7': probability 7 is outside [0, 1]"]


# ------------------------------------------------------------------------------ each kind acts

def test_kill_stops_the_transputer_at_its_time_and_messages_to_it_are_lost():
    result = run_scenario(short("tank-test4"), faults=["kill:mapper@5"], keep_trace=True)
    [fault] = result.summary["faults"]
    assert fault["kind"] == "kill" and fault["activated_at"] == 5.0 and fault["processes_killed"] > 0
    [event] = [e for e in events(result, "fault") if e["effect"] == "activated"]
    assert event["t"] == 5.0 and event["agents"] == ["mapper"]
    sends = events(result, "send")
    assert any(e["to"] == "mapper" for e in events(result, "receive") if e["t"] < 5.0)
    assert not any(e["msg"]["from"] == "mapper" for e in sends if e["t"] > 5.0)
    late = [e for e in sends if e["msg"]["to"] == "mapper" and e["t"] > 5.0]
    assert late, "the sonar keeps informing the dead mapper"
    received = {e["id"] for e in events(result, "receive") if e["to"] == "mapper"}
    assert not received & {e["msg"]["id"] for e in late}      # lost, never delivered
    mailbox = result.built.system.bus.ports["sonar"]
    assert mailbox.started                                     # the sender did not hang either


def test_drop_loses_each_message_with_its_probability_reproducibly():
    scenario = short("tank-test4", 8.0)
    first = run_scenario(scenario, faults=["drop:sonar->pilot:0.5"], keep_trace=True)
    again = run_scenario(scenario, faults=["drop:sonar->pilot:0.5"])
    [fault] = first.summary["faults"]
    sent = [e for e in events(first, "send") if e["msg"]["from"] == "sonar" and e["msg"]["to"] == "pilot"]
    lost = {e["id"] for e in events(first, "fault") if e["effect"] == "lost"}
    got = {e["id"] for e in events(first, "receive") if e["from"] == "sonar" and e["to"] == "pilot"}
    assert fault["lost"] == len(lost) and 0.2 * len(sent) < len(lost) < 0.8 * len(sent)
    assert not lost & got and len(lost) + len(got) == len(sent)
    assert again.summary["trace_sha256"] == first.summary["trace_sha256"]
    none = run_scenario(scenario, faults=["drop:sonar->pilot:0"])
    assert none.summary["faults"][0].get("lost", 0) == 0


def test_delay_makes_messages_arrive_that_much_later():
    base = run_scenario(short("tank-test4", 6.0), keep_trace=True)
    late = run_scenario(short("tank-test4", 6.0), faults=["delay:sonar->pilot:0.25"], keep_trace=True)

    def lags(result):
        sent = {e["msg"]["id"]: e["t"] for e in events(result, "send")
                if e["msg"]["from"] == "sonar" and e["msg"]["to"] == "pilot"}
        return [e["t"] - sent[e["id"]] for e in events(result, "receive") if e["id"] in sent]

    assert max(lags(base)) < 0.01
    assert lags(late) and min(lags(late)) >= 0.25 and max(lags(late)) < 0.26
    assert late.summary["faults"][0]["delayed"] > 0


def _pings(result, beam):
    return [(e["t"], e["msg"]["content"][1]) for e in events(result, "send")
            if e["msg"]["from"] == "plant" and e["msg"]["content"][0] == "ping"]


def test_sonar_dropout_flags_that_beams_readings_invalid_and_only_that_beams():
    # the transducer's reading is lost: no echo and no valid reading (its built-in test), every ping
    result = run_scenario(short("tank-test4", 6.0), faults=["sonar:0:dropout:1"], keep_trace=True)
    data = [content for _, content in _pings(result, 0)]
    assert data and all(not d["echo"][0] and d["valid"] == [False, True, True] for d in data)
    assert all(d["echo"][1] for d in data)
    assert result.summary["faults"][0]["invalid"] == len(data)


def test_sonar_miss_loses_echoes_of_that_beam_with_the_reading_still_valid():
    # an echo simply missed reads as "no echo within range": nothing in the data says otherwise
    result = run_scenario(short("tank-test4", 6.0), faults=["sonar:0:miss:1"], keep_trace=True)
    data = [content for _, content in _pings(result, 0)]
    assert data and all(not d["echo"][0] and "valid" not in d for d in data) and all(d["echo"][1] for d in data)
    assert result.summary["faults"][0]["missed"] == len(data)


def test_a_fault_free_ping_carries_no_validity_field():
    result = run_scenario(short("tank-test4", 2.0), keep_trace=True)
    data = [content for _, content in _pings(result, 0)]
    assert data and not [d for d in data if "valid" in d]


def test_a_stuck_beam_repeats_its_last_range_from_its_time():
    result = run_scenario(short("tank-test4", 10.0), faults=["sonar:b1:stuck@4"], keep_trace=True)
    pings = _pings(result, 1)
    before = [d["ranges"][1] for t, d in pings if t < 4.0]
    after = [d["ranges"][1] for t, d in pings if t >= 4.0]
    assert len(set(before)) > 1 and len(after) > 3 and set(after) == {before[-1]}
    [fault] = result.summary["faults"]
    assert fault["activated_at"] == 4.0 and fault["stuck_pings"] == len(after)


def test_a_fault_free_run_is_not_changed_by_the_fault_machinery():
    scenario = short("tank-test4", 6.0)
    plain = run_scenario(scenario)
    idle = run_scenario(scenario, faults=["drop:sonar->pilot:0"])
    assert plain.summary["faults"] == []
    assert plain.summary["min_clearance_m"] == idle.summary["min_clearance_m"]


# --------------------------------------------------------------------------- graceful degradation

def _beliefs(result, fact):
    return [(e["t"], e["value"]) for e in events(result, "belief") if e.get("fact") == fact and e["agent"] == "pilot"]


@pytest.mark.parametrize("spec", ["kill:mapper@60", "drop:mapper->pilot:0.5"])
def test_the_pilot_degrades_without_the_mapper_and_does_not_collide(spec):
    result = run_scenario(load("sim-steep-cooperative"), faults=[spec], keep_trace=True)
    assert not result.summary["collided"]
    changes = _beliefs(result, "mapper")
    assert ("unavailable" in [v for _, v in changes])
    pilot = result.built.pilot
    assert pilot.degraded_s(result.summary["sim_time_s"]) > 0
    assert pilot.wide_laws.params.z0 == pytest.approx(1.5 * pilot.laws.params.z0)
    if spec.startswith("kill"):
        when = [t for t, v in changes if v == "unavailable"][0]
        assert 60.0 < when < 62.0                          # three 0.4 s samples after the kill
        assert changes[-1][1] == "unavailable"             # a dead mapper never comes back
    else:
        assert changes[-1][1] == "available" or len(changes) > 2   # it recovers when answers come


def test_the_pilot_never_waits_on_the_dead_mapper():
    result = run_scenario(short("sim-steep-cooperative", 90.0), faults=["kill:mapper@30"], keep_trace=True)
    asks = [e for e in events(result, "send") if e["msg"]["from"] == "pilot" and e["msg"]["to"] == "mapper"
            and e["msg"]["performative"] == "REQUEST"]
    late = [e for e in asks if e["t"] > 32.0]
    assert late and all(e["msg"]["mode"] == "future" for e in late)
    assert result.summary["deadline_misses"] == 0


# ------------------------------------------------------------------- kernel faults through the CLI

def _deadlocked_result():
    kernel = Kernel()
    a, b = kernel.channel("a"), kernel.channel("b")

    def left(out, inp):
        yield out.write(1)
        yield inp.read()

    def right(out, inp):
        yield out.write(2)
        yield inp.read()

    kernel.spawn(left(a, b), "left")
    kernel.spawn(right(b, a), "right")
    return kernel.run()


def test_a_deadlock_is_reported_on_stderr_with_its_cycle_and_exit_3(monkeypatch, capsys, tmp_path):
    import aop.scenario.runner as runner

    deadlocked = _deadlocked_result()
    monkeypatch.setattr(runner, "_run_slice", lambda kernel, until: deadlocked)
    summary = tmp_path / "s.json"
    status = main(["run", "tank-test1", "--no-progress", "--duration", "2", "--summary", str(summary)])
    err = capsys.readouterr().err
    assert status == 3 and not summary.exists()
    assert "error: the simulation deadlocked" in err
    assert "wait-for cycle: left --write 'a'--> right --write 'b'--> left" in err
    assert "Traceback" not in err


RUNAWAY_MODULE = '''
from aop.runtime.bindings import Actions
actions = Actions("sonar")

@actions.primitive("read.echo.sounders", instructions=0)
def read_echo_sounders(ctx):
    while True:                        # never completes: charges CPU for ever
        yield ctx.compute(instructions=1000)

# the rest of sonar.aop's actions (the echo gate), never reached
@actions.primitive("classify.echoes")
def classify_echoes(ctx):
    return False

@actions.primitive("reject.echoes")
def reject_echoes(ctx, kind):
    return False

@actions.primitive("withhold.invalid.beams")
def withhold_invalid_beams(ctx):
    return False
'''


def test_a_runaway_action_is_stopped_by_its_budget_and_named_exit_4(monkeypatch, capsys, tmp_path):
    (tmp_path / "runaway_sonar.py").write_text(RUNAWAY_MODULE, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "runaway.toml"
    body = open(load("tank-test1").source, encoding="utf-8").read()
    body = body.replace('module = "aop.agents.sonar"', 'module = "runaway_sonar"\ncpu_budget_s = 0.5')
    assert "runaway_sonar" in body
    path.write_text(body, encoding="utf-8")
    status = main(["run", str(path), "--no-progress", "--duration", "10", "--bindings", "runaway_sonar"])
    err = capsys.readouterr().err
    assert status == 4 and "Traceback" not in err
    assert "agent 'sonar': action 'read.echo.sounders'" in err and "budget of 0.5 s" in err
    first = err.splitlines()[0]
    assert first.startswith("error: runaway agent at t=0.5")


# ---------------------------------------------------------------- validity: what the agents see

def test_the_sonar_operator_passes_an_invalid_beam_on_flagged_and_as_having_seen_no_water():
    # sonar.aop: a lost reading is no evidence of water (the mapper clears nothing for it); the
    # flag goes on to the pilot; a valid beam's reach is kept
    result = run_scenario(short("tank-test4", 2.0), faults=["sonar:90:dropout:1"])
    forward = load("tank-test4").sonar.beams_deg.index(90.0)
    for name in ("mapper", "pilot"):
        data = result.built.system.agents[name].interp.mind.beliefs.value("data")
        assert not data.beam_valid(forward) and data.max_range[forward] == 0.0, name
        assert all(data.beam_valid(i) and data.max_range[i] > 0 for i in range(len(data.ranges)) if i != forward)
    operator = result.built.system.agents["sonar"].interp.mind.beliefs
    assert operator.value("beams.invalid") == 1.0


def test_the_validity_rides_in_the_status_byte_a_ping_is_as_long_as_before():
    from aop.scenario.build import SonarData

    ping = SonarData(0.0, (1.0, 2.0), (True, False), (0.0, 90.0), (50.0, 50.0), 0.0, 5.0, 0.0, 0.0, 0.0)
    flagged = SonarData(0.0, (1.0, 50.0), (True, False), (0.0, 90.0), (50.0, 50.0), 0.0, 5.0, 0.0, 0.0, 0.0,
                        valid=(True, False))
    assert ping.payload_bytes == flagged.payload_bytes
    assert ping.beam_valid(1) and not flagged.beam_valid(1) and flagged.beam_valid(0)
    assert "valid" not in ping.to_trace() and flagged.to_trace()["valid"] == [True, False]
