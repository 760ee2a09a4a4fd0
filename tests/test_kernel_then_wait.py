"""compute_then_after: the same virtual timing as compute followed by after, in one command."""

from __future__ import annotations

import pytest

from aop.runtime import HIGH, Kernel, after, compute, compute_then_after, delay


def _periodic(kernel, combined: bool, log: list, instructions: float, period: float, ticks: int):
    for k in range(ticks):
        log.append(("tick", k, kernel.now))
        next_t = (k + 1) * period
        if combined:
            ended = yield compute_then_after(next_t, instructions=instructions)
        else:
            yield compute(instructions=instructions)
            ended = kernel.now
            yield after(next_t)
        log.append(("ended", k, ended))


def _interrupter(log: list):
    for _ in range(3):
        yield delay(0.00037)
        yield compute(instructions=500)        # 50 us of high-priority work preempting the burst
        log.append(("high", None, None))


@pytest.mark.parametrize("instructions", [2_000, 20_000])   # 0.2 ms (on time) and 2 ms (late) per 1 ms
def test_timing_equals_compute_then_after_including_preemption(instructions):
    runs = []
    for combined in (False, True):
        kernel = Kernel()
        kernel.add_processor("t0")
        log: list = []
        kernel.spawn(_periodic(kernel, combined, log, instructions, 1e-3, 4), "p", processor="t0")
        kernel.spawn(_interrupter(log), "hi", processor="t0", priority=HIGH)
        kernel.run()
        runs.append((log, kernel.now, kernel.utilisation()["t0"]))
    (plain_log, plain_end, plain_util), (comb_log, comb_end, comb_util) = runs
    ticks = lambda log: [(k, pytest.approx(t, abs=1e-12)) for kind, k, t in log if kind == "tick"]
    assert ticks(comb_log) == ticks(plain_log)
    assert [e for e in comb_log if e[0] == "ended"] == [e for e in plain_log if e[0] == "ended"]
    assert comb_end == pytest.approx(plain_end, abs=1e-12)
    assert comb_util == pytest.approx(plain_util, rel=1e-9)


def test_result_is_the_end_of_the_burst_and_a_late_burst_does_not_wait():
    kernel = Kernel()
    kernel.add_processor("t0")
    seen = []

    def proc():
        seen.append((yield compute_then_after(0.01, instructions=1000)))   # ends at 101 us: waits
        seen.append(kernel.now)
        seen.append((yield compute_then_after(0.0, instructions=1000)))    # late: goes on at once
        seen.append(kernel.now)

    kernel.spawn(proc(), "p", processor="t0")
    kernel.run()
    assert seen[0] == pytest.approx(101e-6)
    assert seen[1] == pytest.approx(0.01 + 1e-6)          # woken at t, after its switch
    assert seen[2] == pytest.approx(seen[1] + 100e-6)
    assert seen[3] == seen[2]                              # kept the CPU: no switch


def test_unplaced_process_wakes_at_the_later_time():
    kernel = Kernel()
    seen = []

    def proc():
        seen.append((yield compute_then_after(0.5, instructions=1000)))
        seen.append(kernel.now)

    kernel.spawn(proc(), "world")
    kernel.run()
    assert seen == [pytest.approx(1e-4), 0.5]


def test_negative_amounts_are_rejected():
    with pytest.raises(ValueError):
        compute_then_after(1.0, instructions=-1)
