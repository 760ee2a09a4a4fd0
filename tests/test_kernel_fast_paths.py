"""The kernel's fast paths (the only event of an instant resumed at once, its heap entry replaced by
the next push; shared delay commands) time everything exactly as the general loop does."""

from __future__ import annotations

import pytest

from aop.runtime import (HIGH, Kernel, Network, ProcessFailed, StopReason, Trace, compute, delay, halt,
                         after)


def _system(trace: Trace | None) -> tuple[Kernel, list]:
    """Unplaced tickers, placed processes computing and sleeping, and a routed channel."""
    k = Kernel(Network.from_dict({"processors": {"t0": {}, "t1": {}}, "links": [["t0", "t1"]]}), trace=trace)
    log: list = []
    ch = k.channel("wire", src="t0", dst="t1")

    def ticker(name, period, n):
        for _ in range(n):
            yield delay(period)
            log.append((name, k.now))

    def worker(name, work, pause, n):
        for i in range(n):
            yield compute(instructions=work)
            log.append((name, "burst", k.now))
            yield after(k.now + pause)

    def sender(out):
        for i in range(5):
            yield compute(instructions=300)
            yield out.write(i)
            log.append(("sent", i, k.now))

    def receiver(inp):
        for _ in range(5):
            v = yield inp.read()
            log.append(("got", v, k.now))

    k.spawn(ticker("fast", 0.001, 40), "fast")
    k.spawn(ticker("slow", 0.0037, 12), "slow")
    k.spawn(worker("low", 2000, 0.0005, 20), "low", processor="t0")
    k.spawn(worker("high", 700, 0.0011, 15), "high", processor="t0", priority=HIGH)
    k.spawn(sender(ch), "sender", processor="t0")
    k.spawn(receiver(ch), "receiver", processor="t1")
    return k, log


def test_a_traced_run_and_an_untraced_one_keep_the_same_times():
    # A traced timer goes through the general loop (it is recorded); an untraced one may take the
    # fast path: both runs must see every step at the same virtual time.
    k1, untraced = _system(None)
    k2, traced = _system(Trace())
    assert k1.run().reason is StopReason.IDLE and k2.run().reason is StopReason.IDLE
    assert untraced == traced
    assert k1.now == k2.now and k1.utilisation() == k2.utilisation()


def test_runs_in_slices_keep_the_times_and_leave_no_stale_event():
    whole, log_whole = _system(None)
    whole.run()
    sliced, log_sliced = _system(None)
    t = 0.0
    while True:
        t += 0.0013
        result = sliced.run(until=t)
        # between runs the heap holds only live events: every timer in it is still to fire
        assert all(entry[0] > sliced.now for entry in sliced._heap)
        if result.reason is StopReason.IDLE:
            break
    assert log_sliced == log_whole


def test_a_periodic_process_alone_keeps_one_heap_entry():
    k = Kernel()
    seen = []

    def ticker():
        for _ in range(1000):
            yield delay(0.5)
            seen.append(k.now)

    k.spawn(ticker(), "t")
    k.run(until=100.0)
    assert seen[-1] == 100.0 and len(seen) == 200
    assert len(k._heap) == 1 and k._heap[0][0] == 100.5


def test_a_failure_or_a_halt_right_after_a_fast_resumption_leaves_the_heap_clean():
    k = Kernel()

    def stops():
        yield delay(1.0)
        yield halt("pause")
        yield delay(1.0)
        raise ValueError("boom")

    k.spawn(stops(), "s")
    result = k.run()
    assert result.reason is StopReason.STOPPED and k.now == 1.0 and k._heap == []
    with pytest.raises(ProcessFailed):
        k.run()
    assert k.now == 2.0 and k._heap == []


def test_delay_commands_of_equal_durations_are_shared_and_stay_correct():
    from aop.runtime.channels import Delay
    assert delay(0.25) is delay(0.25) and isinstance(delay(0.25), Delay)
    assert delay(0.25).seconds == 0.25 and delay(1).seconds == 1
