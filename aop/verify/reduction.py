"""The partial-order reduction: at a READY decision, the options whose order must be explored.

Independence used (docs/verification.md gives the argument in full). When several processes are
ready at one instant, each placed one holds its transputer's CPU, so there is at most one per
transputer; a step (the process resumed until it blocks) runs in zero virtual time and, because
every CPU grant costs a process switch (`switch_s` > 0), no other process of that transputer runs
in the same instant. A step of a process of agent X can therefore touch only the state of X's
transputer and, through its mail box, the transputers of X's peers on the message bus (taken
conservatively: a send books X's own outgoing link and lands later, by a kernel event):

    F(X) = {transputer(X)} | {transputer(Y) for Y in bus.peers(X)}

A process is X's when its name is X's (`X.control`, `X.mailbox`, `X.actions`, `X.doorbell`,
`X->Y.courier`); any other (an external port's bench or courier, the end-of-run timer) may touch
anything. Two options with disjoint footprints commute: both orders reach the same state at the
end of the instant (up to the kernel's event sequence numbers and the trace's line order). The set
explored is the closure of option 0 under "footprints intersect": a persistent set.
"""

from __future__ import annotations

from typing import Any

ALL = None     # a footprint that may touch anything

LOCAL_ROLES = frozenset({"control", "actions", "doorbell", "port.handover", "courier"})
"""Processes of an agent whose steps touch only its own transputer: the control module and the
actions process talk to their mail box over memory channels, and a send books the first link of
its route, which leaves their own transputer, the message landing at a later instant (a link
transfer takes time) by a kernel event; the doorbell and port hand-over are rung by the kernel
for the control module. ("courier" names the processes of the old message path, which carried
a message over the route; none are made now.) The mail box keeps the agent's whole F(X)."""


class Footprints:
    """The footprint of each agent's processes in a built system (aop.runtime.system.System)."""

    def __init__(self, system: Any):
        kernel = system.kernel
        self.sound = bool(kernel.processors) and all(cpu.cost.switch_s > 0 for cpu in kernel.processors.values())
        bus = system.bus
        # A send (aop.runtime.abcm) books the first link of its route, which leaves the sender's
        # own transputer, and the message lands at a later instant (a link transfer takes time)
        # by a kernel event, not by a process step; a send to an agent of the same transputer lands
        # at once there. So the control module's and actions process's steps stay on their own
        # transputer, with couriers (the old message path) or without them.
        self.local_roles = LOCAL_ROLES
        self.by_agent: dict[str, frozenset | None] = {}
        self.home: dict[str, frozenset] = {}
        places = {name: agent.processor for name, agent in system.agents.items()}
        for name in system.agents:
            peers = bus.peers(name)
            self.home[name] = frozenset({places[name]})
            if places[name] is None or any(places.get(p) is None for p in peers):
                self.by_agent[name] = ALL       # talks to an external port or is unplaced itself
            else:
                self.by_agent[name] = frozenset({places[name], *(places[p] for p in peers)})

    def of(self, process_name: str) -> frozenset | None:
        head, _, role = process_name.partition(".")
        if "->" in head:
            head = head.split("->", 1)[0]
        wide = self.by_agent.get(head, ALL)
        if wide is not ALL and role in self.local_roles:
            return self.home[head]
        return wide

    def persistent_set(self, kernel: Any, procs: list) -> tuple[int, ...]:
        """The options to explore among the ready `procs`: the closure of option 0."""
        n = len(procs)
        if not self.sound:
            return tuple(range(n))
        prints = [self.of(p.name) for p in procs]
        chosen = [0]
        if prints[0] is ALL:
            return tuple(range(n))
        touched = set(prints[0])
        grew = True
        while grew:
            grew = False
            for i in range(n):
                if i in chosen:
                    continue
                fp = prints[i]
                if fp is ALL:
                    return tuple(range(n))
                if touched & fp:
                    chosen.append(i)
                    touched |= fp
                    grew = True
        return tuple(sorted(chosen))


__all__ = ["ALL", "Footprints"]
