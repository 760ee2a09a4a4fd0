"""Check the properties on one run: invariants at every step boundary, bounded responses on the
trace's events, deadlock and runaway from the kernel.

Invariants (`never` / `always`) are evaluated on an agent's live mind with the interpreter's own
condition evaluator, at every boundary the explorer gives (each scheduling decision and the end of
each instant): a step of an agent runs in zero virtual time and at most one step of a transputer
runs in an instant, so every state an agent's mind is in between two of its steps is seen; states
inside one step (half a tick's work) are not states the agent is ever observed in.

A response property `respond A to REQUEST within T` is violated when A receives a REQUEST from S
at time t and sends no message to S by t + T (checked when the clock passes t + T; a request
whose deadline lies beyond the end of the explored run is not judged).

`send A to B every T` is violated when a time t > T passes with no message from A to B (or, to a
vehicle's `plant`, no command reaching its actuators) in (t - T, t]: from the start of the run,
the first must come by T and each next within T of the one before.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from aop.system_run import SYSTEM_TRACE_KINDS, CountingTrace

from .properties import Property


@dataclass(frozen=True)
class Violation:
    """A property that failed: which (`prop`, or None for deadlock/runaway/failure reports), when,
    and the readable `message`."""

    kind: str          # "never", "always", "respond", "deadlock", "runaway", "failed"
    time: float
    message: str
    prop: Property | None = None


class Monitor:
    """The property checker of one run."""

    def __init__(self, properties: list[Property]):
        self.invariants = [p for p in properties if p.kind in ("never", "always")]
        self.responses = [p for p in properties if p.kind == "respond"]
        self.periodic = [p for p in properties if p.kind == "send"]
        self.last_sent: dict[tuple[str, str], float] = {(p.agent, p.receiver): 0.0 for p in self.periodic}
        self.system: Any = None
        self.violation: Violation | None = None
        self.pending: list[tuple[float, str, str, str, str]] = []   # (deadline, agent, sender, msg id, prop)
        self._performative: dict[str, str] = {}      # msg id -> performative, from send events
        self._versions: dict[str, int] = {}

    def attach(self, system: Any) -> None:
        self.system = system

    # ----- trace events ----------------------------------------------------------------------
    def sent(self, sender: str, receiver: str, t: float) -> None:
        """Something went from `sender` to `receiver` at `t` (a message, or a command to the plant)."""
        if (sender, receiver) in self.last_sent:
            self.last_sent[(sender, receiver)] = t

    def observe(self, event: dict) -> None:
        kind = event["kind"]
        if self.periodic and kind == "send":
            msg = event["msg"]
            self.sent(msg["from"], msg["to"], event["t"])
        if not self.responses:
            return
        if kind == "send":
            msg = event["msg"]
            self._performative[msg["id"]] = msg["performative"]
            sender, to = msg["from"], msg["to"]
            if self.pending:
                self.pending = [p for p in self.pending if not (p[1] == sender and p[2] == to)]
        elif kind == "receive":
            perf = self._performative.get(event["id"])
            for prop in self.responses:
                if event["to"] == prop.agent and perf == prop.performative:
                    self.pending.append((event["t"] + prop.within_s, prop.agent, event["from"], event["id"],
                                         prop.describe()))

    # ----- boundaries ------------------------------------------------------------------------
    def check(self, now: float, force: bool = False) -> Violation | None:
        """Check invariants (of agents whose mind changed, or all with `force`) and overdue responses."""
        if self.violation is not None:
            return self.violation
        for deadline, agent, sender, ident, text in self.pending:
            if now > deadline:
                self.violation = Violation("respond", now, f"{text}: the request {ident} from {sender} "
                                           f"got no answer by t={deadline:.6g} s")
                return self.violation
        for prop in self.periodic:
            last = self.last_sent[(prop.agent, prop.receiver)]
            if now > last + prop.within_s:
                since = "the start of the run" if last == 0.0 else f"t={last:.6g} s"
                self.violation = Violation("send", now, f"{prop.describe()} is violated: nothing from "
                                           f"{since} to t={now:.6g} s", prop)
                return self.violation
        agents = self.system.agents
        for prop in self.invariants:
            agent = agents[prop.agent]
            mind = agent.interp.mind
            version = mind.beliefs.version + mind.commitments.version
            if not force and self._versions.get(prop.describe()) == version:
                continue
            self._versions[prop.describe()] = version
            holds = any(True for _ in prop.condition({}, agent.interp))
            if holds == (prop.kind == "never"):
                if prop.kind == "never":
                    solution = next(iter(prop.condition({}, agent.interp)))
                    shown = ", ".join(f"?{k} = {v!r}" for k, v in solution.items())
                    detail = f" ({shown})" if shown else ""
                else:
                    detail = ""
                self.violation = Violation(prop.kind, now, f"{prop.describe()} is violated at "
                                           f"t={now:.6g} s{detail}", prop)
                return self.violation
        return None

    def state(self) -> tuple:
        """What of the monitor a future verdict depends on (part of the pruning hash)."""
        return (tuple(sorted((d, a, s) for d, a, s, _, _ in self.pending)), tuple(sorted(self.last_sent.items())))


class MonitorTrace(CountingTrace):
    """A system run's trace (the same kinds and bytes) that also feeds the monitor."""

    def __init__(self, monitor: Monitor, stream: Any = None, keep: bool = False, kinds: frozenset = SYSTEM_TRACE_KINDS):
        super().__init__(stream=stream, keep=keep, kinds=kinds)
        self.monitor = monitor

    def record(self, t: float, kind: str, fields: dict) -> dict | None:  # type: ignore[override]
        event = super().record(t, kind, fields)
        if event is not None:
            self.monitor.observe(event)
        return event


__all__ = ["Monitor", "MonitorTrace", "Violation"]
