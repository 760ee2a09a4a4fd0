"""The pilot's sonar health (issue 18 finding 9b): `check.sonar` believes `B(sonar, stale)` when the
pings stop, a beam freezes or gives no valid reading, or the downward beam loses its echo, and pilot.aop's
`B(sonar, stale) → CAN(emerge)` makes keep.maneuvering emerge; fresh data resume the guidance."""

from __future__ import annotations

import pytest

from aop.agents.pilot import DEFAULT_STALE_S
from aop.scenario import load
from aop.scenario.runner import run_scenario


def run(name, duration, faults=(), **overrides):
    scenario = load(name).with_overrides({"duration_s": duration, **overrides})
    return run_scenario(scenario, faults=list(faults), keep_trace=True)


def sonar_beliefs(result):
    return [(e["t"], e["value"]) for e in result.trace.events
            if e["kind"] == "belief" and e.get("agent") == "pilot" and e.get("fact") == "sonar"]


def maneuvers_after(result, t):
    return {e["maneuver"] for e in result.trace.events if e["kind"] == "pilot" and e["t"] > t}


@pytest.mark.parametrize("name", ["sim-steep-cooperative", "tank-test4"])
def test_fresh_data_are_never_stale_not_even_a_second_late(name):
    for faults in ((), ("delay:sonar->pilot:1",)):
        result = run(name, 20.0, faults)
        assert sonar_beliefs(result) == [(0.0, "fresh")], faults
        assert "emerge" not in maneuvers_after(result, 0.0)


def test_a_dead_sonar_operator_makes_the_pilot_emerge_and_its_held_command_keeps_the_watchdog_quiet():
    result = run("tank-test4", 25.0, ["kill:sonar@5"])
    (t_stale, value), = sonar_beliefs(result)[1:]
    assert value == "stale" and 5.0 + DEFAULT_STALE_S < t_stale <= 5.0 + DEFAULT_STALE_S + 0.8
    assert result.built.pilot.stale_log[0][1] == "no new ping"
    assert maneuvers_after(result, t_stale) == {"emerge"}
    # between the last ping and the emerge the pilot repeated its held command every tick
    assert not [e for e in result.trace.events if e["kind"] == "watchdog"]
    z, t = result.trajectory["z"], result.trajectory["t"]
    assert z[-1] < z[t.searchsorted(t_stale)] - 2.0          # backed away from the bed (towards z = 0)


@pytest.mark.parametrize("spec, reason, by", [
    ("sonar:0:stuck@2", "beam 0 stuck", 2.0 + DEFAULT_STALE_S + 0.9),
    ("sonar:0:dropout:1", "beam 0 invalid", DEFAULT_STALE_S + 0.9),
    ("sonar:0:miss:1", "beam 0 missing echoes", DEFAULT_STALE_S + 0.9)])
def test_a_frozen_or_silent_downward_beam_makes_the_vehicle_emerge(spec, reason, by):
    result = run("sim-steep-cooperative", 14.0, [spec])
    pilot = result.built.pilot
    t_stale, why = pilot.stale_log[0]
    assert why == reason and t_stale <= by
    assert maneuvers_after(result, t_stale + 0.01) == {"emerge"}
    assert result.trajectory["z"][-1] < result.trajectory["z"][0] - 1.0       # climbing


def test_stale_s_is_read_from_the_scenario():
    result = run("tank-test4", 8.0, ["kill:sonar@2"], **{"agents.pilot.stale_s": 2.0})
    pilot = result.built.pilot
    assert pilot.stale_s == 2.0
    assert 4.0 < pilot.stale_log[0][0] <= 4.8


def test_the_pilot_resumes_when_the_data_come_back():
    # nine pings in ten lost on their way: gaps longer than stale_s come and go
    result = run("sim-steep-cooperative", 60.0, ["drop:plant->sonar:0.9"])
    values = [v for _, v in sonar_beliefs(result)]
    assert "stale" in values and values.count("fresh") >= 2          # the initial belief and a recovery
    assert {"emerge", "follow.terrain"} <= maneuvers_after(result, 0.0)


def test_stale_s_zero_turns_the_check_off():
    result = run("tank-test4", 8.0, ["sonar:0:dropout:1"], **{"agents.pilot.stale_s": 0.0})
    assert sonar_beliefs(result) == [(0.0, "fresh")] and not result.built.pilot.stale_log


def test_a_forward_beam_that_drops_out_makes_the_pilot_emerge_after_stale_s():
    # its readings flagged invalid from the first ping: lost data, not open water ahead
    result = run("tank-test1", 8.0, ["sonar:90:dropout:1"])
    (t_stale, why), = result.built.pilot.stale_log
    assert why == "beam 90 invalid" and DEFAULT_STALE_S < t_stale <= DEFAULT_STALE_S + 0.9
    assert maneuvers_after(result, t_stale + 0.01) == {"emerge"}
    assert "emerge" not in maneuvers_after(result, 0.0) - maneuvers_after(result, t_stale - 0.01)


def test_an_intermittent_dropout_is_bridged_with_the_beams_last_valid_reading():
    # half the forward readings lost: the laws see the last valid one in their place (never a lost
    # reading taken for "no echo"), and the data are never believed lost
    result = run("sim-steep-cooperative", 90.0, ["sonar:90:dropout:0.5"])
    pilot = result.built.pilot
    assert sonar_beliefs(result) == [(0.0, "fresh")] and "emerge" not in maneuvers_after(result, 0.0)
    pings = [e["msg"]["content"][1] for e in result.trace.events if e["kind"] == "send"
             and e["msg"]["from"] == "plant" and e["msg"]["content"][0] == "ping"]
    lost = [d for d in pings if "valid" in d and not d["valid"][3]]
    assert 0.4 * len(pings) < len(lost) < 0.6 * len(pings)
    forward = pilot.laws.layout.forward
    percepts = [entry["percept"] for entry in pilot.samples_log]
    seen = [(float(p.ranges[forward]), bool(p.echo[forward])) for p in percepts]
    valid_seen = {(d["time"], d["ranges"][3], d["echo"][3]) for d in pings if d.get("valid", [True] * 4)[3]}
    assert any(echo for _, echo in seen)            # the cliff ahead is seen through the gaps
    valid_ranges = {(r, e) for _, r, e in valid_seen}
    assert all((round(r, 6), e) in valid_ranges for r, e in seen)
