"""The cost model of one guidance sample of the closed loop (docs/performance.md, its first table).

    python benchmarks/cost_model.py [--duration S] [--repeat N] [--markdown]

One run of sim-steep-cooperative is instrumented: each part of the loop is timed by a wrapper around
its entry point (thread CPU time, so the other jobs of a loaded machine do not count), and the rest
of the run is the kernel, the ABCM/1 mail boxes and the agents' interpreters with their primitive
actions. Messages in transit (the pair queues, the link bookings, the landing in the inbox) are
timed as their own part, wherever they run (in a sender's step or a kernel call). Each part is divided by the number of guidance samples (the pilot's 0.4 s period).

The floor of each part is measured in the same script on the same inputs, replayed:
- trace: the C JSON encoder on events already converted to JSON types, plus SHA-256 of the lines;
- sonar: the same ray cast given only the segments within range (no candidate search);
- grid: the bare numpy writes of the same marked cells (what the template path reduces it to);
- navigation: the same predict / update equations in plain numpy with a solve instead of an inverse;
- kernel: bare generator resumptions through a deque, one per process resumption of the run;
- plant and interpreter: their measured cost (not redesigned here; the plant is the same code the
  plain-Python reference loop runs).
The limit of the design is the sample period over the sum of the floors. The same script splits
the token ring's time per message, and the counting benchmark's per agent tick into the kernel
alone (bare processes on the same timeline) and the interpreter. The timed wrappers cost a
few hundred ns per call; the untimed run beside them gives the real-time factor without them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from aop.plants import grid as grid_mod                     # noqa: E402
from aop.plants.geometry import cast_rays_indexed           # noqa: E402
from aop.runtime import abcm as abcm_mod                    # noqa: E402
from aop.runtime import kernel as kernel_mod                # noqa: E402
from aop.runtime import trace as trace_mod                  # noqa: E402
from aop.scenario import build as build_mod                 # noqa: E402
from aop.scenario import load                               # noqa: E402
from aop.scenario import runner as runner_mod               # noqa: E402

clock = time.thread_time


class Meter:
    """Accumulated CPU seconds and calls per part, from wrapped functions, each part exclusive: a
    re-entrant call is not timed again, and a part timed inside another (navigation inside a plant
    step, a trace event inside a message's landing) is taken out of the outer one."""

    def __init__(self) -> None:
        self.seconds: Counter = Counter()
        self.calls: Counter = Counter()
        self._inside: set = set()
        self._stack: list = []
        self._undo: list = []
        self.current = "setup"              # the kind of process running now (set by the kernel wrapper)
        self.by_kind: Counter = Counter()   # seconds of the timed parts, per kind of process
        self.calls_by_kind: Counter = Counter()

    def wrap(self, owner, name: str, part: str, exclude: str | None = None) -> None:
        original = getattr(owner, name)
        meter = self

        def timed(*args, **kwargs):
            if part in meter._inside:
                return original(*args, **kwargs)
            stack = meter._stack
            meter._inside.add(part)
            stack.append(part)
            start = clock()
            try:
                return original(*args, **kwargs)
            finally:
                spent = clock() - start
                meter.seconds[part] += spent
                stack.pop()
                if stack:
                    meter.seconds[stack[-1]] -= spent
                else:
                    meter.by_kind[meter.current] += spent
                    meter.calls_by_kind[meter.current] += 1
                meter.calls[part] += 1
                meter._inside.discard(part)

        setattr(owner, name, timed)
        self._undo.append((owner, name, original))

    def restore(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)
        self._undo.clear()


def instrument_kernel(meter: Meter, resumptions: list, resumed: Counter, inside: Counter,
                      in_run: list):
    """Time every process resumption (per kind: mail boxes, placed agents' processes,
    the world's) and every Kernel.run; returns the function that undoes it."""
    original_spawn = kernel_mod.Kernel.spawn

    def spawn_counting(self, *args, **kwargs):
        proc = original_spawn(self, *args, **kwargs)
        send, throw = proc.send, proc.throw
        name = proc.name
        kind = ("abcm" if name.endswith(".mailbox") else
                "agents" if proc.cpu is not None else "world")

        def timed(resume, value):
            resumptions[0] += 1
            resumed[kind] += 1
            meter.current = kind
            start = clock()
            try:
                return resume(value)
            finally:
                inside[kind] += clock() - start
                meter.current = "kernel"

        def counted_send(value):
            return timed(send, value)

        def counted_throw(exc):
            return timed(throw, exc)

        proc.send, proc.throw = counted_send, counted_throw
        return proc

    kernel_mod.Kernel.spawn = spawn_counting
    original_run = kernel_mod.Kernel.run

    def run_timed(self, *args, **kwargs):
        start = clock()
        try:
            return original_run(self, *args, **kwargs)
        finally:
            in_run[0] += clock() - start

    kernel_mod.Kernel.run = run_timed

    def restore() -> None:
        kernel_mod.Kernel.spawn = original_spawn
        kernel_mod.Kernel.run = original_run

    return restore


def wrapper_overheads(n: int = 50_000) -> dict:
    """What the timing wrappers add per call, to take back out of the measurements: `part_in` is
    what a timed call of an empty method records, `part_out` the rest of its cost (paid where it was
    called from); `resume_in` / `resume_out` the same for a process resumption."""
    meter = Meter()

    class Box:
        def f(self) -> None:
            return None

    plain = Box()
    start = clock()
    for _ in range(n):
        plain.f()
    bare = clock() - start
    meter.wrap(Box, "f", "empty")
    start = clock()
    for _ in range(n):
        plain.f()
    wrapped = clock() - start
    meter.restore()
    part_in = meter.seconds["empty"] / n

    def idle():
        while True:
            yield None

    kernel = kernel_mod.Kernel()
    counters = ([0], Counter(), Counter(), [0.0])
    restore = instrument_kernel(Meter(), *counters)
    try:
        proc = kernel.spawn(idle(), "idle")
    finally:
        restore()
    gen = idle()
    next(gen)
    proc.send(None)
    start = clock()
    for _ in range(n):
        gen.send(None)
    bare_resume = clock() - start
    start = clock()
    for _ in range(n):
        proc.send(None)
    wrapped_resume = clock() - start
    resume_in = (counters[2]["world"]) / (n + 1)
    return {"part_in": part_in, "part_out": (wrapped - bare) / n - part_in,
            "resume_in": resume_in, "resume_out": (wrapped_resume - bare_resume) / n - resume_in}


TRANSIT = "ABCM transit (queues, links, inbox)"


def wrap_transit(meter: Meter) -> None:
    """Time the messages in transit: the pair queues, the link bookings, the landing in the inbox."""
    for owner, name in ((abcm_mod.MessageBus, "_launch"), (abcm_mod.MessageBus, "_depart"),
                        (abcm_mod.MessageBus, "_hop"), (abcm_mod.MessageBus, "_next"),
                        (abcm_mod.AgentPort, "_deliver")):
        meter.wrap(owner, name, TRANSIT)


def ring_model(agents: int, passes: int) -> dict:
    """Where the time of one message of the token ring (benchmarks/bench_interpreter.py) goes."""
    import bench_interpreter
    bench_interpreter.run_ring(agents, passes)              # warm up (parse cache, imports)
    meter, resumptions, resumed, inside, in_run = Meter(), [0], Counter(), Counter(), [0.0]
    wrap_transit(meter)
    restore = instrument_kernel(meter, resumptions, resumed, inside, in_run)
    try:
        start = clock()
        assert bench_interpreter.run_ring(agents, passes) == passes
        total = clock() - start
    finally:
        restore()
        meter.restore()
    us = lambda s: 1e6 * s / passes                          # noqa: E731
    cost = wrapper_overheads()
    n = resumptions[0]

    def net(kind: str) -> float:
        return (inside[kind] - meter.by_kind[kind] - resumed[kind] * cost["resume_in"]
                - meter.calls_by_kind[kind] * cost["part_out"])

    calls = meter.calls[TRANSIT]
    kernel = (in_run[0] - sum(inside.values()) - meter.by_kind["kernel"] - n * cost["resume_out"]
              - meter.calls_by_kind["kernel"] * cost["part_out"])
    return {"agents": agents, "passes": passes,
            "total_us": us(total - n * (cost["resume_in"] + cost["resume_out"])
                           - calls * (cost["part_in"] + cost["part_out"])),
            "kernel_us": us(kernel), "abcm_us": us(net("abcm")),
            "transit_us": us(meter.seconds[TRANSIT] - calls * cost["part_in"]),
            "agents_us": us(net("agents")), "world_us": us(net("world")),
            "build_us": us(total - in_run[0]),
            "resumptions": {k: v / passes for k, v in sorted(resumed.items())}}


def ring_markdown(r: dict) -> str:
    res = ", ".join(f"{k} {v:.1f}" for k, v in r["resumptions"].items())
    return "\n".join([
        f"Token ring, {r['agents']} agents on 4 transputers, {r['passes']} messages; per message "
        f"{sum(r['resumptions'].values()):.1f} process resumptions ({res}):", "",
        "| part | µs / message |", "|---|---:|",
        f"| kernel scheduler | {r['kernel_us']:.0f} |",
        f"| ABCM mail box processes | {r['abcm_us']:.0f} |",
        f"| {TRANSIT} | {r['transit_us']:.0f} |",
        f"| agents (interpreters: control modules, actions) | {r['agents_us']:.0f} |",
        f"| unplaced processes (doorbell pokes: only when a timer wake races a message) | {r['world_us']:.0f} |",
        f"| building the ring | {r['build_us']:.0f} |",
        f"| **total** | **{r['total_us']:.0f}** |"])


def counting_model(n: int, repeat: int) -> dict:
    """Where the time of one agent tick of `interpreter.counting` goes: the build per agent, the
    run per agent tick, and the kernel alone on the same timeline (n bare processes on one
    transputer, each yielding the same charge-and-wait command per tick as a control module, with
    the CPU charge its ticks had); the interpreter is the rest of the run."""
    import bench_interpreter
    from aop.lang import parse_source
    from aop.runtime import Kernel as RuntimeKernel
    from aop.runtime.channels import ComputeThenWait, after
    from aop.runtime.system import AgentSpec, System
    bench_interpreter.run_counting(n)                       # warm up (parse cache, imports)
    ticks = 6                                                # t = 0 … 5 s
    build = run = kernel = float("inf")
    for _ in range(repeat):
        start = clock()
        agent = parse_source(bench_interpreter.COUNTING_AOP, "counting.aop").agents[0]
        k = RuntimeKernel()
        k.add_processor("t0")
        system = System(k, [AgentSpec(agent, bench_interpreter.counting_actions, processor="t0",
                                      name=f"counter{i}") for i in range(n)])
        built = clock()
        system.run(until=5.5)
        done = clock()
        build, run = min(build, built - start), min(run, done - built)
        busy = k.processors["t0"].busy_s
        instructions = (busy - k.processors["t0"].switches * k.processors["t0"].cost.switch_s) \
            * k.processors["t0"].cost.instructions_per_s / (n * ticks)

        def bare():
            yield after(0.0)
            for i in range(ticks):
                yield ComputeThenWait(0.0, instructions, 0.0, float(i + 1))

        start = clock()
        k = RuntimeKernel()
        k.add_processor("t0")
        for _ in range(n):
            k.spawn(bare(), processor="t0", daemon=True)
        k.run(until=5.5)
        kernel = min(kernel, clock() - start)
    per_tick = 1e6 / (n * ticks)
    return {"agents": n, "build_us_per_agent": 1e6 * build / n, "run_us_per_tick": run * per_tick,
            "kernel_us_per_tick": kernel * per_tick, "interpreter_us_per_tick": (run - kernel) * per_tick}


def counting_markdown(r: dict) -> str:
    return "\n".join([
        f"Counting agents ({r['agents']} on one transputer, 6 ticks each), CPU time, best of the repeats:", "",
        "| part | µs |", "|---|---:|",
        f"| build, per agent (parse once, specs, mind, mail box port, spawn) | {r['build_us_per_agent']:.1f} |",
        f"| run, per agent tick | {r['run_us_per_tick']:.1f} |",
        f"| of which the kernel alone (timer, CPU grant after the switch, end of the charged burst) "
        f"| {r['kernel_us_per_tick']:.1f} |",
        f"| of which the interpreter (the cycle's four stages and the action) | "
        f"{r['interpreter_us_per_tick']:.1f} |"])


def instrumented_run(duration: float) -> dict:
    """One instrumented run: CPU seconds per part, resumptions, events and the inputs to replay."""
    scenario = load("sim-steep-cooperative").with_overrides({"duration_s": duration})
    meter = Meter()
    replay: dict[str, list] = {"pings": [], "marks": [], "nav": []}
    resumptions = [0]
    inside: Counter = Counter()   # CPU seconds inside the processes' generators, per kind of process
    resumed: Counter = Counter()  # resumptions per kind of process
    in_run = [0.0]                # CPU seconds inside Kernel.run

    World = build_mod.World
    meter.wrap(World, "ping", "sonar")
    meter.wrap(World, "_navigate", "navigation")
    meter.wrap(World, "_step", "plant (vehicle, autopilot, sensors)")
    meter.wrap(grid_mod.OccupancyGrid, "update_beams", "grid update")
    meter.wrap(grid_mod.OccupancyGrid, "window_search", "grid window search")
    meter.wrap(grid_mod.OccupancyGrid, "scroll_to", "grid scroll")
    meter.wrap(runner_mod.AgentTrace, "record", "trace (convert, encode, hash)")
    wrap_transit(meter)

    original_ping = World.ping

    def ping_recording(self):
        replay["pings"].append((self.position, self.pitch, self._mounts.copy(), self.terrain))
        return original_ping(self)

    World.ping = ping_recording
    original_apply = grid_mod.OccupancyGrid._apply

    def apply_recording(self, marks):
        flat = []
        for mark in marks:
            if mark[0] == "flat":
                flat.append((np.asarray(mark[1]), np.asarray(mark[2])))
            else:
                (rows, cols), free, occ = mark[1], mark[2], mark[3]
                r, c = np.nonzero(free)
                f = (r + rows.start) * self.n + (c + cols.start)
                if occ is not None:
                    r, c = np.nonzero(occ)
                    o = (r + rows.start) * self.n + (c + cols.start)
                else:
                    o = np.zeros(0, np.intp)
                flat.append((f, o))
        replay["marks"].append(flat)
        return original_apply(self, marks)

    grid_mod.OccupancyGrid._apply = apply_recording
    original_navigate = World._navigate

    def navigate_recording(self):
        kf = self.navigator.filter
        replay["nav"].append((kf.F, kf.B, kf.H, kf.Q, kf.R, kf.x.copy(), kf.P.copy(),
                              np.array([float(self.autopilot.elevator)]), np.asarray(self._measured, float)))
        return original_navigate(self)

    World._navigate = navigate_recording
    restore_kernel = instrument_kernel(meter, resumptions, resumed, inside, in_run)
    try:
        start = clock()
        result = runner_mod.run_scenario(scenario, keep_trace=True)
        total = clock() - start
    finally:
        meter.restore()
        World.ping, World._navigate = original_ping, original_navigate
        grid_mod.OccupancyGrid._apply = original_apply
        restore_kernel()
    # the rest of the run, by where it was spent: the kernel's own loop (heap, CPUs, channels), the
    # mail box processes, the agents' processes (interpreters, actions), the world's processes,
    # the build before the run; each without the timed parts that ran inside it
    # and without what the wrappers themselves cost (calibrated on empty calls)
    cost = wrapper_overheads()

    def net(kind: str) -> float:
        return (inside[kind] - meter.by_kind[kind] - resumed[kind] * cost["resume_in"]
                - meter.calls_by_kind[kind] * cost["part_out"])

    split = {"kernel scheduler": in_run[0] - sum(inside.values()) - meter.by_kind["kernel"]
             - resumptions[0] * cost["resume_out"] - meter.calls_by_kind["kernel"] * cost["part_out"],
             "ABCM mail box processes": net("abcm"),
             "agents (interpreters, actions)": net("agents"),
             "world processes (rest)": net("world")}
    events = result.trace.events
    kinds = Counter(e["kind"] for e in events)
    seconds = dict(meter.seconds)
    for part, calls in meter.calls.items():
        seconds[part] -= calls * cost["part_in"]
    return {"total": total, "seconds": seconds, "calls": dict(meter.calls), "events": events,
            "kinds": kinds, "resumptions": resumptions[0], "split": split, "resumed": dict(resumed), "samples": kinds["sample"],
            "messages": result.summary["messages"], "sim_time": result.summary["sim_time_s"],
            "replay": replay}


def best(fn, repeat: int) -> float:
    """Best CPU time of `repeat` calls of fn."""
    times = []
    for _ in range(repeat):
        start = clock()
        fn()
        times.append(clock() - start)
    return min(times)


def floor_trace(events: list[dict], repeat: int) -> float:
    encode = trace_mod._encode

    def run() -> None:
        h = hashlib.sha256()
        for e in events:
            h.update((encode(e) + "\n").encode())

    return best(run, repeat)


def floor_sonar(pings: list, repeat: int) -> float:
    """The cast of every ping's 4 × 7 rays against the segments within range only."""
    from aop.plants.sonar import auv_array
    sonar = auv_array()
    prepared = []
    for position, pitch, mounts, terrain in pings:
        seg = terrain.segments
        p = np.asarray(position, float)
        near = np.hypot(seg[:, :, 0] - p[0], seg[:, :, 1] - p[1]).min(axis=1) <= 60.0
        angles = (np.radians(mounts) + pitch)[:, None] + np.radians(sonar.transducers[0].half_width_deg) \
            * np.linspace(-1, 1, sonar.rays_per_beam)
        dirs = np.stack([np.sin(angles), np.cos(angles)], axis=-1).reshape(1, -1, 2)
        prepared.append((p[None], dirs, np.ascontiguousarray(seg[near])))

    def run() -> None:
        for origin, dirs, seg in prepared:
            cast_rays_indexed(origin, dirs, seg, 50.0)

    return best(run, repeat)


def floor_grid(marks: list, repeat: int) -> float:
    flat = np.zeros(500 * 500, np.int8)

    def run() -> None:
        for beams in marks:
            for free, _ in beams:
                flat[free] = 1
            for _, occ in beams:
                flat[occ] = 2

    return best(run, repeat)


def floor_navigation(nav: list, repeat: int) -> float:
    def run() -> None:
        for F, B, H, Q, R, x, P, u, z in nav:
            x = F @ x + B @ u
            P = F @ P @ F.T + Q
            PHt = P @ H.T
            S = H @ PHt + R
            K = np.linalg.solve(S, PHt.T).T
            x = x + K @ (z - H @ x)
            P = P - K @ H @ P

    return best(run, repeat)


def floor_kernel(resumptions: int, repeat: int) -> float:
    """Resume `resumptions` generators through a deque: the least any generator kernel pays."""
    from collections import deque

    def gen():
        while True:
            yield None

    def run() -> None:
        procs = [gen() for _ in range(8)]
        ready = deque((g, None) for g in procs)
        for g in procs:
            g.send(None)
        popleft, append = ready.popleft, ready.append
        for _ in range(resumptions):
            g, v = popleft()
            g.send(v)
            append((g, None))

    return best(run, repeat)


def untimed_factor(duration: float, repeat: int) -> tuple[float, float]:
    """Real-time factor of the plain run and of the reference loop (CPU time, best of `repeat`)."""
    from aop.agents.reference_loop import run_reference
    from aop.scenario.build import derive_seeds, make_terrain
    scenario = load("sim-steep-cooperative").with_overrides({"duration_s": duration})
    ours = best(lambda: runner_mod.run_scenario(scenario), repeat)
    terrain = make_terrain(scenario, derive_seeds(scenario.seed)["terrain"])
    ref = best(lambda: run_reference(terrain, "cooperative", duration=duration, seed=scenario.seed), repeat)
    return duration / ours, duration / ref


def model(duration: float, repeat: int) -> dict:
    run = instrumented_run(duration)
    n = run["samples"]
    us = lambda s: 1e6 * s / n                              # noqa: E731
    measured = run["seconds"]
    rest = run["total"] - sum(measured.values())
    kernel_floor = floor_kernel(run["resumptions"], repeat)
    parts = [
        ("sonar", measured["sonar"], floor_sonar(run["replay"]["pings"], repeat)),
        ("grid update", measured["grid update"], floor_grid(run["replay"]["marks"], repeat)),
        ("grid window search + scroll", measured.get("grid window search", 0) + measured.get("grid scroll", 0),
         None),
        ("navigation (filterpy)", measured["navigation"], floor_navigation(run["replay"]["nav"], repeat)),
        ("plant (vehicle, autopilot, sensors)", measured["plant (vehicle, autopilot, sensors)"], None),
        ("trace (convert, encode, hash)", measured["trace (convert, encode, hash)"],
         floor_trace(run["events"], repeat)),
        ("kernel scheduler", run["split"]["kernel scheduler"], kernel_floor),
        (TRANSIT, measured[TRANSIT], None),
        ("ABCM mail box processes", run["split"]["ABCM mail box processes"], None),
        ("agents (interpreters, actions)", run["split"]["agents (interpreters, actions)"], None),
        ("world processes (rest)", run["split"]["world processes (rest)"], None),
        ("outside the kernel: build, deadlock checks, summary", rest - sum(run["split"].values()), None),
    ]
    rows = [{"part": p, "us": us(m), "floor_us": us(f if f is not None else m), "floor_measured": f is not None}
            for p, m, f in parts]
    ours, ref = untimed_factor(duration, repeat)
    agents_us = next(r["us"] for r in rows if r["part"].startswith("agents"))
    floors = sum(r["floor_us"] for r in rows)
    return {"duration_s": duration, "samples": n, "events": len(run["events"]),
            "resumptions": run["resumptions"], "messages": run["messages"],
            "resumptions_per_sample": run["resumptions"] / n, "events_per_sample": len(run["events"]) / n,
            "messages_per_sample": run["messages"] / n,
            "resumed_per_sample": {k: v / n for k, v in sorted(run["resumed"].items())},
            "rows": rows, "total_us": us(run["total"]), "realtime_factor": ours, "reference_factor": ref,
            "floor_total_us": floors, "floor_total_us_without_agents": floors - agents_us}


HOW = {"sonar": "the same cast on the segments in range only",
       "grid update": "bare numpy writes of the same cells",
       "navigation (filterpy)": "the same equations in plain numpy, solve for the gain",
       "trace (convert, encode, hash)": "C JSON encoder on ready events + SHA-256",
       "kernel scheduler": "bare generator resumptions through a deque, as many",
       "agents (interpreters, actions)": "owned by the interpreter and the pilot's rewrite",
       "outside the kernel: build, deadlock checks, summary": "paid once per run and once per simulated second"}


def markdown(m: dict) -> str:
    lines = [f"sim-steep-cooperative, {m['duration_s']:g} s simulated, {m['samples']} guidance samples "
             f"(0.4 s); per sample {m['events_per_sample']:.1f} trace events, "
             f"{m['messages_per_sample']:.1f} messages, {m['resumptions_per_sample']:.1f} process "
             f"resumptions (" + ", ".join(f"{k} {v:.1f}" for k, v in m["resumed_per_sample"].items())
             + "). CPU time; floors are the best of the replays.", "",
             "| part | measured µs / sample | floor µs / sample | floor from |", "|---|---:|---:|---|"]
    for r in m["rows"]:
        lines.append(f"| {r['part']} | {r['us']:.0f} | "
                     f"{r['floor_us']:.0f}{'' if r['floor_measured'] else ' (as measured)'} | "
                     f"{HOW.get(r['part'], 'not redesigned: measured')} |")
    lines.append(f"| **total** | **{m['total_us']:.0f}** | **{m['floor_total_us']:.0f}** | |")
    lines += ["", f"Uninstrumented, the same duration: real-time factor {m['realtime_factor']:.0f}× against "
                  f"the plain-Python reference loop's {m['reference_factor']:.0f}× (ratio "
                  f"{m['realtime_factor'] / m['reference_factor']:.2f}; CPU time, same script).",
              f"Limit of this design with every part at its floor: {m['floor_total_us']:.0f} µs per sample, "
              f"a real-time factor of {0.4e6 / m['floor_total_us']:.0f}× (the instrumented total gives "
              f"{0.4e6 / m['total_us']:.0f}×); with the agents' share also gone (an upper bound no "
              f"interpreter reaches): {m['floor_total_us_without_agents']:.0f} µs, "
              f"{0.4e6 / m['floor_total_us_without_agents']:.0f}×."]
    return "\n".join(lines)


def write_block(path: str, tag: str, text: str) -> None:
    """Replace the lines between `<!-- tag:begin -->` and `<!-- tag:end -->` in `path` by `text`."""
    doc = Path(path).read_text(encoding="utf-8")
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    if begin not in doc or end not in doc:
        raise SystemExit(f"error: {path}: no {begin} … {end} block to replace")
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    Path(path).write_text(f"{head}{begin}\n{text}\n{end}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--markdown", action="store_true", help="print the docs/performance.md table")
    parser.add_argument("--write", metavar="DOC", help="replace the cost_model block of DOC with the table")
    args = parser.parse_args(argv)
    m = model(args.duration, args.repeat)
    ring = ring_model(500, 4000)
    counting = counting_model(1000, max(args.repeat, 3))
    if args.write:
        write_block(args.write, "cost_model", markdown(m))
        write_block(args.write, "ring_model", ring_markdown(ring))
        write_block(args.write, "counting_model", counting_markdown(counting))
    print(markdown(m) + "\n\n" + ring_markdown(ring) + "\n\n" + counting_markdown(counting)
          if args.markdown or args.write
          else json.dumps({"closed_loop": m, "token_ring": ring, "counting": counting}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
