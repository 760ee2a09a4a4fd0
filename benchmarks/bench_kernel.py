"""Kernel benchmarks: commstime against SimPy and PyCSP (greenlets), timers against SimPy, tracing cost.

commstime is the classic occam network: prefix → delta → (consumer, successor → prefix), with a
SEQ delta (it outputs to the consumer, then to the successor, as in the classic occam version).
Each loop is 4 communications; we report communications per CPU second. The SimPy anchor is
a ping-pong between two processes over two simpy Stores, counting one communication per item that
passes (a put matched by a get), the closest SimPy has to a rendezvous.
"""

from __future__ import annotations

from common import best_time, row

from aop.runtime import Kernel, Trace, delay


# ----- ours -----------------------------------------------------------------------------------------

def _prefix(inp, out):
    yield out.write(0)
    while True:
        yield out.write((yield inp.read()))


def _delta_seq(inp, out_consumer, out_successor):
    while True:
        v = yield inp.read()
        yield out_consumer.write(v)
        yield out_successor.write(v)


def _successor(inp, out):
    while True:
        yield out.write((yield inp.read()) + 1)


def _consumer(inp, loops):
    for _ in range(loops):
        yield inp.read()


def commstime_ours(loops: int, traced: bool = False) -> None:
    k = Kernel(trace=Trace() if traced else None)
    a, b, c, d = (k.channel(n) for n in "abcd")
    k.spawn(_prefix(d, a), "prefix", daemon=True)
    k.spawn(_delta_seq(a, b, c), "delta", daemon=True)
    k.spawn(_successor(c, d), "successor", daemon=True)
    k.spawn(_consumer(b, loops), "consumer")
    k.run()


def timers_ours(processes: int, ticks: int) -> None:
    k = Kernel()

    def ticker(period):
        for _ in range(ticks):
            yield delay(period)

    for i in range(processes):
        k.spawn(ticker(1.0 + 0.001 * i))
    k.run()


# ----- SimPy ----------------------------------------------------------------------------------------

def pingpong_simpy(comms: int) -> None:
    import simpy

    env = simpy.Environment()
    there, back = simpy.Store(env), simpy.Store(env)

    def ping():
        for i in range(comms // 2):
            yield there.put(i)
            yield back.get()

    def pong():
        for _ in range(comms // 2):
            v = yield there.get()
            yield back.put(v)

    env.process(ping())
    env.process(pong())
    env.run()


def timers_simpy(processes: int, ticks: int) -> None:
    import simpy

    env = simpy.Environment()

    def ticker(period):
        for _ in range(ticks):
            yield env.timeout(period)

    for i in range(processes):
        env.process(ticker(1.0 + 0.001 * i))
    env.run()


# ----- PyCSP greenlets ------------------------------------------------------------------------------

def commstime_pycsp(loops: int) -> None:
    import pycsp.greenlets as csp

    @csp.process
    def prefix(cin, cout):
        cout(0)
        while True:
            cout(cin())

    @csp.process
    def delta(cin, cout_consumer, cout_successor):
        while True:
            v = cin()
            cout_consumer(v)
            cout_successor(v)

    @csp.process
    def successor(cin, cout):
        while True:
            cout(cin() + 1)

    @csp.process
    def consumer(cin):
        for _ in range(loops):
            cin()
        csp.poison(cin)

    a, b, c, d = (csp.Channel(n) for n in "abcd")
    csp.Parallel(prefix(+d, -a), delta(+a, -b, -c), successor(+c, -d), consumer(+b))


# ----- rows -----------------------------------------------------------------------------------------

def benchmarks(quick: bool) -> list[dict]:
    loops = 20_000 if quick else 100_000
    repeat = 3 if quick else 5
    comms = 4 * loops
    ours = comms / best_time(lambda: commstime_ours(loops), repeat)
    traced = comms / best_time(lambda: commstime_ours(loops, traced=True), 1 if quick else 3)
    simpy_rate = comms / best_time(lambda: pingpong_simpy(comms), repeat)
    rows = [row("kernel.commstime", ours, "comms/s", "simpy Store ping-pong", simpy_rate)]
    try:
        pycsp_loops = loops // 2
        pycsp_rate = 4 * pycsp_loops / best_time(lambda: commstime_pycsp(pycsp_loops), repeat)
        rows.append(row("kernel.commstime_vs_pycsp", ours, "comms/s", "pycsp.greenlets commstime", pycsp_rate))
    except Exception as exc:   # report why, in the row itself, rather than hide the anchor
        rows.append(row("kernel.commstime_vs_pycsp", ours,
                        f"comms/s (pycsp failed: {type(exc).__name__}: {exc})"))
    procs, ticks = (100, 200) if quick else (200, 500)
    events = procs * ticks
    ours_t = events / best_time(lambda: timers_ours(procs, ticks), repeat)
    simpy_t = events / best_time(lambda: timers_simpy(procs, ticks), repeat)
    rows.append(row("kernel.timers", ours_t, "timer events/s", "simpy timeouts", simpy_t))
    rows.append(row("kernel.commstime_traced", traced, "comms/s", "ours untraced", ours))
    return rows
