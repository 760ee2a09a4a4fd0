"""Dynamic partial-order reduction with sleep sets (Flanagan and Godefroid, POPL 2005; Godefroid,
LNCS 1032, 1996), over the steps a run actually executes.

A *step* is a process resumed until it blocks (the kernel sets `Kernel.current` at each resumption).
`StepRecorder` watches a built kernel and records, for each step, the process, the virtual time, the
READY decision that picked it (if one did) and its *footprint*, learnt from what the step did:

- its transputer ("cpu", name): every step on one transputer may touch that transputer's memory (the
  agent's mail box queues, mind, CPU queue), so two steps there are always dependent;
- every channel it operated on ("ch", name), the channel it was blocked on when resumed, and for a
  routed channel every link of the route ("link", source, target): the only way a placed process
  reaches another transputer is a channel (docs/runtime.md);
- an unplaced process (the sea, an external port, a fault, the end-of-run timer) may touch anything:
  its footprint is ALL.
When an agent system has no courier processes (messages delivered straight into the receiver's mail
box), an agent's step also gets the transputers of its bus peers, as the static reduction assumes.

Two steps are dependent when their footprints intersect. After each run the races of its step
sequence are found with vector clocks (happens-before = the transitive closure of dependence and
process order): for step j of process p, the last earlier step i of another process that is
dependent with j, at the same instant (steps at different instants are never co-enabled: time only
grows and the instant a process becomes ready is set by its happens-before past), and not
happening-before p's previous step. At the READY decision that picked i, p is added to the backtrack
set if it was ready there, else every option is. Sleep sets: after option a of a decision is
explored, a sibling branch starts with a asleep, with the footprint a's step had there, and a wakes
when a dependent step runs; a run whose every ready process is asleep stops (all its continuations
are explored elsewhere). State hashing is not combined with this search: pruning a run would hide the
races of its continuation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

ALL = None     # the footprint of a step that may touch anything


def dependent(a: frozenset | None, b: frozenset | None) -> bool:
    """Whether two steps' footprints conflict (ALL conflicts with everything)."""
    return a is None or b is None or not a.isdisjoint(b)


@dataclass
class Step:
    """One executed step: its process, time, the READY decision index that picked it (None when it
    was the only process ready), and its footprint (the set of tokens it touched, or ALL)."""

    proc: str
    t: float
    frame: int | None
    tokens: set | None = field(default_factory=set)

    @property
    def footprint(self) -> frozenset | None:
        return None if self.tokens is None else frozenset(self.tokens)


def _channel_tokens(ch: Any) -> list:
    out = [("ch", ch.name)]
    for hop in getattr(ch, "route", ()) or ():
        out.append(("link", hop.source, hop.target))
    return out


def _command_channels(cmd: Any) -> list:
    if cmd is None:
        return []
    ch = getattr(cmd, "channel", None)
    if ch is not None:
        return [ch]
    guards = getattr(cmd, "guards", None)
    if guards:
        return [g.channel for g in guards if getattr(g, "channel", None) is not None]
    return []


class StepRecorder:
    """Records the steps of one run on `kernel` (see the module docstring). `frame_of_next` is set by
    the controller at a READY decision: the next step is that decision's pick."""

    def __init__(self, kernel: Any, system: Any, bus_peers_wide: bool):
        self.steps: list[Step] = []
        self.flushed = 0                # steps already passed to on_step
        self.pending_frame: int | None = None
        self.kernel = kernel
        self.on_step = None             # called with each finished step (the sleep set's wake-ups)
        # an agent's extra footprint when messages go straight into mail boxes (no couriers)
        self.extra: dict[str, frozenset] = {}
        if bus_peers_wide:
            places = {name: agent.processor for name, agent in system.agents.items()}
            nodes = _node_names(kernel)
            for name in system.agents:
                peers = system.bus.peers(name)
                self.extra[name] = frozenset(("cpu", nodes(places.get(p))) for p in peers if places.get(p))
        for proc in kernel.live_processes:
            self._wrap(proc)
        recorder = self
        base = type(kernel)

        class Recording(base):          # the same kernel, told of every resumption and spawn
            @property
            def current(self):
                return self.__dict__.get("_verify_current")

            @current.setter
            def current(self, proc):
                self.__dict__["_verify_current"] = proc
                if proc is not None:
                    recorder._begin(proc)

            def spawn(self, *args, **kwargs):
                proc = base.spawn(self, *args, **kwargs)
                recorder._wrap(proc)
                return proc

        kernel.__dict__["_verify_current"] = kernel.__dict__.pop("current", None)
        kernel.__class__ = Recording

    def _wrap(self, proc: Any) -> None:
        send, throw = proc.send, proc.throw

        def recording_send(value, send=send):
            cmd = send(value)
            self._touch(cmd)
            return cmd

        def recording_throw(*exc, throw=throw):
            cmd = throw(*exc)
            self._touch(cmd)
            return cmd
        proc.send, proc.throw = recording_send, recording_throw

    def flush(self) -> None:
        """Pass the finished steps to `on_step` (between steps: at a READY decision, at a resumption)."""
        if self.on_step is not None:
            while self.flushed < len(self.steps):
                self.on_step(self.steps[self.flushed])
                self.flushed += 1
        else:
            self.flushed = len(self.steps)

    def _begin(self, proc: Any) -> None:
        self.flush()
        cpu = proc.cpu
        step = Step(proc.name, float(self.kernel.now), self.pending_frame, None if cpu is None else {("cpu", cpu.name)})
        self.pending_frame = None
        if step.tokens is not None:
            head = proc.name.partition(".")[0].split("->", 1)[0]
            step.tokens |= self.extra.get(head, frozenset())
            for ch in _command_channels(proc.waiting):
                step.tokens.update(_channel_tokens(ch))
        self.steps.append(step)

    def _touch(self, cmd: Any) -> None:
        step = self.steps[-1] if self.steps else None
        if step is None or step.tokens is None:
            return
        for ch in _command_channels(cmd):
            step.tokens.update(_channel_tokens(ch))



def _node_names(kernel: Any):
    network = kernel.network

    def node(place: str | None) -> str | None:
        if place is None:
            return None
        if place in kernel.processors:
            return place
        try:
            return network.node_of(place) if network is not None else place
        except Exception:                       # an unknown place: its own name
            return place
    return node


def has_couriers(kernel: Any) -> bool:
    """Whether the message bus delivers through courier processes (`A->B.courier`)."""
    return any(p.name.endswith(".courier") for p in kernel.live_processes)


@dataclass
class Frame:
    """One decision on the current path of the search: its kind and options, the pick taken, the
    options still to explore (`backtrack`), those explored (`done`) with the footprint of the step
    each took from here (READY only), and the sleep set on entry (process name -> footprint)."""

    kind: str
    n: int
    options: tuple[str, ...]
    pick: int
    backtrack: set = field(default_factory=set)
    done: set = field(default_factory=set)
    done_prints: dict = field(default_factory=dict)
    sleep: dict = field(default_factory=dict)


def races(steps: list[Step], frames: list) -> None:
    """Add to the frames' backtrack sets the reversals of the races among `steps` (F&G 2005, Fig. 4).

    Only steps of one instant can race, and a happens-before chain between two steps of an instant
    runs through steps of that instant, so the vector clocks start afresh at each instant."""
    start = 0
    while start < len(steps):
        end = start
        while end < len(steps) and steps[end].t == steps[start].t:
            end += 1
        _instant_races(steps, start, end, frames)
        start = end


def _instant_races(steps: list[Step], start: int, end: int, frames: list) -> None:
    clocks: dict[int, dict] = {}       # step index -> its vector clock (process -> latest step hb it)
    last_of: dict[str, int] = {}       # process -> its latest step of the instant
    prints = {j: steps[j].footprint for j in range(start, end)}
    for j in range(start, end):
        step = steps[j]
        p = step.proc
        before = clocks[last_of[p]] if p in last_of else {}
        clock = dict(before)
        race = None
        for i in range(j - 1, start - 1, -1):
            other = steps[i]
            if other.proc == p or not dependent(prints[i], prints[j]):
                continue
            if race is None and before.get(other.proc, -1) < i:
                race = i
            _join(clock, clocks[i])
        clock[p] = j
        clocks[j] = clock
        last_of[p] = j
        if race is not None and steps[race].frame is not None:
            frame = frames[steps[race].frame]
            chosen = [k for k, name in enumerate(frame.options) if name == p]
            frame.backtrack.update(chosen if chosen else range(frame.n))


def _join(into: dict, other: dict) -> None:
    for k, v in other.items():
        if into.get(k, -1) < v:
            into[k] = v


__all__ = ["ALL", "Frame", "Step", "StepRecorder", "dependent", "has_couriers", "races"]
