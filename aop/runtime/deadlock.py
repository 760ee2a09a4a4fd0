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

**Mutual waits** (`NowWaits`, one per MessageBus as `bus.now_waits`). A now-type send waits on a
timer as well as on the reply, so agents waiting on each other are never stuck for ever and the
analysis above cannot see them: two agents each asking the other with `now timeout T` both wait the
whole T and both time out, whatever T is, since an agent waiting for a reply carries out nothing
else (its answer to the other would be its next action). `NowWaits` keeps, for every agent in a
now-type wait, the agent it waits on and the message; when an agent starts waiting it follows that
chain, and if the chain comes back to it — every agent of the cycle waits on the next, and none of
those messages has been answered yet (an answer already sent will arrive) — the wait can only end
in timeouts: a `MutualWait` report (a Deadlock), traced as a `mutual_wait` event, kept as
`now_waits.found` (the first one), and the asking process yields `halt()` so that `Kernel.run`
returns at that instant. The runners turn it into the deadlock exit (docs/faults.md).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from .channels import Alt, Input, Join, Read, Write
from .kernel import LOW, BlockedProcess, Deadlock, Kernel, Process, RunResult, StopReason

__all__ = ["PartialDeadlock", "find_partial_deadlock", "MutualWait", "NowWaits", "stuck_after_run"]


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


@dataclass(frozen=True)
class MutualWait(Deadlock):
    """Agents each waiting in a now-type send for the next one's reply (the last for the first's):
    every wait of the cycle can only time out. `waits` holds one (agent, receiver, message id,
    deadline) per agent of the cycle, in cycle order starting at the agent whose wait closed it."""

    waits: tuple[tuple[str, str, str, float], ...] = ()

    def __str__(self) -> str:
        n = len(self.waits)
        lines = [f"mutual wait at t={self.time!r} s: {n} agent(s) each waiting in a now-type send for "
                 f"the next one's reply; none can answer before its own wait times out"]
        width = max(len(a) for a, _, _, _ in self.waits)
        for agent, receiver, msg_id, deadline in self.waits:
            lines.append(f"  {agent:<{width}}  waits for {receiver}'s reply to {msg_id} "
                         f"(times out at t={deadline!r} s)")
        text = "".join(f"{a} --now {m!r}--> " for a, _, m, _ in self.waits) + self.waits[0][0]
        lines.append(f"wait-for cycle: {text}")
        return "\n".join(lines)


class NowWaits:
    """Who waits on whom in a now-type send, on one message bus; finds a mutual wait as it closes.

    AgentPort.ask calls `begin` before its message leaves, `check` once it has left (and yields
    halt() when that returns a report) and `end` when the wait is over; AgentPort.reply calls
    `answered`. A port's wait is taken as its agent's: the interpreter guarantees that an agent
    waiting in a now-type send sends nothing else (a Python user of AgentPort answering from a
    second process while the first waits would be reported). Future-type waits are not followed.
    Cost: a dict update per now-type send and a walk no longer than the number of agents."""

    def __init__(self, kernel: Kernel):
        self.kernel = kernel
        # agent -> (receiver, msg id, deadline, the waiting agent's mail-box port)
        self._waits: dict[str, tuple[str, str, float, Any]] = {}
        self._answered: set[str] = set()                       # awaited ids whose reply was sent
        self.found: MutualWait | None = None                   # the first mutual wait seen

    def begin(self, agent: str, receiver: str, msg_id: str, port: Any = None) -> None:
        """`agent` is about to send `msg_id` to `receiver` and wait for the reply (registered before
        the message leaves, so that an answer sent at once is seen by `answered`). `port`: the
        agent's AgentPort, whose `dead` flag says its processor was killed."""
        self._waits[agent] = (receiver, msg_id, float("inf"), port)

    def check(self, agent: str, deadline: float) -> MutualWait | None:
        """`agent` now waits until `deadline`; the report if its wait closes a cycle of waiting
        agents (traced, and kept as `found` if it is the first), else None."""
        waits = self._waits
        receiver, msg_id, _, port = waits[agent]
        waits[agent] = (receiver, msg_id, deadline, port)
        chain = [agent]
        at = agent
        while True:
            receiver, msg_id, _, port = waits[at]
            if msg_id in self._answered:      # its answer is on its way: this wait will end
                return None
            if port is not None and port.dead:
                return None                   # a killed agent: not a wait of the living
            if receiver == agent:
                break
            if receiver not in waits or receiver in chain:
                return None                   # the chain ends, or loops without this agent
            chain.append(receiver)
            at = receiver
        steps = tuple((a, waits[a][0], waits[a][1], waits[a][2]) for a in chain)
        report = self._report(steps, [waits[a][3] for a in chain])
        trace = self.kernel.trace
        if trace is not None:
            trace.emit("mutual_wait", agents=[a for a, _, _, _ in steps], msgs=[m for _, _, m, _ in steps],
                       deadlines=[d for _, _, _, d in steps])
        if self.found is None:
            self.found = report
        return report

    def end(self, agent: str) -> None:
        """`agent`'s now-type wait is over (the reply came, or the timeout)."""
        entry = self._waits.pop(agent, None)
        if entry is not None:
            self._answered.discard(entry[1])

    def answered(self, msg_id: str) -> None:
        """A reply to `msg_id` was sent: whoever waits for it will be released."""
        for _, awaited, _, _ in self._waits.values():
            if awaited == msg_id:
                self._answered.add(msg_id)
                return

    def _report(self, steps: tuple, ports: list[Any]) -> MutualWait:
        blocked = tuple(BlockedProcess(a, p.processor if p else None, LOW, "now-wait", (r,), False)
                        for (a, r, _, _), p in zip(steps, ports))
        cycle = tuple((a, "now", m) for a, _, m, _ in steps)
        return MutualWait(self.kernel.now, blocked, cycle, steps)


def stuck_after_run(kernel: Kernel, result: RunResult, now_waits: NowWaits | None) -> Deadlock | None:
    """What a runner checks after each `kernel.run` slice: the kernel's own deadlock, a mutual wait
    of agents (`now_waits.found`), or a partial deadlock (find_partial_deadlock); None if none."""
    if result.reason is StopReason.DEADLOCK:
        return result.deadlock
    if now_waits is not None and now_waits.found is not None:
        return now_waits.found
    return find_partial_deadlock(kernel)
