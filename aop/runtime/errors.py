"""Exceptions raised by the kernel, the topology and ABCM/1 messaging.

Every error carries a human message that names the offending item and, where it helps, says what to
change; the structured fields are there for code that wants to react to the error.
"""

from __future__ import annotations

from typing import Any


class RuntimeModelError(Exception):
    """Base class of every error raised by aop.runtime."""


class TopologyError(RuntimeModelError):
    """A bad network description: unknown node, too many links, duplicate or self link, bad field.

    `item` names the offending processor, link or placement entry.
    """

    def __init__(self, message: str, item: Any = None):
        super().__init__(message)
        self.item = item


class NoRouteError(TopologyError):
    """Two processors (or the agents placed on them) must talk but no chain of links joins them."""

    def __init__(self, message: str, source: str, destination: str):
        super().__init__(message, item=(source, destination))
        self.source = source
        self.destination = destination


class ChannelPoisoned(RuntimeModelError):
    """Raised inside a process that touches a poisoned channel (or joins a process that died of poison).

    A process that lets it propagate ends cleanly (state "poisoned") and the kernel poisons the
    channels it was given as arguments, so a whole network shuts down.
    """

    def __init__(self, channel_name: str):
        super().__init__(f"channel {channel_name!r} is poisoned")
        self.channel_name = channel_name


class ChannelMisuse(RuntimeModelError):
    """A channel used against occam rules: a second reader or writer at once on a point-to-point channel."""


class ProcessFailed(RuntimeModelError):
    """A process raised an exception other than ChannelPoisoned; `Kernel.run` stops and raises this.

    The original exception is `__cause__` and `original`.
    """

    def __init__(self, process_name: str, time: float, original: BaseException):
        super().__init__(f"process {process_name!r} failed at t={time!r} s: "
                         f"{type(original).__name__}: {original}")
        self.process_name = process_name
        self.time = time
        self.original = original


class DeadlockError(RuntimeModelError):
    """Raised by `Kernel.run(strict=True)` (or `RunResult.check()`) on deadlock; `deadlock` holds the report."""

    def __init__(self, deadlock: Any):
        super().__init__(str(deadlock))
        self.deadlock = deadlock


class RunawayAction(RuntimeModelError):
    """A primitive action charged more virtual CPU time than its agent's budget allows (it keeps
    yielding compute() and never completes): `agent`, `action`, `charged_s`, `budget_s`."""

    def __init__(self, agent: str, action: str, charged_s: float, budget_s: float):
        super().__init__(f"agent {agent!r}: action '{action}' charged {charged_s:.6g} s of virtual CPU "
                         f"without completing, over its budget of {budget_s:.6g} s (a runaway action)")
        self.agent = agent
        self.action = action
        self.charged_s = charged_s
        self.budget_s = budget_s
