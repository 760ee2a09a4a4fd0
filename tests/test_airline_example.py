"""The airline example (examples/airline): a service agent of AGENT0's kind, checked event by event
through the trace and through the mind at given times of the day."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from aop.runtime import Trace

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "airline" / "run_airline.py"
H = 3600.0


def clock(h: int, m: int = 0) -> float:
    return h * H + m * 60.0


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("airline_example_driver", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def day(example):
    """The whole morning's trace and the passes printed."""
    trace = Trace()
    system, passes = example.build(trace=trace)
    system.run(until=example.END_S)
    return system, trace, passes


def _events(trace, kind, action):
    return [e for e in trace.of_kind(kind) if e["agent"] == "airline" and e["action"] == action]


def test_the_boarding_pass_is_a_commitment_due_one_hour_before_departure(day):
    system, trace, passes = day
    (made,) = _events(trace, "commit", ["issue.boarding.pass", "alice", "f100"])
    assert made["due"] == clock(9) and made["t"] == pytest.approx(clock(7, 21), abs=1e-3)
    (done,) = _events(trace, "done", ["issue.boarding.pass", "alice", "f100"])
    assert done["t"] == pytest.approx(clock(9), abs=1e-3) and done["id"] == made["id"]
    assert [(round(t), c, f) for t, c, f in passes] == [(clock(9), "alice", "f100")]
    assert system.agents["alice"].mind.believes(("boarding.pass", "f100"))


def test_an_unrequest_withdraws_the_pending_pass_before_it_is_due(day):
    _, trace, passes = day
    (drop,) = _events(trace, "drop", ["issue.boarding.pass", "bob", "f100"])
    assert drop["why"] == "unrequested by bob" and drop["due"] == clock(9)
    assert drop["t"] < clock(9)
    assert not _events(trace, "done", ["issue.boarding.pass", "bob", "f100"])
    assert all(c != "bob" for _, c, _ in passes)


def test_a_capability_turned_false_drops_the_pending_pass(day):
    system, trace, passes = day
    (drop,) = _events(trace, "drop", ["issue.boarding.pass", "carol", "f200"])
    assert drop["why"] == "no longer capable" and drop["due"] == clock(10)
    assert clock(9, 30) < drop["t"] < clock(9, 32)
    assert system.agents["airline"].mind.belief(("open", "f200")) is False


def test_a_booking_without_a_free_seat_is_refused_and_seats_never_go_below_zero(day):
    system, trace, _ = day
    (refused,) = _events(trace, "refuse", ["book", "carol", "f100"])
    assert refused["why"] == "not capable"
    assert not _events(trace, "commit", ["book", "carol", "f100"])
    seats = [e["value"] for e in trace.of_kind("belief")
             if e["agent"] == "airline" and e["fact"] == ["seats.free", "f100"]]
    assert seats == [2, 1.0, 0.0]
    assert _events(trace, "done", ["book", "carol", "f200"])


def test_a_question_is_a_request_of_an_inform_answered_by_the_airline(day):
    system, trace, _ = day
    (answer,) = _events(trace, "done", ["INFORM", "alice", ["seats.free", "f100"]])
    assert answer["t"] < clock(7, 2)
    record = system.agents["alice"].mind.beliefs.get(("seats.free", "f100"))
    assert record.value == 2 and record.source == "airline"


def test_the_mind_at_given_times_of_the_day(example):
    system, _ = example.build(trace=Trace())
    airline = system.agents["airline"].mind
    system.run(until=clock(7, 25))
    pending = {c.action: c for c in airline.pending()}
    assert set(pending) == {("issue.boarding.pass", "alice", "f100"), ("issue.boarding.pass", "bob", "f100")}
    assert all(c.timed and c.due == clock(9) for c in pending.values())
    assert airline.capable_of(("issue.boarding.pass", "bob", "f100"))
    system.run(until=clock(8, 30))
    assert [c.action for c in airline.pending()] == [("issue.boarding.pass", "alice", "f100"),
                                                      ("issue.boarding.pass", "carol", "f200")]
    system.run(until=clock(9, 45))
    assert airline.pending() == []
    assert not airline.capable_of(("issue.boarding.pass", "carol", "f200"))
    # beliefs about a time (AGENT0's B(t, fact)) and beliefs since a time are different things
    assert airline.belief_about(("departs", "f100"), clock(10)) is True
    assert airline.belief_about(("departs", "f100"), clock(11)) is None
    assert airline.believed_since(("departs", "f100")) == 0.0
    assert clock(9, 30) < airline.believed_since(("open", "f200")) < clock(9, 32)


def test_waiting_agents_sleep_through_the_night(day):
    # the timed commitments wake each agent at its due tick; the idle ticks between are not traced
    system, trace, _ = day
    ticks = [e for e in trace.of_kind("tick") if e["agent"] == "airline"]
    assert len(ticks) < 60
    assert system.agents["airline"].ticks == int(system.kernel.now // 60) + 1


def test_the_same_seed_gives_the_same_trace(example):
    texts = []
    for _ in range(2):
        trace = Trace()
        system, _ = example.build(trace=trace)
        system.run(until=example.END_S)
        texts.append(trace.to_jsonl_bytes())
    assert texts[0] == texts[1]
