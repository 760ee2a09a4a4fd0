"""Partial deadlock (aop.runtime.deadlock): processes blocked on each other for ever while a timer
process keeps the kernel busy; no false positive for daemons, ALT timeouts, busy partners, or any
bundled scenario; `aop run` exits 3 with the cycle on stderr."""

from __future__ import annotations

import pytest

from aop.cli import main
from aop.runtime import HIGH, Deadlock, Input, Kernel, StopReason, Timeout, after, alt, compute, delay, join
from aop.runtime.deadlock import PartialDeadlock, find_partial_deadlock
from aop.scenario import bundled_names, load
from aop.scenario import runner


def ticker(period=0.1):
    """An unrelated world process: always a timer pending, so the kernel never reports a deadlock."""
    while True:
        yield delay(period)


def writer_then_reader(out, inp, start=0.5):
    yield after(start)
    yield out.write(1)
    yield inp.read()


def deadlocked_pair(kernel, start=0.5):
    a, b = kernel.channel("a"), kernel.channel("b")
    kernel.spawn(writer_then_reader(a, b, start), "left")
    kernel.spawn(writer_then_reader(b, a, start), "right")
    return a, b


def test_two_processes_writing_to_each_other_are_found_with_their_cycle():
    kernel = Kernel()
    kernel.spawn(ticker(), "world")
    deadlocked_pair(kernel)
    assert kernel.run(until=0.25).reason is StopReason.UNTIL
    assert find_partial_deadlock(kernel) is None            # not yet blocked
    assert kernel.run(until=1.0).reason is StopReason.UNTIL  # the kernel itself sees nothing
    report = find_partial_deadlock(kernel)
    assert isinstance(report, PartialDeadlock) and isinstance(report, Deadlock)
    assert report.time == 1.0
    assert report.cycle == (("left", "write", "a"), ("right", "write", "b"))
    assert [(b.name, b.operation, b.waits_on, b.daemon) for b in report.blocked] == [
        ("left", "write", ("a",), False), ("right", "write", ("b",), False)]
    text = str(report)
    assert text.splitlines()[0].startswith("partial deadlock at t=1.0 s: 2 process(es) blocked for ever")
    assert "left   (unplaced, low)  blocked in write on channel(s) 'a'" in text
    assert "wait-for cycle: left --write 'a'--> right --write 'b'--> left" in text
    assert "world" not in text
    # read only: asking again changes nothing, and the run goes on as before
    assert find_partial_deadlock(kernel) == report
    assert kernel.run(until=2.0).reason is StopReason.UNTIL


def test_a_third_process_that_will_read_means_no_deadlock():
    kernel = Kernel()
    kernel.spawn(ticker(), "world")
    a, b = deadlocked_pair(kernel)

    def late_reader(ch):
        yield after(3.0)
        yield ch.read()           # takes left's value: left then reads b, so right's write lands
        yield ch.write(0)         # and right's final read of a is answered

    kernel.spawn(late_reader(a), "late")
    for t in (1.0, 2.0, 2.9):
        kernel.run(until=t)
        assert find_partial_deadlock(kernel) is None
    kernel.run(until=4.0)
    assert find_partial_deadlock(kernel) is None
    assert {p.name for p in kernel.live_processes} == {"world"}


def test_a_partner_busy_computing_on_its_cpu_is_not_a_deadlock():
    kernel = Kernel()
    kernel.add_processor("t0")
    kernel.spawn(ticker(), "world")
    a, b = kernel.channel("a"), kernel.channel("b")

    def left(out, inp):
        yield out.write(1)
        yield inp.read()

    def busy(inp, out):
        yield compute(seconds=5.0)              # holds its CPU through several checks
        yield inp.read()
        yield out.write(2)

    kernel.spawn(left(a, b), "left", processor="t0")
    kernel.spawn(busy(a, b), "busy", processor="t0", priority=HIGH)
    for t in (1.0, 2.0, 4.0):
        kernel.run(until=t)
        assert find_partial_deadlock(kernel) is None
    kernel.run(until=6.0)
    assert {p.name for p in kernel.live_processes} == {"world"}


def test_daemons_waiting_for_ever_are_not_a_deadlock():
    kernel = Kernel()
    kernel.spawn(ticker(), "world")
    a, b, nobody = kernel.channel("a"), kernel.channel("b"), kernel.channel("nobody")

    def server(requests, answers):        # idle servers waiting for each other's requests
        while True:
            x = yield requests.read()
            yield answers.write(x)

    def courier(ready, wire):             # waits by offering "ready" (a server that writes first)
        while True:
            yield ready.write(None)
            yield wire.write(None)

    kernel.spawn(server(a, b), "s1", daemon=True)
    kernel.spawn(server(b, a), "s2", daemon=True)
    kernel.spawn(courier(kernel.channel("ready"), kernel.channel("wire")), "courier", daemon=True)
    kernel.spawn(server(nobody, kernel.channel("out")), "lonely", daemon=True)
    d1, d2 = kernel.channel("d1"), kernel.channel("d2")
    kernel.spawn(writer_then_reader(d1, d2), "w1", daemon=True)   # daemons writing to each other
    kernel.spawn(writer_then_reader(d2, d1), "w2", daemon=True)
    kernel.run(until=2.0)
    assert find_partial_deadlock(kernel) is None


def test_an_abcm_system_of_idle_mail_boxes_is_not_a_deadlock():
    from aop.runtime.abcm import INFORM, MessageBus

    kernel = Kernel()
    bus = MessageBus(kernel)
    ports = [bus.agent(name) for name in ("a", "b", "c")]

    def talker(port, other):
        yield from port.send(other, INFORM, "hello")
        yield delay(0.5)
        yield from port.take_all()

    for port, other in zip(ports, ("b", "c", "a")):
        kernel.spawn(talker(port, other), f"{port.name}.control")
    kernel.spawn(ticker(), "world")
    for t in (1.0, 2.0, 3.0):
        kernel.run(until=t)
        assert find_partial_deadlock(kernel) is None


def test_an_alt_with_a_timeout_guard_is_not_blocked_for_ever():
    def make(timeout: bool):
        kernel = Kernel()
        kernel.spawn(ticker(), "world")
        a, b = kernel.channel("a"), kernel.channel("b")

        def alter(inp, out):
            guards = [Input(inp)] + ([Timeout(100.0)] if timeout else [])
            yield alt(*guards)
            yield out.write(0)

        def writer(out, inp):
            yield out.write(1)
            yield inp.read()

        kernel.spawn(alter(b, a), "alter")
        kernel.spawn(writer(a, b), "writer")   # writes a, which alter reads only after b
        kernel.run(until=1.0)
        return find_partial_deadlock(kernel)

    assert make(timeout=True) is None
    report = make(timeout=False)
    assert report is not None
    assert report.cycle == (("alter", "alt", "b"), ("writer", "write", "a"))


def test_a_joiner_waiting_on_a_deadlocked_child_is_listed():
    kernel = Kernel()
    kernel.spawn(ticker(), "world")
    a, b = kernel.channel("a"), kernel.channel("b")
    left = kernel.spawn(writer_then_reader(a, b), "left")
    kernel.spawn(writer_then_reader(b, a), "right")

    def parent():
        yield join(left)

    kernel.spawn(parent(), "parent")
    kernel.run(until=1.0)
    report = find_partial_deadlock(kernel)
    assert report is not None
    assert report.cycle == (("left", "write", "a"), ("right", "write", "b"))
    assert [(b.name, b.operation, b.waits_on) for b in report.blocked][-1] == ("parent", "join", ("left",))


# ------------------------------------------------------------------------------------ in a scenario

def _build_with_a_deadlocked_pair(real_build):
    def build(scenario, trace, faults=()):
        built = real_build(scenario, trace, faults)
        deadlocked_pair(built.kernel, start=1.5)    # a user's processes, beside the world clock
        return built
    return build


def test_a_partial_deadlock_inside_a_run_exits_3_with_its_cycle_and_no_output(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(runner, "build", _build_with_a_deadlocked_pair(runner.build))
    summary, trace = tmp_path / "s.json", tmp_path / "t.jsonl"
    status = main(["run", "tank-test1", "--no-progress", "--duration", "10",
                   "--summary", str(summary), "--trace", str(trace)])
    err = capsys.readouterr().err
    assert status == 3
    assert not summary.exists() and not trace.exists() and list(tmp_path.iterdir()) == []
    assert "error: the simulation deadlocked: partial deadlock at t=2.0 s" in err
    assert "wait-for cycle: left --write 'a'--> right --write 'b'--> left" in err
    assert "Traceback" not in err


def test_run_scenario_raises_simulation_deadlock_carrying_the_report(monkeypatch):
    monkeypatch.setattr(runner, "build", _build_with_a_deadlocked_pair(runner.build))
    with pytest.raises(runner.SimulationDeadlock) as info:
        runner.run_scenario(load("sim-steep-cooperative").with_overrides({"duration_s": 5.0}))
    report = info.value.deadlock
    assert isinstance(report, PartialDeadlock) and report.time == 2.0
    assert [step[0] for step in report.cycle] == ["left", "right"]


@pytest.mark.parametrize("name", bundled_names())
def test_no_bundled_scenario_reports_a_false_partial_deadlock(name, monkeypatch):
    checks = []

    def spy(kernel):
        found = find_partial_deadlock(kernel)
        checks.append(found)
        return found

    import aop.runtime.deadlock as deadlock

    monkeypatch.setattr(deadlock, "find_partial_deadlock", spy)   # what the runner's check calls
    faults = ("kill:mapper@2",) if name == "sim-steep-cooperative" else ()
    runner.run_scenario(load(name).with_overrides({"duration_s": 6.0}), faults=faults)
    assert len(checks) == 6 and checks == [None] * 6
