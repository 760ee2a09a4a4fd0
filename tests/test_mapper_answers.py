"""The mapper's answers in a running system (agents/mapper.aop): a reference the map no longer
supports is moved onto the obstacle under it, and an empty window is not "no free space"."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aop.scenario import load
from aop.scenario.runner import run_scenario


MAPPER = Path(__file__).resolve().parents[1] / "agents" / "mapper.aop"


@pytest.fixture(scope="module")
def tank7_events(tmp_path_factory):
    """Tank test 7 at seed 1 (the steered beam's survey over the highest hill), 40 s, with the
    mapper's program set to move a point the map no longer supports."""
    folder = tmp_path_factory.mktemp("t7")
    text = MAPPER.read_text(encoding="utf-8")
    assert "B(unsupported.point, keep)" in text
    program = folder / "mapper.aop"
    program.write_text(text.replace("B(unsupported.point, keep)", "B(unsupported.point, move)"), encoding="utf-8")
    path = folder / "t.jsonl"
    scenario = load("tank-test7").with_overrides({"seed": 1, "duration_s": 40.0,
                                                  "agents.mapper.program": str(program)})
    run_scenario(scenario, trace_path=path)
    return [json.loads(line) for line in path.read_text().splitlines()]


def _mapper_beliefs_before(events, index):
    """The mapper's latest belief of each fact before event `index`."""
    out = {}
    for e in events[:index]:
        if e["kind"] == "belief" and e["agent"] == "mapper" and isinstance(e["fact"], str):
            out[e["fact"]] = e["value"]
    return out


def test_a_cleared_reference_is_searched_again_downward_and_moves_onto_the_top(tank7_events):
    events = tank7_events
    unders = [i for i, e in enumerate(events) if e["kind"] == "action" and e.get("action") == "search.under"]
    assert unders, "the survey over the hill clears a reference point at least once"
    for i in unders:
        held = _mapper_beliefs_before(events, i)
        # the program's condition: the point's window held no obstacle near it
        assert held["window.obstacle"] == "none"
        x, z, _ = events[i]["args"]
        answer = next(e["value"] for e in events[i:] if e["kind"] == "belief" and e["agent"] == "mapper"
                      and e["fact"] == "highest.obstacle")
        if answer["found"]:
            assert answer["z"] >= z - 1e-9                   # moved down (deeper), never up
    searches = [i for i, e in enumerate(events) if e["kind"] == "action" and e.get("action") == "search.window"]
    assert len(searches) > len(unders)                     # a supported point is not searched again
    answered = [e for e in events if e["kind"] == "send" and e["msg"]["from"] == "mapper"
                and e["msg"]["content"][0] == "highest.obstacle"]
    assert len(answered) == len(searches)                  # one answer a query, moved or not


def test_an_empty_window_is_reported_unknown_not_occupied(tank7_events):
    spaces, empty = {}, []
    for e in tank7_events:
        if e["kind"] == "belief" and e["agent"] == "mapper" and e["fact"] in ("window.obstacle", "window.space"):
            spaces[e["fact"]] = e["value"]
            if e["fact"] == "window.space" and spaces.get("window.obstacle") == "none":
                empty.append(e["value"])
    assert empty and set(empty) <= {"unknown", "free"}


@pytest.fixture(scope="module")
def tank7_seed6_events(tmp_path_factory):
    """Tank test 7 at seed 6, 40 s, the shipped programs: after the survey's free-space report the
    beam, turning back, puts an arc over the top, and the mapper's answer moves to it."""
    path = tmp_path_factory.mktemp("t7s6") / "t.jsonl"
    run_scenario(load("tank-test7").with_overrides({"seed": 6, "duration_s": 40.0}), trace_path=path)
    return [json.loads(line) for line in path.read_text().splitlines()]


def _forward_beam_deg(events, after: float, before: float) -> list[float]:
    """The steered beam's angle (deg) of each ping the mapper folded in between the two times."""
    return [e["value"]["mount_deg"][1] for e in events if e["kind"] == "belief" and e["agent"] == "mapper"
            and e["fact"] == "data" and after < e["t"] < before]


def test_attention_steers_the_beam_while_the_map_reports_no_free_space_over_its_obstacle(tank7_seed6_events):
    """pilot.aop's beam rule in attention: `B(current.maneuver, careful.terrain.following) and not
    B(mapper.free, true) and B(mapper.point) → B(beam.over.reference)`; at seed 6 it holds once the
    survey has ended, and the beam, turned back toward 90 degrees, looks over the reference again."""
    events = tank7_seed6_events
    state, steered = None, []
    for e in events:
        if e["kind"] == "pilot":
            state = e["state"]
        elif (e["kind"] == "belief" and e["agent"] == "pilot" and e["fact"] == "beam.over.reference"
              and state == "q2"):
            steered.append(e["t"])
    assert steered, "in attention the rule holds at least once"
    first = steered[0]
    assert any(e["kind"] == "pilot" and e["t"] < first and e["state"] == "q1" for e in events)
    # the beam looks over the reference again ...
    assert max(_forward_beam_deg(events, first, first + 2.0)) > 95.0
    # ... until the rule no longer holds (free space reported); then the beam returns to 90 degrees
    released = next(e["t"] for e in events if e["kind"] == "forget" and e["agent"] == "pilot"
                    and e["fact"] == "beam.over.reference" and e["t"] > first)
    assert released - first < 5.0
    later = _forward_beam_deg(events, released + 3.0, 40.0)
    assert later and max(abs(a - 90.0) for a in later) < 1.0

