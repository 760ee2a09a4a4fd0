"""Bounded-cycle assertions for agents, in the style of Jason's asunit.

Each `expect_*` steps the system (one system tick at a time, `System.step`) until the expected
belief, commitment or message appears, at most `within` ticks, and otherwise fails with an
AssertionError that shows the agent's mental state.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

from aop.lang import parse_source
from aop.lang.checker import check_programs
from aop.lang.diagnostics import DiagnosticError
from aop.runtime import Kernel, Trace
from aop.runtime.mental import show_value
from aop.runtime.system import AgentSpec, System

ANY = ...
"""Matches any value in the expectations."""


def build_system(source: str, bindings: Mapping[str, Any] | None = None, *,
                 externals: Iterable[str] = ("world",), seed: int = 0, trace: bool = True,
                 **options: Any) -> System:
    """A system from `.aop` source text (every agent in it, unplaced), with `bindings` mapping an
    agent name to its Actions registry or module, and external ports (default: "world").

    The program is checked like `load_programs` does (the external ports count as agents it may
    name): any error raises `DiagnosticError`; warnings are allowed."""
    program = parse_source(source, "<test>.aop")
    externals = tuple(externals)
    errors = [d for d in check_programs([program], assumed_agents=externals) if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    kernel = Kernel(trace=Trace() if trace else None)
    specs = [AgentSpec(a, (bindings or {}).get(a.name), lines=program.lines) for a in program.agents]
    return System(kernel, specs, externals=externals, seed=seed, **options)


def _fail(system: System, agent: str, what: str, within: int) -> None:
    raise AssertionError(f"{what} did not happen within {within} tick(s) (t={system.kernel.now:g} s)\n"
                         f"{system.agents[agent].mind.dump()}")


def expect_belief(system: System, agent: str, fact: Any, value: Any = ANY, *, within: int) -> int:
    """Step until `agent` believes `fact` (with `value`); the ticks it took."""
    mind = system.agents[agent].mind
    n = system.run_until(lambda: mind.believes(fact, value), max_ticks=within)
    if n is None:
        shown = "" if value is ANY else f", {show_value(value)}"
        _fail(system, agent, f"B({show_value(fact)}{shown}) in {agent}", within)
    return n


def expect_commitment(system: System, agent: str, action: Any, to: str | None = None, *,
                      status: str | Iterable[str] = ("pending", "active", "done"), within: int) -> int:
    """Step until `agent` has (or had) a commitment for `action` (to `to`) with one of `status`."""
    statuses = {status} if isinstance(status, str) else set(status)
    commitments = system.agents[agent].mind.commitments

    def seen() -> bool:
        for c in list(commitments.held) + list(commitments.ended):
            if c.action == action and (to is None or c.to == to) and c.status in statuses:
                return True
        return False
    n = system.run_until(seen, max_ticks=within)
    if n is None:
        _fail(system, agent, f"a commitment OBL({to or '?'}, {show_value(action)}) with status "
                             f"{sorted(statuses)} in {agent}", within)
    return n


def expect_sent(system: System, sender: str, kind: str, to: str, content: Any = ANY, *, within: int) -> int:
    """Step until `sender` has sent a `kind` message to `to` (with `content`); needs a trace."""
    trace = system.kernel.trace
    if trace is None:
        raise ValueError("expect_sent reads the trace: build the kernel with Kernel(trace=Trace())")

    def sent() -> bool:
        for event in trace.of_kind("send"):
            msg = event["msg"]
            if msg["from"] == sender and msg["to"] == to and msg["performative"] == kind and (
                    content is ANY or msg["content"] == _jsonable(content)):
                return True
        return False
    n = system.run_until(sent, max_ticks=within)
    if n is None:
        _fail(system, sender, f"{kind} from {sender} to {to} ({show_value(content)})", within)
    return n


def _jsonable(value: Any) -> Any:
    from aop.runtime.trace import to_jsonable
    return to_jsonable(value)
