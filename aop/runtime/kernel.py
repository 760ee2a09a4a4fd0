"""The discrete-event kernel: a virtual clock, generator processes, rendezvous, ALT, timers, CPUs, links.

The whole scheduler is one loop (`Kernel.run`) over two queues:
- `_ready`: (process, value) pairs to resume now, in order (FIFO, or a seeded random pick);
- `_heap`: future events (time, seq, kind, target, value, token); `seq` is a global counter, so events
  at the same time fire in the order they were scheduled — the deterministic tiebreak.
When `_ready` is empty the clock jumps to the earliest event, and every event at that instant is
moved to `_ready` (or handed to a processor) before any process runs. (When that instant holds one
event that resumes one process, the loop resumes it directly and lets the process's next timer or
burst replace the event's heap entry: the same order, fewer heap operations.)

A process placed on a processor must hold that processor's CPU to run: it is granted the CPU when
it becomes ready and the CPU is free, pays the process switch (`switch_s`) and then runs until it
blocks (channel, timer, join) or ends; `compute(...)` keeps the CPU for that long. High priority
(0) is served before low (1); a high-priority process that becomes ready while a low-priority one
is inside a `compute` burst preempts it at once (the rest of the burst resumes later); the switch
itself and zero-time code between yields are never interrupted. Processes not placed on a processor
("world" processes: plant, sensors, test drivers) run at once and in parallel, at no CPU cost.
"""

from __future__ import annotations

import enum
import heapq
import itertools
from collections import deque
from dataclasses import dataclass, field
from types import GeneratorType
from typing import Any, Generator, Iterable

import numpy as np

from .channels import (Alt, Channel, Compute, ComputeThenWait, Delay, Halt, Input, Join, Par, Read, RoutedChannel,
                       RoutedWrite, Skip, Timeout, Wait, Write)
from .errors import (ChannelMisuse, ChannelPoisoned, DeadlockError, ProcessFailed, RuntimeModelError,
                     TopologyError)
from .links import LinkDirection, payload_bytes
from .processors import HIGH, LOW, CostTable, Processor
from .topology import Network
from .trace import Trace

# heap event kinds
_TIMER = 0       # a timer expired: wake the process (through its CPU)
_GRANT = 1       # a process holding its CPU finished a switch or compute burst: resume it now
_CALL = 2        # call target(value) (link hops)
_ALT_TIMER = 3   # an ALT's timer guard expired: make the ALT rescan (if still waiting)
_WAKE = 4        # an unplaced process's compute finished
_THEN_WAIT = 5   # a compute_then_after burst finished: release the CPU and arm the timer (or go on)

_DEFAULT_COST = CostTable()
_NEG_INF = float("-inf")


class _Control:
    """A resume value that is not sent into the generator: throw an exception, rescan an ALT, or
    resume a preempted compute burst."""

    __slots__ = ("kind", "payload")

    def __init__(self, kind: str, payload: Any = None):
        self.kind = kind
        self.payload = payload


_RESCAN = _Control("rescan")


class Process:
    """A generator run by the kernel. Read `name`, `state` ("live", "done", "poisoned", "failed"),
    `result` (the generator's return value), `processor`, `priority`, `daemon`."""

    __slots__ = ("name", "gen", "send", "throw", "cpu", "priority", "daemon", "state", "result",
                 "error", "waiting", "joiners", "join_wait", "channels", "token", "alt", "alt_woken",
                 "alt_token", "alt_start", "order")

    def __init__(self, name: str, gen: Generator, cpu: Processor | None, priority: int, daemon: bool,
                 order: int, channels: tuple | None = None):
        self.name = name
        self.gen = gen
        self.send = gen.send
        self.throw = gen.throw
        self.cpu = cpu
        self.priority = priority
        self.daemon = daemon
        self.state = "live"
        self.result: Any = None
        self.error: BaseException | None = None
        self.waiting: Any = None        # the command it last blocked on (for deadlock reports)
        self.joiners: list[Process] = []
        self.join_wait: list = []       # [Join command, processes still running]
        self.channels: tuple[Channel, ...] = _channels_in(gen) if channels is None else tuple(channels)
        self.token = 0                  # invalidates a pending _GRANT when the burst is preempted
        self.alt: Alt | None = None     # the ALT it is blocked in, if any
        self.alt_woken = False
        self.alt_token = 0
        self.alt_start = 0              # fair ALT: the guard index its next scan starts at
        self.order = order

    @property
    def processor(self) -> str | None:
        """The name of the processor it runs on (None for an unplaced process)."""
        return self.cpu.name if self.cpu is not None else None

    def __repr__(self) -> str:
        return f"Process({self.name!r}, {self.state})"


def _channels_in(gen: Generator) -> tuple[Channel, ...]:
    """The channels among a new generator's arguments (directly or inside a list/tuple/dict): the
    ends poison propagates to and the deadlock report's wait-for graph uses."""
    frame = gen.gi_frame
    if frame is None:
        return ()
    found: list[Channel] = []
    for value in frame.f_locals.values():
        items = value.values() if isinstance(value, dict) else value
        if isinstance(value, Channel):
            found.append(value)
        elif isinstance(value, (list, tuple, dict)):
            found.extend(v for v in items if isinstance(v, Channel))
    return tuple(dict.fromkeys(found))


KERNEL_TRACE_KINDS = frozenset({"start", "end", "comm", "timer", "link", "poison", "deadlock"})
"""The event kinds the kernel itself records."""


def _kernel_trace(trace: Any) -> Any:
    """`trace` when it records at least one of the kernel's kinds (its `kinds` attribute: a set of
    kinds, or None for all), else None: a trace that filters them out costs the loop nothing."""
    if trace is None:
        return None
    kinds = getattr(trace, "kinds", None)
    if kinds is None or not KERNEL_TRACE_KINDS.isdisjoint(kinds):
        return trace
    return None


def _dead_resume(*_args: Any) -> None:
    """What resuming a killed process does: nothing (it blocks on no command)."""
    return None


class StopReason(str, enum.Enum):
    """Why `Kernel.run` returned."""

    UNTIL = "until"          # the time limit was reached
    IDLE = "idle"            # no work left (only daemon processes, if any, are waiting)
    DEADLOCK = "deadlock"    # non-daemon processes are blocked and nothing can wake them
    STOPPED = "stopped"      # a process yielded halt(...)


@dataclass(frozen=True)
class BlockedProcess:
    """One blocked process of a deadlock: what it waits on."""

    name: str
    processor: str | None
    priority: int
    operation: str            # "read", "write", "alt", "join", "stop" (ALT with no enabled guard)
    waits_on: tuple[str, ...]  # channel names (or process names for join)
    daemon: bool


@dataclass(frozen=True)
class Deadlock:
    """A deadlock report: every blocked process and one wait-for cycle, if the channel ends show one.

    `cycle` is a list of (process, operation, channel) steps: each process waits on that channel,
    whose other end is the next step's process; the last step's channel leads back to the first.
    """

    time: float
    blocked: tuple[BlockedProcess, ...]
    cycle: tuple[tuple[str, str, str], ...]

    def __str__(self) -> str:
        lines = [f"deadlock at t={self.time!r} s: {len(self.blocked)} process(es) blocked, "
                 f"no timer pending"]
        width = max(len(b.name) for b in self.blocked)
        for b in self.blocked:
            where = f"on {b.processor}" if b.processor else "unplaced"
            prio = "high" if b.priority == HIGH else "low"
            what = ", ".join(repr(w) for w in b.waits_on) or "nothing (no guard enabled)"
            noun = {"join": "processes", "stop": ""}.get(b.operation, "channel(s)")
            lines.append(f"  {b.name:<{width}}  ({where}, {prio}{', daemon' if b.daemon else ''})  "
                         f"blocked in {b.operation} on {noun} {what}".rstrip())
        if self.cycle:
            text = "".join(f"{p} --{op} {c!r}--> " for p, op, c in self.cycle) + self.cycle[0][0]
            lines.append(f"wait-for cycle: {text}")
        else:
            lines.append("wait-for cycle: none found among the channel ends known from process arguments")
        return "\n".join(lines)


@dataclass
class RunResult:
    """What `Kernel.run` returns: why it stopped and at what virtual time."""

    reason: StopReason
    time: float
    deadlock: Deadlock | None = None
    stopped_by: str | None = None
    message: str = ""

    def check(self) -> "RunResult":
        """Raise DeadlockError if the run ended in deadlock; otherwise return self."""
        if self.deadlock is not None:
            raise DeadlockError(self.deadlock)
        return self


class _HaltSignal(Exception):
    """Raised inside the loop by a halt() command to leave Kernel.run at once."""


@dataclass
class _HaltRequest:
    process: str
    reason: str


class Kernel:
    """The simulated transputer network: create channels, spawn processes, run.

    `network` gives processors and links (none: a network-less kernel; add processors with
    `add_processor`). `schedule` is "fifo" (default) or "random": the random policy picks uniformly
    among the processes ready at the same instant, drawing from `numpy.random.default_rng(seed)`
    (or the Generator passed as `seed`). `trace`, when given, records every start/end, communication,
    timer firing, link transfer and poisoning; without it the hot path pays one `if` per rendezvous.
    """

    def __init__(self, network: Network | None = None, *, schedule: str = "fifo",
                 seed: int | np.random.Generator | None = None, trace: Trace | None = None):
        if not isinstance(schedule, str):
            # a decision controller (aop.verify.control): asked wherever "random" draws
            self._rng, schedule = schedule.bind_kernel(self), "controlled"
        elif schedule not in ("fifo", "random"):
            raise ValueError(f"unknown schedule {schedule!r}: use 'fifo' or 'random'")
        elif schedule == "random":
            self._rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        else:
            self._rng = None
        self.schedule = schedule
        self.now = 0.0
        self.network = network
        self.processors: dict[str, Processor] = {}
        self.links: dict[tuple[str, str], LinkDirection] = {}
        self._ready: deque = deque()
        self._heap: list = []
        self._seq = itertools.count()
        self._live: dict[Process, None] = {}
        self._spawned = 0
        self._channels = 0
        self._halt: _HaltRequest | None = None
        self._trace = trace
        self._ktrace = _kernel_trace(trace)   # the trace if it keeps any kernel kind, else None
        self.started = False
        if trace is not None:
            trace.clock = lambda: self.now
        if network is not None:
            for spec in network.processors.values():
                self.add_processor(spec.name, spec.cost, spec.max_links)
            for link in network.links:
                self.links[(link.a, link.b)] = LinkDirection(link.a, link.b, link.bandwidth_bps, link.latency_s)
                self.links[(link.b, link.a)] = LinkDirection(link.b, link.a, link.bandwidth_bps, link.latency_s)

    # ----- building ---------------------------------------------------------------------------------

    @property
    def trace(self) -> Trace | None:
        """The trace recorder given at construction, or None."""
        return self._trace

    def add_processor(self, name: str, cost: CostTable | None = None, max_links: int = 4) -> Processor:
        """Add a processor (for kernels built without a network description)."""
        if name in self.processors:
            raise TopologyError(f"processor {name!r} already exists", item=name)
        cpu = Processor(name, cost, max_links)
        self.processors[name] = cpu
        return cpu

    def channel(self, name: str | None = None, src: str | None = None, dst: str | None = None) -> Channel:
        """A new channel. With `src` and `dst` (processors or placed agents) on different processors,
        a RoutedChannel over the network's shortest route (NoRouteError if there is none); otherwise
        a memory channel with no transfer cost."""
        self._channels += 1
        name = name if name is not None else f"c{self._channels}"
        if src is None or dst is None:
            return Channel(name, self)
        if self.network is None:
            if src == dst:
                return Channel(name, self)
            raise TopologyError(f"channel {name!r}: {src!r} and {dst!r} differ but the kernel has no "
                                f"network to route over", item=name)
        path = self.network.route(src, dst)
        if len(path) == 1:
            return Channel(name, self)
        ch = RoutedChannel(name, self)
        ch.route = tuple(self.links[(a, b)] for a, b in zip(path, path[1:]))
        return ch

    def spawn(self, gen: Generator, name: str | None = None, processor: str | None = None,
              priority: int = LOW, daemon: bool = False, channels: Iterable[Channel] | None = None) -> Process:
        """Start a generator as a process (it first runs at the current time, after its CPU switch).

        `processor` names a processor or a placed agent (None: unplaced). `daemon=True` marks a server
        process (a mail box) whose waiting forever is not a deadlock. `channels` lists the
        channel ends it owns (poison spreads to them, deadlock reports follow them); None finds them
        among the generator's arguments.
        """
        if not isinstance(gen, GeneratorType):
            raise TypeError(f"spawn() needs a generator (call the process function), got {type(gen).__name__}")
        if priority not in (HIGH, LOW):
            raise ValueError(f"priority must be HIGH (0) or LOW (1), got {priority!r}")
        cpu = None
        if processor is not None:
            node = self.network.node_of(processor) if self.network is not None else processor
            cpu = self.processors.get(node)
            if cpu is None:
                raise TopologyError(f"process {name or gen.__name__!r}: unknown processor {processor!r} "
                                    f"(known: {', '.join(sorted(self.processors)) or 'none'})", item=processor)
        self._spawned += 1
        proc = Process(name or f"{gen.__name__}#{self._spawned}", gen, cpu, priority, daemon, self._spawned,
                       channels)
        self._live[proc] = None
        if self._ktrace is not None:
            self._ktrace.record(self.now, "start", {"proc": proc.name, "cpu": proc.processor})
        self._wake(proc, None)
        return proc

    def poison(self, ch: Channel) -> None:
        """Poison `ch`: processes blocked on it get ChannelPoisoned now, later users when they touch it."""
        if ch._poisoned:
            return
        ch._poisoned = True
        if self._ktrace is not None:
            self._ktrace.record(self.now, "poison", {"chan": ch.name})
        r = ch._reader
        if r is not None:
            if r.alt is None:
                ch._reader = None
                self._wake(r, _Control("throw", ChannelPoisoned(ch.name)))
            elif not r.alt_woken:
                r.alt_woken = True
                self._wake(r, _RESCAN)
        w = ch._writer
        if w is not None:
            ch._writer = None
            ch._value = None
            self._wake(w, _Control("throw", ChannelPoisoned(ch.name)))

    def call_at(self, t: float, fn: Any, value: Any) -> None:
        """Call `fn(value)` from the loop at virtual time `t` (>= now), in the order scheduled: how
        the message layer moves a message in transit without a process."""
        heapq.heappush(self._heap, (t, next(self._seq), _CALL, fn, value, 0))

    def post(self, ch: Channel, value: Any) -> bool:
        """Hand `value` to the process waiting to read `ch` (a plain read, or an ALT with an input
        guard on `ch`), from outside any process: it is woken as if a writer had just arrived and
        nobody waits for the write to complete. False (nothing done) if no reader is waiting there."""
        r = ch._reader
        if r is None:
            return False
        if r.alt is None:
            ch._reader = None
            self._wake(r, value)
            return True
        if r.alt_woken:
            return False
        guards = r.alt.guards
        i = next(j for j, g in enumerate(guards) if g.__class__ is Input and g.channel is ch)
        self._alt_withdraw(r)
        r.alt_woken = True
        self._wake(r, _Control("fire", (i, value)))
        return True

    # ----- faults -----------------------------------------------------------------------------------

    def kill_processor(self, name: str) -> list[Process]:
        """Stop processor `name` now (a transputer failure): every live process placed on it ends
        with state "killed" and is taken off the channels it waits on; whatever would resume it
        later (a timer, a CPU grant) finds it gone. Channels into it are left without a reader:
        the caller decides what becomes of messages sent there (aop.runtime.abcm `MessageBus.
        lose_messages_to` makes them lost). Returns the killed processes, in spawn order.
        """
        cpu = self.processors.get(self.network.node_of(name) if self.network is not None else name)
        if cpu is None:
            raise TopologyError(f"kill_processor: unknown processor {name!r}", item=name)
        victims = [p for p in self._live if p.cpu is cpu]
        cpu.queues[0].clear()
        cpu.queues[1].clear()
        cpu.running = None
        cpu.compute_end = _NEG_INF
        for proc in victims:
            cmd = proc.waiting
            channels = []
            if cmd.__class__ is Read:
                channels = [cmd.channel]
            elif cmd.__class__ is Alt:
                channels = [g.channel for g in cmd.guards if g.__class__ is Input]
            elif cmd.__class__ in (Write, RoutedWrite):
                channels = [cmd.channel]
            for ch in channels:
                if ch._reader is proc:
                    ch._reader = None
                if ch._writer is proc:
                    ch._writer = None
                    ch._value = None
            proc.alt = None
            proc.token += 1
            proc.alt_token += 1
            proc.send = proc.throw = _dead_resume      # stale wake-ups resume nothing
            try:
                proc.gen.close()
            except RuntimeError:                       # it yielded in a finally: it is dead all the same
                pass
            self._finish(proc, "killed", None)
            cpu.running = None
        dead = set(victims)
        keep = [entry for entry in self._ready if entry[0] not in dead]
        self._ready.clear()
        self._ready.extend(keep)
        return victims

    # ----- reports ----------------------------------------------------------------------------------

    def utilisation(self) -> dict[str, float]:
        """Busy time / elapsed virtual time per processor."""
        return {name: cpu.utilisation(self.now) for name, cpu in self.processors.items()}

    def link_utilisation(self) -> dict[str, float]:
        """Busy time / elapsed virtual time per link direction, keyed "a->b"."""
        return {f"{a}->{b}": d.utilisation(self.now) for (a, b), d in self.links.items()}

    @property
    def live_processes(self) -> list[Process]:
        """Processes that have not ended, in spawn order."""
        return list(self._live)

    # ----- the loop ---------------------------------------------------------------------------------

    def run(self, until: float | None = None, strict: bool = False) -> RunResult:
        """Run until virtual time `until` (every event at t <= until fires; the clock then reads
        `until`), until no work is left, until deadlock, or until a process yields halt().

        A process raising anything but ChannelPoisoned stops the run with ProcessFailed. With
        `strict=True` a deadlock raises DeadlockError instead of being returned. May be called again
        to continue.
        """
        ready, heap = self._ready, self._heap
        popleft, append, heappop, heappush = ready.popleft, ready.append, heapq.heappop, heapq.heappush
        heapreplace = heapq.heapreplace
        seq = self._seq
        self._ktrace = _kernel_trace(self._trace)
        rng, trace = self._rng, self._ktrace
        wake, cpu_wake, cpu_release = self._wake, self._cpu_wake, self._cpu_release
        slow_command = self._slow_command
        self._halt = None
        self.started = True
        # `fired`: heap[0] is an event already taken, whose process is running now. It is popped
        # lazily: the hot path's next push replaces it (one sift instead of a pop and a push), which
        # a periodic process does at once; every other path pops it first. Pushes meanwhile have
        # larger keys (time >= now, a later seq), so it stays at heap[0] until then.
        # the loop's constants and command classes as locals (a local load is the cheapest)
        LTIMER, LGRANT, LWAKE, LControl, LHIGH, LNEG_INF = _TIMER, _GRANT, _WAKE, _Control, HIGH, _NEG_INF
        LDelay, LWait, LRead, LWrite, LCompute, LComputeThenWait = Delay, Wait, Read, Write, Compute, ComputeThenWait
        fired = False
        limit = float("inf") if until is None else until
        untraced = trace is None     # a traced timer firing is recorded: only _fire_instant does that
        while True:
            if ready:
                if rng is None or len(ready) == 1:
                    proc, value = popleft()
                else:
                    i = int(rng.integers(len(ready)))
                    proc, value = ready[i]
                    del ready[i]
            else:
                if fired:
                    heappop(heap)
                    fired = False
                try:
                    t, _, kind, proc, value, token = heap[0]
                except IndexError:               # no event left
                    break
                if t > limit:
                    self.now = float(until)
                    return RunResult(StopReason.UNTIL, self.now)
                self.now = t
                if (kind == LTIMER and untraced and proc.cpu is None or kind == LGRANT or kind == LWAKE) and (
                        (n := len(heap)) == 1 or (heap[1][0] != t and (n == 2 or heap[2][0] != t))):
                    # the only event of this instant resumes one process: resume it at once (the
                    # ready queue is empty) and leave its entry to be replaced by the next push
                    if kind == LGRANT and token != proc.token:
                        heappop(heap)            # the grant of a preempted burst: nothing to resume
                        continue
                    fired = True
                else:
                    self._fire_instant(t, heap, append, trace, wake, cpu_wake)
                    continue
            try:
                if value is None or value.__class__ is not LControl:
                    cmd = proc.send(value)
                else:
                    cmd = self._resume_control(proc, value)
                while cmd is not None:
                    cls = cmd.__class__
                    if cls is LDelay or cls is LWait:
                        now = self.now
                        t = now + cmd.seconds if cls is LDelay else cmd.time
                        if t <= now:
                            cmd = proc.send(None)
                            continue
                        if fired:
                            heapreplace(heap, (t, next(seq), LTIMER, proc, None, 0))
                            fired = False
                        else:
                            heappush(heap, (t, next(seq), LTIMER, proc, None, 0))
                        proc.waiting = cmd
                        cpu = proc.cpu
                        if cpu is not None:
                            if cpu.queues[0] or cpu.queues[1]:
                                cpu_release(cpu)
                            else:
                                cpu.running = None
                                cpu.compute_end = LNEG_INF
                        break
                    elif cls is LRead:
                        ch = cmd.channel
                        w = ch._writer
                        if w is not None:
                            value = ch._value
                            ch._writer = None
                            ch._value = None
                            if trace is not None:
                                self._trace_comm(ch, w, proc, value)
                            if w.cpu is None:
                                append((w, None))
                            else:
                                cpu_wake(w.cpu, w, None)
                            cmd = proc.send(value)
                            continue
                        if ch._poisoned:
                            cmd = proc.throw(ChannelPoisoned(ch.name))
                            continue
                        if ch._reader is not None:
                            raise ChannelMisuse(f"{proc.name!r} reads channel {ch.name!r} while "
                                                f"{ch._reader.name!r} is already reading it")
                        ch._reader = proc
                        proc.waiting = cmd
                        if proc.cpu is not None:
                            cpu_release(proc.cpu)
                        break
                    elif cls is LWrite:
                        ch = cmd.channel
                        r = ch._reader
                        if r is not None and r.alt is None:
                            ch._reader = None
                            if trace is not None:
                                self._trace_comm(ch, proc, r, cmd.value)
                            if r.cpu is None:
                                append((r, cmd.value))
                            else:
                                cpu_wake(r.cpu, r, cmd.value)
                            cmd = proc.send(None)
                            continue
                        if self._offer(ch, proc, cmd.value):
                            cmd = proc.throw(ChannelPoisoned(ch.name))
                            continue
                        proc.waiting = cmd
                        if proc.cpu is not None:
                            cpu_release(proc.cpu)
                        break
                    elif (cls is LCompute or cls is LComputeThenWait) and proc.cpu is not None and (
                            proc.priority == LHIGH or not proc.cpu.queues[LHIGH]):
                        cpu = proc.cpu
                        cost = cpu.cost
                        d = cmd.seconds + cmd.instructions / cost.instructions_per_s + cmd.flops / cost.flops_per_s
                        if d <= 0:
                            cmd = proc.send(None) if cls is LCompute else self._then_wait(proc, cmd)
                            continue
                        proc.waiting = cmd
                        end = self.now + d
                        cpu.busy_s += d
                        cpu.compute_end = end
                        entry = ((end, next(seq), LGRANT, proc, None, proc.token) if cls is LCompute else
                                 (end, next(seq), _THEN_WAIT, proc, (cmd.time, end), proc.token))
                        if fired:
                            heapreplace(heap, entry)
                            fired = False
                        else:
                            heappush(heap, entry)
                        break
                    else:
                        cmd = slow_command(proc, cmd)
            except StopIteration as stop:
                self._finish(proc, "done", stop.value)
            except ChannelPoisoned as exc:
                self._finish(proc, "poisoned", None, exc)
            except _HaltSignal:
                if fired:
                    heappop(heap)
                halt, self._halt = self._halt, None
                return RunResult(StopReason.STOPPED, self.now, stopped_by=halt.process, message=halt.reason)
            except Exception as exc:
                if fired:
                    heappop(heap)
                self._finish(proc, "failed", None, exc)
                raise ProcessFailed(proc.name, self.now, exc) from exc
        # nothing can run and no event is pending
        if any(not p.daemon for p in self._live):
            report = self._deadlock_report()
            if trace is not None:
                trace.record(self.now, "deadlock", {"blocked": [b.name for b in report.blocked],
                                                    "cycle": [list(s) for s in report.cycle]})
            if strict:
                raise DeadlockError(report)
            return RunResult(StopReason.DEADLOCK, self.now, deadlock=report, message=str(report))
        if until is not None and until > self.now:
            self.now = float(until)
        return RunResult(StopReason.IDLE, self.now)

    def _fire_instant(self, t: float, heap: list, append: Any, trace: Any, wake: Any, cpu_wake: Any) -> None:
        """Release every event at time `t` (the clock reads `t`): wake processes, grant CPUs, call hops."""
        heappop, heappush, seq = heapq.heappop, heapq.heappush, self._seq
        while heap and heap[0][0] == t:
            _, _, kind, target, value, token = heappop(heap)
            if kind == _TIMER:
                if trace is not None:
                    trace.record(t, "timer", {"proc": target.name})
                cpu = target.cpu
                if cpu is None:
                    append((target, value))
                elif cpu.running is None:
                    # the CPU is free: grant it at once (the switch, then resume)
                    cpu.running = target
                    cpu.switches += 1
                    sw = cpu.cost.switch_s
                    if sw > 0:
                        cpu.busy_s += sw
                        heappush(heap, (t + sw, next(seq), _GRANT, target, value, target.token))
                    else:
                        append((target, value))
                elif target.priority >= cpu.running.priority:
                    cpu.queues[target.priority].append((target, value))   # _cpu_wake's queueing case
                else:
                    cpu_wake(cpu, target, value)
            elif kind == _GRANT:
                if token == target.token:
                    append((target, value))
            elif kind == _THEN_WAIT:
                if token == target.token:
                    # value: (time to wait until, end of burst)
                    if value[0] <= t:
                        append((target, value[1]))      # late: go on, keeping the CPU
                    else:
                        cpu = target.cpu
                        queues = cpu.queues
                        if queues[0] or queues[1]:
                            nxt = (queues[0] or queues[1]).popleft()
                            if nxt[1].__class__ is _Control or cpu.cost.switch_s <= 0:
                                cpu.running = None
                                cpu.compute_end = _NEG_INF
                                self._cpu_grant(cpu, *nxt)
                            else:
                                # _cpu_release then _cpu_grant, inlined: the switch, then resume
                                proc = nxt[0]
                                cpu.running = proc
                                cpu.compute_end = _NEG_INF
                                cpu.switches += 1
                                sw = cpu.cost.switch_s
                                cpu.busy_s += sw
                                heappush(heap, (t + sw, next(seq), _GRANT, proc, nxt[1], proc.token))
                        else:
                            cpu.running = None
                            cpu.compute_end = _NEG_INF
                        heappush(heap, (value[0], next(seq), _TIMER, target, value[1], 0))
            elif kind == _CALL:
                target(value)
            elif kind == _ALT_TIMER:
                if token == target.alt_token and target.alt is not None and not target.alt_woken:
                    if trace is not None:
                        trace.record(t, "timer", {"proc": target.name})
                    target.alt_woken = True
                    wake(target, _RESCAN)
            else:
                append((target, value))

    # ----- commands off the hot path ----------------------------------------------------------------

    def _slow_command(self, proc: Process, cmd: Any) -> Any:
        """Execute a command other than a memory read/write; return the next command, or None if blocked."""
        cls = cmd.__class__
        now = self.now
        if cls is Alt:
            return self._alt(proc, cmd)
        if cls is Wait or cls is Delay:
            t = cmd.time if cls is Wait else now + cmd.seconds
            if t <= now:
                return proc.send(None)
            self._push(t, _TIMER, proc, None)
            proc.waiting = cmd
            if proc.cpu is not None:
                self._cpu_release(proc.cpu)
            return None
        if cls is Compute or cls is ComputeThenWait:
            cost = proc.cpu.cost if proc.cpu is not None else _DEFAULT_COST
            d = cmd.seconds + cost.seconds(cmd.instructions, cmd.flops)
            then = cmd.time if cls is ComputeThenWait else None
            if d <= 0:
                return proc.send(None) if then is None else self._then_wait(proc, cmd)
            proc.waiting = cmd
            cpu = proc.cpu
            if cpu is None:
                if then is None:
                    self._push(now + d, _WAKE, proc, None)
                else:   # unplaced: no CPU to release, just wake at the later of the two times
                    self._push(max(now + d, then), _WAKE, proc, now + d)
            elif proc.priority == LOW and cpu.queues[HIGH]:
                # a high-priority process is waiting for this CPU: the burst starts after it
                cpu.queues[LOW].appendleft((proc, _Control("resume", d if then is None else (d, then))))
                self._cpu_release(cpu)
            else:
                cpu.busy_s += d
                cpu.compute_end = now + d
                if then is None:
                    self._push(now + d, _GRANT, proc, None, proc.token)
                else:
                    self._push(now + d, _THEN_WAIT, proc, (then, now + d), proc.token)
            return None
        if cls is RoutedWrite:
            return self._routed_write(proc, cmd)
        if cls is Par:
            names = cmd.names or tuple(f"{proc.name}.{i}" for i in range(len(cmd.generators)))
            children = tuple(self.spawn(g, n, proc.processor, proc.priority, proc.daemon)
                             for g, n in zip(cmd.generators, names))
            return self._join(proc, Join(children, False))
        if cls is Join:
            return self._join(proc, cmd)
        if cls is Halt:
            self._halt = _HaltRequest(proc.name, cmd.reason)
            proc.waiting = cmd
            self._ready.appendleft((proc, None))   # it keeps its CPU and resumes first next run
            raise _HaltSignal
        raise RuntimeModelError(f"process {proc.name!r} yielded {cmd!r}, which is not a kernel command "
                                f"(use ch.read(), ch.write(v), alt(...), after(t), delay(d), compute(...), "
                                f"par(...), join(p), halt())")

    def _then_wait(self, proc: Process, cmd: ComputeThenWait) -> Any:
        """The wait of a compute_then_after whose burst took no time (or has just ended)."""
        now = self.now
        if cmd.time <= now:
            return proc.send(now)
        self._push(cmd.time, _TIMER, proc, now)
        proc.waiting = cmd
        if proc.cpu is not None:
            self._cpu_release(proc.cpu)
        return None

    def _resume_control(self, proc: Process, ctl: _Control) -> Any:
        if ctl.kind == "throw":
            return proc.throw(ctl.payload)
        if ctl.kind == "fire":           # post() chose this ALT's guard: (index, value)
            return proc.send(ctl.payload)
        if ctl.kind == "rescan":
            cmd = proc.alt
            self._alt_withdraw(proc)
            proc.alt_start -= 1   # a rescan is the same ALT: it keeps its rotating start guard
            return self._alt(proc, cmd)
        raise AssertionError(f"unexpected control {ctl.kind}")

    def _offer(self, ch: Channel, writer: Process, value: Any) -> bool:
        """Writer `writer` waits at `ch` with `value` (no plain reader is waiting). Returns True if the
        channel is poisoned (the caller throws)."""
        if ch._poisoned:
            return True
        if ch._writer is not None:
            raise ChannelMisuse(f"{writer.name!r} writes channel {ch.name!r} while "
                                f"{ch._writer.name!r} is already writing it")
        ch._writer = writer
        ch._value = value
        r = ch._reader
        if r is not None and not r.alt_woken:   # an ALT is waiting on this channel: let it rescan
            r.alt_woken = True
            self._wake(r, _RESCAN)
        return False

    def _alt(self, proc: Process, cmd: Alt) -> Any:
        guards = cmd.guards
        n = len(guards)
        if cmd.pri or n < 2:
            order: Iterable[int] = range(n)
        else:
            start = proc.alt_start % n
            proc.alt_start = start + 1
            order = itertools.chain(range(start, n), range(start))
        now = self.now
        earliest, earliest_i = None, -1
        for i in order:
            g = guards[i]
            if not g.when:
                continue
            cls = g.__class__
            if cls is Input:
                ch = g.channel
                w = ch._writer
                if w is not None:
                    value = ch._value
                    ch._writer = None
                    ch._value = None
                    if self._ktrace is not None:
                        self._trace_comm(ch, w, proc, value)
                    self._wake(w, None)
                    return proc.send((i, value))
                if ch._poisoned:
                    return proc.throw(ChannelPoisoned(ch.name))
            elif cls is Timeout:
                if g.time <= now:
                    return proc.send((i, None))
                if earliest is None or g.time < earliest:
                    earliest, earliest_i = g.time, i
            elif cls is Skip:
                return proc.send((i, None))
            else:
                raise RuntimeModelError(f"process {proc.name!r}: ALT guard {g!r} is not Input, Timeout or Skip")
        # nothing ready: wait on every enabled input and the earliest timer
        for g in guards:
            if g.when and g.__class__ is Input:
                ch = g.channel
                if ch._reader is not None and ch._reader is not proc:
                    raise ChannelMisuse(f"{proc.name!r} ALTs on channel {ch.name!r} while "
                                        f"{ch._reader.name!r} is already reading it")
                ch._reader = proc
        proc.alt = cmd
        proc.alt_woken = False
        if earliest is not None:
            proc.alt_token += 1
            self._push(earliest, _ALT_TIMER, proc, earliest_i, proc.alt_token)
        proc.waiting = cmd
        if proc.cpu is not None:
            self._cpu_release(proc.cpu)
        return None

    def _alt_withdraw(self, proc: Process) -> None:
        """Take a woken ALT off every channel it was waiting on and cancel its timer."""
        for g in proc.alt.guards:
            if g.__class__ is Input and g.channel._reader is proc:
                g.channel._reader = None
        proc.alt = None
        proc.alt_woken = False
        proc.alt_token += 1

    def _join(self, proc: Process, cmd: Join) -> Any:
        running = [p for p in cmd.processes if p.state == "live"]
        if not running:
            return self._join_result(proc, cmd)
        proc.join_wait = [cmd, len(running)]
        for p in running:
            p.joiners.append(proc)
        proc.waiting = cmd
        if proc.cpu is not None:
            self._cpu_release(proc.cpu)
        return None

    def _join_result(self, proc: Process, cmd: Join) -> Any:
        poisoned = [p for p in cmd.processes if p.state == "poisoned"]
        if poisoned:
            return proc.throw(ChannelPoisoned(getattr(poisoned[0].error, "channel_name", poisoned[0].name)))
        results = [p.result for p in cmd.processes]
        return proc.send(results[0] if cmd.single else results)

    def _finish(self, proc: Process, state: str, result: Any, error: BaseException | None = None) -> None:
        proc.state = state
        proc.result = result
        proc.error = error
        self._live.pop(proc, None)
        if proc.cpu is not None and proc.cpu.running is proc:
            self._cpu_release(proc.cpu)
        if self._ktrace is not None:
            self._ktrace.record(self.now, "end", {"proc": proc.name, "state": state})
        for j in proc.joiners:
            j.join_wait[1] -= 1
            if j.join_wait[1] == 0:
                self._resume_joiner(j)
        proc.joiners = []
        if state == "poisoned":
            for ch in proc.channels:
                self.poison(ch)

    def _resume_joiner(self, j: Process) -> None:
        cmd = j.join_wait[0]
        poisoned = [p for p in cmd.processes if p.state == "poisoned"]
        if poisoned:
            name = getattr(poisoned[0].error, "channel_name", poisoned[0].name)
            self._wake(j, _Control("throw", ChannelPoisoned(name)))
        else:
            results = [p.result for p in cmd.processes]
            self._wake(j, results[0] if cmd.single else results)

    # ----- links ------------------------------------------------------------------------------------

    def _routed_write(self, proc: Process, cmd: RoutedWrite) -> Any:
        ch = cmd.channel
        if ch._poisoned:
            return proc.throw(ChannelPoisoned(ch.name))
        proc.waiting = cmd
        if proc.cpu is not None:
            self._cpu_release(proc.cpu)
        self._hop([ch, proc, cmd.value, payload_bytes(cmd.value), 0])
        return None

    def _hop(self, transit: list) -> None:
        """Book the next hop of a message in transit (store-and-forward) or deliver it at the end."""
        ch, writer, value, nbytes, k = transit
        if k == len(ch.route):
            self._arrive(ch, writer, value)
            return
        link = ch.route[k]
        start, end = link.book(self.now, nbytes)
        if self._ktrace is not None:
            self._ktrace.record(self.now, "link", {"chan": ch.name, "from": link.source, "to": link.target,
                                                  "bytes": nbytes, "start": start, "end": end})
        transit[4] = k + 1
        self._push(end, _CALL, self._hop, transit)

    def _arrive(self, ch: Channel, writer: Process, value: Any) -> None:
        """A routed message reached the reader's end: rendezvous as if the writer had just arrived."""
        r = ch._reader
        if r is not None and r.alt is None:
            ch._reader = None
            if self._ktrace is not None:
                self._trace_comm(ch, writer, r, value)
            self._wake(r, value)
            self._wake(writer, None)
        elif self._offer(ch, writer, value):
            self._wake(writer, _Control("throw", ChannelPoisoned(ch.name)))

    # ----- processors -------------------------------------------------------------------------------

    def _wake(self, proc: Process, value: Any) -> None:
        """Make `proc` runnable with resume `value`: at once if unplaced, else through its CPU."""
        if proc.cpu is None:
            self._ready.append((proc, value))
        else:
            self._cpu_wake(proc.cpu, proc, value)

    def _cpu_wake(self, cpu: Processor, proc: Process, value: Any) -> None:
        running = cpu.running
        if running is None:
            if value.__class__ is not _Control and cpu.cost.switch_s > 0:
                # _cpu_grant's common case, inlined: the switch, then resume
                cpu.running = proc
                cpu.switches += 1
                s = cpu.cost.switch_s
                cpu.busy_s += s
                heapq.heappush(self._heap, (self.now + s, next(self._seq), _GRANT, proc, value, proc.token))
            else:
                self._cpu_grant(cpu, proc, value)
        elif proc.priority < running.priority and cpu.compute_end > self.now:
            # high over low: preempt the low-priority compute burst, keep its remainder for later
            remaining = cpu.compute_end - self.now
            cpu.busy_s -= remaining
            running.token += 1
            then = running.waiting.time if running.waiting.__class__ is ComputeThenWait else None
            cpu.queues[LOW].appendleft((running, _Control("resume", remaining if then is None
                                                          else (remaining, then))))
            cpu.compute_end = _NEG_INF
            self._cpu_grant(cpu, proc, value)
        else:
            cpu.queues[proc.priority].append((proc, value))

    def _cpu_grant(self, cpu: Processor, proc: Process, value: Any) -> None:
        cpu.running = proc
        if value.__class__ is _Control and value.kind == "resume":
            d = value.payload
            if d.__class__ is tuple:        # the rest of a compute_then_after burst
                d, then = d
                end = self.now + d
                cpu.busy_s += d
                cpu.compute_end = end
                self._push(end, _THEN_WAIT, proc, (then, end), proc.token)
                return
            cpu.busy_s += d
            cpu.compute_end = self.now + d
            self._push(self.now + d, _GRANT, proc, None, proc.token)
            return
        cpu.switches += 1
        s = cpu.cost.switch_s
        if s > 0:
            cpu.busy_s += s
            heapq.heappush(self._heap, (self.now + s, next(self._seq), _GRANT, proc, value, proc.token))
        else:
            self._ready.append((proc, value))

    def _cpu_release(self, cpu: Processor) -> None:
        cpu.running = None
        cpu.compute_end = _NEG_INF
        high, low = cpu.queues
        if high:
            self._cpu_grant(cpu, *high.popleft())
        elif low:
            self._cpu_grant(cpu, *low.popleft())

    # ----- helpers ----------------------------------------------------------------------------------

    def _push(self, t: float, kind: int, target: Any, value: Any, token: int = 0) -> None:
        heapq.heappush(self._heap, (t, next(self._seq), kind, target, value, token))

    def _trace_comm(self, ch: Channel, writer: Process, reader: Process, value: Any) -> None:
        self._ktrace.record(self.now, "comm", {"chan": ch.name, "src": writer.name, "dst": reader.name,
                                              "value": value})

    def _deadlock_report(self) -> Deadlock:
        live = list(self._live)
        blocked: list[BlockedProcess] = []
        edges: dict[Process, list[tuple[str, str, Process]]] = {}
        for p in live:
            op, targets, chans = _describe_wait(p)
            blocked.append(BlockedProcess(p.name, p.processor, p.priority, op,
                                          tuple(c.name for c in chans) + tuple(q.name for q in targets),
                                          p.daemon))
            out = [("join", q.name, q) for q in targets if q.state == "live"]
            for ch in chans:
                out += [(op, ch.name, q) for q in live if q is not p and ch in q.channels]
            edges[p] = out
        return Deadlock(self.now, tuple(blocked), _find_cycle(live, edges))


def _describe_wait(p: Process) -> tuple[str, list[Process], list[Channel]]:
    cmd = p.waiting
    if isinstance(cmd, Read):
        return "read", [], [cmd.channel]
    if isinstance(cmd, Write):
        return "write", [], [cmd.channel]
    if isinstance(cmd, Alt):
        chans = [g.channel for g in cmd.guards if g.when and isinstance(g, Input)]
        return ("alt" if chans else "stop"), [], chans
    if isinstance(cmd, Join):
        return "join", [q for q in cmd.processes if q.state == "live"], []
    return type(cmd).__name__.lower(), [], []


def _find_cycle(order: list[Process], edges: dict) -> tuple[tuple[str, str, str], ...]:
    """The first wait-for cycle found by depth-first search from each process in spawn order."""
    for root in order:
        path: list[tuple[Process, str, str]] = []
        on_path: dict[Process, int] = {}

        def dfs(p: Process) -> tuple | None:
            on_path[p] = len(path)
            for op, label, q in edges.get(p, []):
                path.append((p, op, label))
                if q in on_path:
                    cyc = path[on_path[q]:]
                    return tuple((s[0].name, s[1], s[2]) for s in cyc)
                if q in edges and q not in visited:
                    visited.add(q)
                    found = dfs(q)
                    if found:
                        return found
                path.pop()
            del on_path[p]
            return None

        visited = {root}
        found = dfs(root)
        if found:
            return found
    return ()
