"""Kernel semantics: rendezvous, ALT/PRI ALT, timers, ties, PAR/join, poison, halt, deadlock."""

import pytest

from aop.runtime import (ChannelMisuse, ChannelPoisoned, DeadlockError, Input, Kernel, ProcessFailed,
                         Skip, StopReason, Timeout, after, alt, delay, halt, join, par, pri_alt)


def test_writer_blocks_until_reader_takes_value():
    k = Kernel()
    ch = k.channel("c")
    log = []

    def writer(out):
        log.append(("w-start", k.now))
        yield out.write("x")
        log.append(("w-done", k.now))

    def reader(inp):
        yield delay(5.0)
        log.append(("r-take", k.now, (yield inp.read())))

    k.spawn(writer(ch), "w")
    k.spawn(reader(ch), "r")
    assert k.run().reason is StopReason.IDLE
    assert log == [("w-start", 0.0), ("r-take", 5.0, "x"), ("w-done", 5.0)]


def test_reader_blocks_until_writer_offers():
    k = Kernel()
    ch = k.channel("c")
    got = []

    def writer(out):
        yield delay(2.5)
        yield out.write(41)

    def reader(inp):
        got.append(((yield inp.read()), k.now))

    k.spawn(reader(ch))
    k.spawn(writer(ch))
    k.run()
    assert got == [(41, 2.5)]


def test_second_reader_on_a_channel_is_misuse():
    k = Kernel()
    ch = k.channel("c")

    def reader(inp):
        yield inp.read()

    k.spawn(reader(ch), "r1")
    k.spawn(reader(ch), "r2")
    with pytest.raises(ProcessFailed) as info:
        k.run()
    assert isinstance(info.value.original, ChannelMisuse)
    assert "'r2'" in str(info.value.original) and "'r1'" in str(info.value.original)


def test_pri_alt_takes_the_first_ready_guard_in_order():
    k = Kernel()
    a, b = k.channel("a"), k.channel("b")
    picks = []

    def writer(out, v):
        while True:
            yield out.write(v)

    def chooser(a, b):
        for _ in range(4):
            yield delay(1.0)          # both writers are offering again by now
            picks.append((yield pri_alt(Input(a), Input(b))))

    k.spawn(writer(a, "A"), daemon=True)
    k.spawn(writer(b, "B"), daemon=True)
    k.spawn(chooser(a, b))
    k.run()
    assert picks == [(0, "A")] * 4


def test_pri_alt_rescans_after_wakeup_so_higher_priority_wins_a_same_instant_tie():
    k = Kernel()
    hi, lo = k.channel("hi"), k.channel("lo")
    picks = []

    def write_at(out, t, v):
        yield after(t)
        yield out.write(v)

    def chooser(hi, lo):
        picks.append((yield pri_alt(Input(hi), Input(lo))))
        picks.append((yield pri_alt(Input(hi), Input(lo))))

    k.spawn(chooser(hi, lo))
    k.spawn(write_at(lo, 1.0, "lo"))   # scheduled first: its event fires first at t=1
    k.spawn(write_at(hi, 1.0, "hi"))
    k.run()
    assert picks == [(0, "hi"), (1, "lo")]


def test_fair_alt_rotates_between_always_ready_guards():
    k = Kernel()
    chans = [k.channel(n) for n in "abc"]
    picks = []

    def writer(out):
        while True:
            yield out.write(out.name)

    def chooser(chans):
        yield delay(1.0)
        for _ in range(6):
            i, v = yield alt(*(Input(c) for c in chans))
            picks.append(v)

    for c in chans:
        k.spawn(writer(c), daemon=True)
    k.spawn(chooser(chans))
    k.run()
    assert picks == ["a", "b", "c", "a", "b", "c"]


def test_alt_preconditions_timer_and_skip_guards():
    k = Kernel()
    a = k.channel("a")
    out = []

    def feeder(a):
        yield delay(3.0)
        yield a.write("late")

    def chooser(a):
        out.append(((yield pri_alt(Input(a, when=False), Skip())), k.now))
        out.append(((yield pri_alt(Input(a), Timeout(1.0))), k.now))            # timer first
        out.append(((yield pri_alt(Input(a), Timeout(10.0), Skip(when=False))), k.now))  # input at 3

    k.spawn(feeder(a))
    k.spawn(chooser(a))
    k.run()
    assert out == [((1, None), 0.0), ((1, None), 1.0), ((0, "late"), 3.0)]


def test_alt_with_no_enabled_guard_is_stop_and_reported_as_deadlock():
    k = Kernel()
    a = k.channel("a")

    def stuck(a):
        yield alt(Input(a, when=False))

    k.spawn(stuck(a), "stuck")
    res = k.run()
    assert res.reason is StopReason.DEADLOCK
    assert res.deadlock.blocked[0].operation == "stop"


def test_timers_fire_in_time_order_and_ties_in_scheduling_order():
    k = Kernel()
    fired = []

    def sleeper(name, t):
        yield after(t)
        fired.append((name, k.now))

    for name, t in [("c", 3.0), ("a", 1.0), ("b1", 2.0), ("b2", 2.0), ("b0", 2.0)]:
        k.spawn(sleeper(name, t), name)
    k.run()
    assert fired == [("a", 1.0), ("b1", 2.0), ("b2", 2.0), ("b0", 2.0), ("c", 3.0)]


def test_after_a_past_time_returns_at_once():
    k = Kernel()
    times = []

    def proc():
        yield delay(2.0)
        yield after(1.0)
        times.append(k.now)

    k.spawn(proc())
    k.run()
    assert times == [2.0]


def test_run_until_stops_there_and_can_continue():
    k = Kernel()
    ticks = []

    def ticker():
        while True:
            yield delay(1.0)
            ticks.append(k.now)

    k.spawn(ticker(), daemon=True)
    res = k.run(until=3.0)
    assert (res.reason, res.time, ticks) == (StopReason.UNTIL, 3.0, [1.0, 2.0, 3.0])
    k.run(until=5.5)
    assert ticks == [1.0, 2.0, 3.0, 4.0, 5.0] and k.now == 5.5


def test_par_runs_children_and_returns_their_results():
    k = Kernel()
    ch = k.channel("c")

    def child(v, d):
        yield delay(d)
        return v * 10

    def parent():
        results = yield par(child(1, 2.0), child(2, 1.0))
        return results, k.now

    p = k.spawn(parent())
    k.run()
    assert p.result == ([10, 20], 2.0)


def test_join_returns_the_process_result():
    k = Kernel()

    def worker():
        yield delay(1.5)
        return "ok"

    def boss():
        w = k.spawn(worker(), "worker")
        return (yield join(w)), k.now

    b = k.spawn(boss())
    k.run()
    assert b.result == ("ok", 1.5)


def test_poison_ends_a_pipeline_cleanly_and_propagates():
    k = Kernel()
    a, b = k.channel("a"), k.channel("b")
    seen = []

    def source(out):
        for i in range(3):
            yield out.write(i)
        out.poison()

    def stage(inp, out):
        while True:
            yield out.write((yield inp.read()) + 100)

    def sink(inp):
        while True:
            seen.append((yield inp.read()))

    procs = [k.spawn(source(a), "source"), k.spawn(stage(a, b), "stage"), k.spawn(sink(b), "sink")]
    res = k.run()
    assert res.reason is StopReason.IDLE
    assert seen == [100, 101, 102]
    assert [p.state for p in procs] == ["done", "poisoned", "poisoned"]
    assert b.poisoned


def test_par_parent_gets_poison_of_a_child():
    k = Kernel()
    c = k.channel("c")
    c.poison()
    caught = []

    def child(c):
        yield c.read()

    def parent():
        try:
            yield par(child(c))
        except ChannelPoisoned as exc:
            caught.append(exc.channel_name)

    k.spawn(parent())
    k.run()
    assert caught == ["c"]


def test_halt_stops_the_run_and_the_process_resumes_next_run():
    k = Kernel()
    log = []

    def proc():
        yield delay(1.0)
        yield halt("checkpoint")
        log.append(k.now)

    k.spawn(proc(), "p")
    res = k.run()
    assert (res.reason, res.stopped_by, res.message, res.time) == (StopReason.STOPPED, "p", "checkpoint", 1.0)
    assert log == []
    assert k.run().reason is StopReason.IDLE and log == [1.0]


def test_failing_process_raises_process_failed_naming_it():
    k = Kernel()

    def bad():
        yield delay(1.0)
        raise ValueError("boom")

    k.spawn(bad(), "bad")
    with pytest.raises(ProcessFailed, match=r"'bad' failed at t=1.0 s: ValueError: boom"):
        k.run()


def test_deadlock_report_names_blocked_processes_and_the_cycle():
    k = Kernel()
    a, b, c = k.channel("a"), k.channel("b"), k.channel("c")

    def p1(a, c):
        yield a.write(1)
        yield c.read()

    def p2(a, b):
        yield b.write(2)
        yield a.read()

    def p3(b, c):
        yield c.write(3)
        yield b.read()

    k.spawn(p1(a, c), "p1")
    k.spawn(p2(a, b), "p2")
    k.spawn(p3(b, c), "p3")
    res = k.run()
    assert res.reason is StopReason.DEADLOCK
    d = res.deadlock
    assert [(x.name, x.operation, x.waits_on) for x in d.blocked] == [
        ("p1", "write", ("a",)), ("p2", "write", ("b",)), ("p3", "write", ("c",))]
    assert d.cycle == (("p1", "write", "a"), ("p2", "write", "b"), ("p3", "write", "c"))
    assert "wait-for cycle: p1 --write 'a'--> p2 --write 'b'--> p3 --write 'c'--> p1" in res.message
    with pytest.raises(DeadlockError) as info:
        res.check()
    assert info.value.deadlock is d


def test_blocked_daemons_alone_are_idle_not_deadlock():
    k = Kernel()
    c = k.channel("c")

    def server(inp):
        while True:
            yield inp.read()

    k.spawn(server(c), daemon=True)
    assert k.run().reason is StopReason.IDLE


def test_yielding_a_non_command_fails_with_a_helpful_message():
    k = Kernel()

    def wrong():
        yield 3

    k.spawn(wrong(), "wrong")
    with pytest.raises(ProcessFailed, match="not a kernel command"):
        k.run()
