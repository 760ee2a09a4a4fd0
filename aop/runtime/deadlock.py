"""Partial deadlock: processes blocked on each other for ever while the rest of the system still runs.

The kernel reports a deadlock only when nothing can run and no timer is pending (`Kernel.run` →
`StopReason.DEADLOCK`). A closed-loop run always has a timer pending (the world clock), so two
processes each waiting to write to the other would never be reported there. `find_partial_deadlock`
looks at a kernel between runs (e.g. after `kernel.run(until=...)` returned) and finds them:

    from aop.runtime.deadlock import find_partial_deadlock
    kernel.run(until=10.0)
    report = find_partial_deadlock(kernel)      # a PartialDeadlock (a Deadlock) or None
    if report is not None:
        print(report)                           # the kernel's report format

The analysis (a wait-for graph over the kernel's own data, read only):

1. **Candidates**: live processes blocked on a channel (a read whose channel still names them as its
   reader, a write still offered, an ALT not yet woken with no enabled timer guard) or joining a live
   process. A process on a timer, computing, queued for its CPU, with a routed message still in
   transit, or woken and not yet resumed is never a candidate.
2. **Stuck for ever** (the greatest fixed point): a candidate stays stuck while every possible
   partner on every channel it waits on — the other live processes holding that channel among their
   ends (`Process.channels`: the generator's arguments or `spawn(channels=...)`) — is stuck too;
   dead processes are no partners. A joiner is stuck while some process it joins is stuck.
3. **Report**: a wait-for cycle among the stuck processes (process → channel → the process holding
   its other end → …) through at least one non-daemon process. Daemons (mail boxes, couriers, the
   agents' control modules and actions processes) may wait for ever, as for the kernel's own
   report: a cycle of daemons only is idle servers (an idle courier waits reading `give` from a
   port that has nothing to send), not a deadlock. A stuck process that reaches no cycle (e.g.
   waiting on a channel no known process holds) is not reported either: its partner may hold the
   channel where the kernel cannot see it (an object's attribute, a channel made after the spawn).

The report lists every stuck process that waits (directly or through others) on the cycle, in
spawn order, and the cycle starting at its first qualifying member.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from .channels import Alt, Input, Join, Read, Write
from .kernel import BlockedProcess, Deadlock, Kernel, Process

__all__ = ["PartialDeadlock", "find_partial_deadlock"]


@dataclass(frozen=True)
class PartialDeadlock(Deadlock):
    """A Deadlock found while other processes (and timers) can still run: `blocked` are the processes
    stuck for ever on each other, `cycle` the wait-for cycle that holds them."""

    def __str__(self) -> str:
        lines = super().__str__().splitlines()
        lines[0] = (f"partial deadlock at t={self.time!r} s: {len(self.blocked)} process(es) blocked for "
                    f"ever on each other while other processes still run")
        return "\n".join(lines)


def _blocked_on(p: Process) -> tuple[str, list] | None:
    """(operation, channels or joined processes) if `p` is blocked where only a channel partner or a
    joined process can release it, else None (timer, compute, CPU queue, pending wake, ...)."""
    cmd = p.waiting
    cls = cmd.__class__
    if cls is Read:
        ch = cmd.channel
        return ("read", [ch]) if ch._reader is p and p.alt is None else None
    if issubclass(cls, Write):                     # Write or RoutedWrite (in transit: not offered yet)
        ch = cmd.channel
        return ("write", [ch]) if ch._writer is p else None
    if cls is Alt:
        if p.alt is not cmd or p.alt_woken:
            return None
        chans = []
        for g in cmd.guards:
            if not g.when:
                continue
            if g.__class__ is not Input:           # an enabled Timeout (or Skip) guard releases it
                return None
            chans.append(g.channel)
        return ("alt" if chans else "stop", chans)
    if cls is Join:
        if not p.join_wait or p.join_wait[1] <= 0:
            return None
        running = [q for q in cmd.processes if q.state == "live"]
        return ("join", running) if running else None
    return None


def find_partial_deadlock(kernel: Kernel) -> PartialDeadlock | None:
    """A wait-for cycle of processes blocked for ever on each other's channels (see the module
    docstring), or None. Read only; call it between `kernel.run` calls, not from a process."""
    live = kernel.live_processes
    waits: dict[Process, tuple[str, list]] = {}
    for p in live:
        w = _blocked_on(p)
        if w is not None:
            waits[p] = w
    if not any(not p.daemon for p in waits):   # a cycle must hold a non-daemon: none is blocked
        return None
    holders: dict[Any, list[Process]] = {}
    for op, targets in waits.values():
        if op != "join":
            for ch in targets:
                holders[ch] = []
    for p in live:
        for ch in p.channels:
            if ch in holders:
                holders[ch].append(p)

    # who can release each candidate: per channel, its other holders; for a join, the joined
    sources: dict[Process, list[list[Process]]] = {}
    linked = False                        # some candidate's partner is a candidate: a cycle may exist
    for p, (op, targets) in waits.items():
        if op == "join":
            sources[p] = [targets]        # stuck while ANY of them is stuck
        else:
            sources[p] = [[q for q in holders[ch] if q is not p] for ch in targets]
        if not linked:
            linked = any(q in waits for partners in sources[p] for q in partners)
    if not linked:
        return None

    stuck = set(waits)
    changed = True
    while changed:
        changed = False
        for p in list(stuck):
            op = waits[p][0]
            if op == "join":
                free = not any(q in stuck for q in sources[p][0])
            else:
                free = any(q not in stuck for partners in sources[p] for q in partners)
            if free:
                stuck.discard(p)
                changed = True
    if not stuck:
        return None

    order = [p for p in live if p in stuck]
    edges: dict[Process, list[tuple[str, str, Process]]] = {}
    for p in order:
        op, targets = waits[p]
        if op == "join":
            edges[p] = [("join", q.name, q) for q in targets if q in stuck]
        else:
            edges[p] = [(op, ch.name, q) for ch, partners in zip(targets, sources[p])
                        for q in partners if q in stuck]
    cycle = _cycle_through_non_daemon(order, edges)
    if cycle is None:
        return None
    on_cycle = {step[0] for step in cycle}
    involved = _reaching(order, edges, on_cycle)
    blocked = []
    for p in order:
        if p not in involved:
            continue
        op, targets = waits[p]
        blocked.append(BlockedProcess(p.name, p.processor, p.priority, op,
                                      tuple(t.name for t in targets), p.daemon))
    return PartialDeadlock(kernel.now, tuple(blocked),
                           tuple((p.name, op, label) for p, op, label in cycle))


def _cycle_through_non_daemon(order: list[Process], edges: dict) -> list | None:
    """The shortest wait-for cycle through the first non-daemon process (spawn order) that lies on
    one; steps are (process, operation, label)."""
    for root in order:
        if root.daemon:
            continue
        # breadth-first search from root back to root
        parent: dict[Process, tuple[Process, str, str]] = {}
        queue = deque([root])
        seen = {root}
        while queue:
            p = queue.popleft()
            for op, label, q in edges[p]:
                if q is root:
                    steps = [(p, op, label)]
                    while p is not root:
                        prev = parent[p]
                        steps.append(prev)
                        p = prev[0]
                    steps.reverse()
                    return steps
                if q not in seen:
                    seen.add(q)
                    parent[q] = (p, op, label)
                    queue.append(q)
    return None


def _reaching(order: list[Process], edges: dict, targets: set) -> set:
    """The processes of `order` with a wait-for path into `targets` (the targets included)."""
    reverse: dict[Process, list[Process]] = {p: [] for p in order}
    for p in order:
        for _, _, q in edges[p]:
            reverse[q].append(p)
    found = set(targets)
    queue = deque(targets)
    while queue:
        q = queue.popleft()
        for p in reverse[q]:
            if p not in found:
                found.add(p)
                queue.append(p)
    return found
