"""Channels and the commands a process yields to the kernel.

A process is a generator; it talks to the kernel by yielding one of these commands and receives the
result as the value of the `yield`:

    value = yield ch.read()            # input: blocks until a writer offers a value
    yield ch.write(value)              # output: blocks until a reader has taken the value
    i, value = yield alt(g0, g1, ...)  # ALT: first ready guard, fair (rotating start); value for inputs
    i, value = yield pri_alt(...)      # PRI ALT: first ready guard in the order given
    yield after(t)                     # timer: wait until virtual time t (occam `tim ? AFTER t`)
    yield delay(d)                     # timer: wait d seconds
    yield compute(seconds=..., instructions=..., flops=...)   # hold the CPU for that long
    end = yield compute_then_after(t, instructions=...)       # compute, then wait until t (one command)
    results = yield par(gen_a, gen_b)  # PAR: run generators as child processes, wait for all
    result = yield join(process)       # wait for a spawned process to end; its return value
    yield halt("reason")               # stop Kernel.run; the process resumes on the next run

Guards for ALT: `Input(ch, when=True)` (or `ch.guard(when)`), `Timeout(t, when=True)` (ready once
virtual time ≥ t), `Skip(when=True)` (always ready). `when` is the occam boolean pre-condition: a guard
whose `when` is false is ignored.

Channels are point-to-point and synchronous (occam rendezvous): one reader, one writer at a time.
Create them with `Kernel.channel(name, src=..., dst=...)`; a channel between two processors is routed
over the links and its writes pay the link transfer (see links.py).
"""

from __future__ import annotations

from typing import Any, Generator, Iterable


class Read:
    """Command: input from `channel`. Each channel owns one Read (it has no per-call state)."""

    __slots__ = ("channel",)

    def __init__(self, channel: "Channel"):
        self.channel = channel


class Write:
    """Command: output `value` on a memory `channel`."""

    __slots__ = ("channel", "value")

    def __init__(self, channel: "Channel", value: Any):
        self.channel = channel
        self.value = value


class RoutedWrite(Write):
    """Command: output `value` on a channel that crosses links (transfer time charged per hop)."""

    __slots__ = ()


class Alt:
    """Command: ALT (`pri=False`, fair) or PRI ALT (`pri=True`) over `guards`."""

    __slots__ = ("guards", "pri")

    def __init__(self, guards: tuple, pri: bool):
        self.guards = guards
        self.pri = pri


class Wait:
    """Command: wait until virtual time `time` (absolute)."""

    __slots__ = ("time",)

    def __init__(self, time: float):
        self.time = time


class Delay:
    """Command: wait `seconds` from now."""

    __slots__ = ("seconds",)

    def __init__(self, seconds: float):
        self.seconds = seconds


class Compute:
    """Command: occupy the process's CPU for `seconds` plus the cost of `instructions` and `flops`."""

    __slots__ = ("seconds", "instructions", "flops")

    def __init__(self, seconds: float, instructions: float, flops: float):
        self.seconds = seconds
        self.instructions = instructions
        self.flops = flops


class ComputeThenWait(Compute):
    """Command: `Compute`, then wait until virtual time `time` (absolute) — one command, so the kernel
    releases the CPU and arms the timer at the end of the burst without resuming the process."""

    __slots__ = ("time",)

    def __init__(self, seconds: float, instructions: float, flops: float, time: float):
        self.seconds = seconds             # Compute's fields, set here (one call per periodic tick)
        self.instructions = instructions
        self.flops = flops
        self.time = time


class Par:
    """Command: run `generators` as child processes (same processor and priority) and wait for all."""

    __slots__ = ("generators", "names")

    def __init__(self, generators: tuple, names: tuple | None):
        self.generators = generators
        self.names = names


class Join:
    """Command: wait until every process of `processes` has ended."""

    __slots__ = ("processes", "single")

    def __init__(self, processes: tuple, single: bool):
        self.processes = processes
        self.single = single


class Halt:
    """Command: stop `Kernel.run` with reason STOPPED."""

    __slots__ = ("reason",)

    def __init__(self, reason: str):
        self.reason = reason


# ----- guards ---------------------------------------------------------------------------------------

class Input:
    """ALT guard: ready when a writer is offering on `channel`; the ALT then performs the input."""

    __slots__ = ("channel", "when")

    def __init__(self, channel: "Channel", when: bool = True):
        self.channel = channel
        self.when = when


class Timeout:
    """ALT guard: ready once virtual time has reached `time` (absolute, like occam `tim ? AFTER t`)."""

    __slots__ = ("time", "when")

    def __init__(self, time: float, when: bool = True):
        self.time = time
        self.when = when


class Skip:
    """ALT guard: always ready (occam SKIP guard)."""

    __slots__ = ("when",)

    def __init__(self, when: bool = True):
        self.when = when


# ----- channels --------------------------------------------------------------------------------------

class Channel:
    """A synchronous point-to-point channel in one processor's memory (no transfer cost).

    `_reader` / `_writer` hold the process waiting at each end (the reader may be an ALT); a value
    offered by a waiting writer is in `_value`.
    """

    __slots__ = ("name", "kernel", "_reader", "_writer", "_value", "_poisoned", "_read", "route",
                 "__weakref__")

    def __init__(self, name: str, kernel: Any = None):
        self.name = name
        self.kernel = kernel
        self._reader = None
        self._writer = None
        self._value = None
        self._poisoned = False
        self._read = Read(self)
        self.route: tuple = ()

    def read(self) -> Read:
        """The input command: `value = yield ch.read()`."""
        return self._read

    def write(self, value: Any) -> Write:
        """The output command: `yield ch.write(value)`."""
        return Write(self, value)

    def guard(self, when: bool = True) -> Input:
        """An ALT input guard on this channel with boolean pre-condition `when`."""
        return Input(self, when)

    def poison(self) -> None:
        """Poison the channel: every process blocked on it or touching it later gets ChannelPoisoned."""
        self.kernel.poison(self)

    @property
    def poisoned(self) -> bool:
        """True once the channel has been poisoned."""
        return self._poisoned

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class RoutedChannel(Channel):
    """A channel whose ends are on different processors; `route` is the LinkDirection of each hop.

    A write blocks the writer until the reader takes the value; the value reaches the reader's end
    only after crossing every hop (store-and-forward).
    """

    __slots__ = ()

    def write(self, value: Any) -> RoutedWrite:
        return RoutedWrite(self, value)


# ----- command constructors -----------------------------------------------------------------------------

def alt(*guards: Input | Timeout | Skip) -> Alt:
    """ALT: wait for the first ready guard; ties go round-robin (each process rotates its start guard).

    The result is `(index, value)`: the index of the chosen guard in `guards` and, for an input guard,
    the value read (None for timer and skip guards). With no guard enabled it waits forever (occam STOP).
    """
    return Alt(guards, False)


def pri_alt(*guards: Input | Timeout | Skip) -> Alt:
    """PRI ALT: like `alt`, but among ready guards the earliest in `guards` always wins."""
    return Alt(guards, True)


def after(time: float) -> Wait:
    """Timer: wait until virtual time `time` (returns at once if it has passed)."""
    return Wait(time)


class _Delays(dict):
    """Delay commands by duration: a periodic process yields the same one each tick (commands are
    immutable, so equal durations share one). A miss makes it; past 1024 durations the cache starts
    again."""

    def __missing__(self, seconds: float) -> Delay:
        if len(self) >= 1024:
            self.clear()
        cmd = self[seconds] = Delay(seconds)
        return cmd


_DELAYS = _Delays()

delay = _DELAYS.__getitem__
"""`delay(seconds)`: timer, wait `seconds` of virtual time; returns a `Delay` command. It is the
cache's own lookup (a C call, no Python frame: the hot path of every periodic process)."""


def compute(seconds: float = 0.0, instructions: float = 0.0, flops: float = 0.0) -> Compute:
    """Charge CPU time: `seconds` plus instructions and flops priced by the processor's cost table.

    On a processor the process holds the CPU for that long (others placed there wait); a process not
    placed on any processor just lets that much virtual time pass (priced with the T800 table).
    """
    if seconds < 0 or instructions < 0 or flops < 0:
        raise ValueError("compute() needs non-negative amounts")
    return Compute(seconds, instructions, flops)


def compute_then_after(time: float, seconds: float = 0.0, instructions: float = 0.0,
                       flops: float = 0.0) -> ComputeThenWait:
    """`compute(...)` then `after(time)` in one command; the result is the virtual time the burst ended.

    Timing is exactly that of the two commands in a row: the burst holds the CPU (preemptible as any
    burst); if it ends before `time`, the CPU is released then and the process is woken at `time`
    (paying its switch), otherwise it goes on at the end of the burst, keeping the CPU. The saving is
    one resumption of the generator per tick of a periodic process.
    """
    if seconds < 0 or instructions < 0 or flops < 0:
        raise ValueError("compute_then_after() needs non-negative amounts")
    return ComputeThenWait(seconds, instructions, flops, time)


def par(*generators: Generator, names: Iterable[str] | None = None) -> Par:
    """PAR: run the generators as child processes on the caller's processor and priority; the result
    is the list of their return values. If any child ended by poison, ChannelPoisoned is raised in
    the parent once all have ended."""
    return Par(generators, tuple(names) if names is not None else None)


def join(*processes: Any) -> Join:
    """Wait until the processes have ended; the result is the return value (one process) or a list."""
    return Join(processes, len(processes) == 1)


def halt(reason: str = "halted") -> Halt:
    """Stop `Kernel.run` (reason STOPPED, `stopped_by` = this process)."""
    return Halt(reason)
