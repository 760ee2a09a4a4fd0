"""Mutual waits (aop.runtime.deadlock.NowWaits): agents each waiting in a now-type send for the next
one's reply are reported the instant the cycle closes, whatever the timeout — traced, the kernel
halted, `aop run` exit 3 with the cycle on stderr and no output file — and a chain that can still be
answered is not."""

from __future__ import annotations

import pytest

from aop.cli import main
from aop.runtime import Kernel, Network, StopReason, Trace, delay
from aop.runtime.abcm import INFORM, REQUEST, TIMEOUT, MessageBus
from aop.runtime.deadlock import MutualWait

ASKER = """agent {name} period 0.1 s
beliefs:
    B(x, 1)
commitments:
    OBL({name}, ask at {at})
rules:
    COMMIT(REQUEST(?c, INFORM(?c, x)), true, (?c, INFORM(?c, x)))
macro ask:
    DO REQUEST({other}, INFORM({name}, x)) now timeout {timeout} s
"""

ANSWERER = """agent {name} period 0.1 s
beliefs:
    B(x, 2)
rules:
    COMMIT(REQUEST(?c, INFORM(?c, x)), true, (?c, INFORM(?c, x)))
"""


def _program(tmp_path, text: str):
    path = tmp_path / "agents.aop"
    path.write_text(text, encoding="utf-8")
    return path


def _run(tmp_path, path, capsys, duration="20"):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    status = main(["run", str(path), "--duration", duration, "--trace", str(trace),
                   "--summary", str(summary), "--no-progress"])
    return status, capsys.readouterr(), trace, summary


@pytest.mark.parametrize("timeout", ["0.2", "100", "3600"])
def test_two_agents_asking_each_other_are_a_mutual_wait_whatever_the_timeout(tmp_path, capsys, timeout):
    path = _program(tmp_path, ASKER.format(name="a", other="b", at=0.5, timeout=timeout)
                    + ASKER.format(name="b", other="a", at=0.5, timeout=timeout))
    status, out, trace, summary = _run(tmp_path, path, capsys)
    assert status == 3, out.err
    lines = out.err.splitlines()
    assert lines[0].startswith("error: the simulation deadlocked: mutual wait at t=0.5")
    assert "2 agent(s) each waiting in a now-type send" in lines[0]
    assert any("waits for a's reply to b:1" in line for line in lines)
    assert any("waits for b's reply to a:1" in line for line in lines)
    assert "wait-for cycle: b --now 'b:1'--> a --now 'a:1'--> b" in out.err
    assert not trace.exists() and not summary.exists()


def test_a_cycle_of_three_is_found(tmp_path, capsys):
    # all three ask in the same tick (an agent asked before its own wait answers at its next tick)
    path = _program(tmp_path, ASKER.format(name="a", other="b", at=0.5, timeout=10)
                    + ASKER.format(name="b", other="c", at=0.5, timeout=10)
                    + ASKER.format(name="c", other="a", at=0.5, timeout=10))
    status, out, _, _ = _run(tmp_path, path, capsys)
    assert status == 3, out.err
    assert "mutual wait at t=0.5" in out.err and "3 agent(s)" in out.err
    assert "wait-for cycle: c --now 'c:1'--> a --now 'a:1'--> b --now 'b:1'--> c" in out.err


def test_a_chain_ending_at_an_agent_that_answers_is_no_mutual_wait(tmp_path, capsys):
    # a waits on b, b on c; c is free and answers b, so b answers a: both waits end with replies
    path = _program(tmp_path, ASKER.format(name="a", other="b", at=0.5, timeout=10)
                    + ASKER.format(name="b", other="c", at=0.5, timeout=10)
                    + ANSWERER.format(name="c"))
    status, out, trace, summary = _run(tmp_path, path, capsys)
    assert status == 0, out.err
    text = trace.read_text(encoding="utf-8")
    assert '"kind":"mutual_wait"' not in text
    assert '["timeout","INFORM"],"kind":"belief","seq"' in text          # b's reply came late to a
    assert text.count('"reply_to":"b:1"') == 1 and text.count('"reply_to":"a:1"') == 1


def _two_ports():
    net = Network.from_dict({"processors": {"t0": {}, "t1": {}}, "links": [["t0", "t1"]],
                             "placement": {"a": "t0", "b": "t1"}})
    trace = Trace(keep=True)
    kernel = Kernel(net, trace=trace)
    bus = MessageBus(kernel)
    return kernel, bus, bus.agent("a"), bus.agent("b"), trace


def test_the_kernel_halts_at_the_instant_the_cycle_closes_and_the_event_is_traced():
    kernel, bus, a, b, trace = _two_ports()
    answers = []

    def asker(port, other, start, timeout):
        yield delay(start)
        answers.append((port.name, (yield from port.ask(other, REQUEST, "x", timeout))))

    kernel.spawn(asker(a, "b", 1.0, 50.0), "a.control", processor="t0")
    kernel.spawn(asker(b, "a", 2.5, 50.0), "b.control", processor="t1")
    result = kernel.run(until=100.0)
    assert result.reason is StopReason.STOPPED and result.stopped_by == "b.control"
    assert 2.5 <= kernel.now < 2.6
    report = bus.now_waits.found
    assert isinstance(report, MutualWait) and report.time == kernel.now
    assert [(w[0], w[1], w[2]) for w in report.waits] == [("b", "a", "b:1"), ("a", "b", "a:1")]
    assert report.waits[1][3] == pytest.approx(51.0, abs=1e-3)        # a's wait times out at 51 s
    assert [(blocked.name, blocked.processor, blocked.operation) for blocked in report.blocked] == [
        ("b", "t1", "now-wait"), ("a", "t0", "now-wait")]       # the agents (their ports)
    events = [e for e in trace.events if e["kind"] == "mutual_wait"]
    assert len(events) == 1 and events[0]["agents"] == ["b", "a"] and events[0]["msgs"] == ["b:1", "a:1"]
    # run again: the waits go on to their timeouts, as the program asked
    assert kernel.run(until=100.0).reason is not StopReason.STOPPED
    assert sorted(answers) == [("a", TIMEOUT), ("b", TIMEOUT)]


def test_an_answer_already_sent_breaks_the_cycle():
    # b answers a's request and then asks a: while b's answer is on the link both wait on each
    # other, but a's wait will end with that answer and a then answers b
    kernel, bus, a, b, trace = _two_ports()
    log = []

    def a_control():
        reply = yield from a.ask("b", REQUEST, "first", 10.0)
        log.append(("a got", reply.content))
        while True:
            for msg in (yield from a.take_all()):
                if msg.performative == REQUEST:
                    yield from a.reply(msg, INFORM, "second done")
            yield delay(1e-3)

    def b_control():
        yield delay(0.5)
        (request,) = yield from b.take_all()
        yield from b.reply(request, INFORM, "first done")
        reply = yield from b.ask("a", REQUEST, "second", 10.0)
        log.append(("b got", reply.content))

    kernel.spawn(a_control(), "a.control", processor="t0", daemon=True)
    kernel.spawn(b_control(), "b.control", processor="t1")
    result = kernel.run(until=20.0)
    assert result.reason is StopReason.UNTIL, result      # a daemon polling: never idle
    assert bus.now_waits.found is None
    assert log == [("a got", "first done"), ("b got", "second done")]
    assert not [e for e in trace.events if e["kind"] == "mutual_wait"]


def test_an_agent_asking_itself_waits_on_itself():
    kernel, bus, a, b, _ = _two_ports()

    def selfish():
        yield from a.ask("a", REQUEST, "x", 5.0)

    kernel.spawn(selfish(), "a.control", processor="t0")
    assert kernel.run(until=10.0).reason is StopReason.STOPPED
    assert [w[:2] for w in bus.now_waits.found.waits] == [("a", "a")]


def test_aop_verify_reports_a_mutual_wait_as_a_deadlock(tmp_path, capsys):
    path = _program(tmp_path, ASKER.format(name="a", other="b", at=0.5, timeout="100")
                    + ASKER.format(name="b", other="a", at=0.5, timeout="100"))
    status = main(["verify", str(path), "--until", "2", "--no-progress"])
    out = capsys.readouterr()
    assert status == 1, out.err
    assert "mutual wait" in out.out + out.err and "Traceback" not in out.err
