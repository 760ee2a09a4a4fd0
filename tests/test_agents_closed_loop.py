"""The AUV agents in the closed loop: the pilot's maneuver states follow Fig. 7, the tf1 pilot never
leaves terrain following, the mapper answers the pilot in time, the sonar operator relays the pings."""

from __future__ import annotations

import pytest

from aop.agents.automaton import FIG7, TERRAIN_FOLLOWING
from aop.agents.pilot import STATE_OF
from aop.plants.grid import OCCUPIED
from aop.scenario import load
from aop.scenario.runner import run_scenario


@pytest.fixture(scope="module")
def survey_run():
    """tank-test8: a survey from 13 m, so every maneuver state is visited within 110 s."""
    return run_scenario(load("tank-test8").with_overrides({"duration_s": 110.0}), keep_trace=True)


def kinds(result, kind):
    return [e for e in result.trace.events if e["kind"] == kind]


def test_every_state_change_is_a_fig7_transition(survey_run):
    changes = kinds(survey_run, "state")
    assert len(changes) >= 4
    visited = {e["state"] for e in changes}
    assert visited >= {"q1", "q2", "q3", "q0"}
    for e in changes:
        assert FIG7.step(e["previous"], e["symbol"]) == e["state"] or e["state"] == TERRAIN_FOLLOWING


def test_the_maneuver_run_is_the_one_of_the_believed_state(survey_run):
    samples = kinds(survey_run, "pilot")
    assert len(samples) == pytest.approx(110 / 0.4, abs=2)
    for e in samples:
        assert STATE_OF[e["maneuver"]] == e["state"]


def test_state_log_matches_the_trace_and_the_summary(survey_run):
    log = survey_run.states
    changes = kinds(survey_run, "state")
    assert [s for _, s in log[1:]] == [e["state"] for e in changes]
    assert set(survey_run.summary["state_time_s"]) == {s for _, s in log}


def test_the_mapper_answers_the_pilots_now_requests_within_the_timeout(survey_run):
    requests = [e for e in kinds(survey_run, "send")
                if e["msg"]["from"] == "pilot" and e["msg"]["performative"] == "REQUEST"]
    replies = [e for e in kinds(survey_run, "send") if e["msg"]["from"] == "mapper" and e["msg"]["reply_to"]]
    assert requests and len(replies) == len(requests)
    assert all(r["msg"]["mode"] == "now" for r in requests)
    timeouts = [e for e in kinds(survey_run, "belief") if e["agent"] == "pilot"
                and e["fact"] == ["timeout", "check.reference.coordinates"] and e["value"] is True]
    assert timeouts == []


def test_the_mapper_builds_its_map_from_every_relayed_ping(survey_run):
    grid = survey_run.built.environments["mapper"].grid
    assert (grid.states() == OCCUPIED).sum() > 100
    relayed = [e for e in kinds(survey_run, "send") if e["msg"]["from"] == "sonar" and e["msg"]["to"] == "mapper"]
    assert survey_run.built.environments["mapper"].updates == len(relayed)


def test_the_sonar_operator_relays_the_newest_ping_to_pilot_and_mapper(survey_run):
    sends = [e for e in kinds(survey_run, "send") if e["msg"]["from"] == "sonar"]
    to_pilot = [e for e in sends if e["msg"]["to"] == "pilot"]
    assert len(to_pilot) == pytest.approx(110 / 0.4, abs=2)
    for e in to_pilot[:20]:
        ping_time = e["msg"]["content"][1]["time"]
        assert 0 <= e["t"] - ping_time < 0.1 + 1e-9


@pytest.mark.parametrize("name", ["tank-test1", "sim-steep-pursuit"])
def test_terrain_following_pilots_never_leave_q0_nor_ask_the_mapper(name):
    result = run_scenario(load(name).with_overrides({"duration_s": 30.0}), keep_trace=True)
    assert result.states == [(0.0, TERRAIN_FOLLOWING)]
    assert not [e for e in kinds(result, "send") if e["msg"]["from"] == "pilot"]
    assert result.summary["state_time_s"] == {"q0": pytest.approx(30.0)}
