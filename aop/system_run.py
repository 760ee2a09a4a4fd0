"""Run an agent system: its programs, bindings and placement on a kernel, the scripted test bench of
`[[inject]]`, the run to its duration, the summary, and the outputs written atomically.

    from aop.scenario.system_schema import load_system
    from aop.system_run import run_system
    result = run_system(load_system("examples/shop/shop.toml"), trace_path="t.jsonl")
    result.summary["agents"]["shopkeeper"]["commitments"]["done"], result.system["customer"].mind

The trace holds the agent-level kinds of a vehicle run (aop.scenario.runner.TRACE_KINDS) plus
`failed`, and `mind` snapshots when asked for; its SHA-256 is the summary's `trace_sha256`. The
outputs are written like a vehicle run's (aop.scenario.runner's atomic files): nothing is left
behind by a run that did not finish. docs/systems.md describes the summary keys.
"""

from __future__ import annotations

import difflib
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from aop.runtime import Kernel, Network, StopReason, after
from aop.runtime.abcm import Performative
from aop.runtime.deadlock import stuck_after_run
from aop.runtime.errors import RuntimeModelError
from aop.runtime.system import AgentSpec, System
from aop.outputs import RunOutputs
from aop.scenario.runner import (PROGRESS_INTERVAL_S, TRACE_KINDS, AgentTrace, SimulationDeadlock,
                                 _json_ready, _run_slice)
from aop.scenario.system_schema import SystemScenario
from aop.scenario.validation import Problem, ScenarioError
from aop.system_bindings import BindingsError, registries

SYSTEM_TRACE_KINDS = TRACE_KINDS | {"failed"}
"""The kinds of a system run's trace ("mind" is added when the scenario asks for snapshots)."""

COMMITMENT_EVENTS = {"commit": "made", "refuse": "refused", "drop": "dropped", "failed": "failed",
                     "done": "done"}
"""Trace kinds counted per agent in the summary, and the summary's name for each."""

SYSTEM_SUMMARY_KEYS = ("kind", "scenario", "seed", "sim_time_s", "wall_time_s", "realtime_factor",
                       "messages", "injected", "deadline_misses", "commitments", "agents", "external",
                       "cpu_utilisation", "link_utilisation", "trace_sha256")

DEFAULT_CPU_BUDGET_PERIODS = 10.0
"""An agent's default runaway budget in tick periods (as in a vehicle scenario, docs/faults.md)."""


class SystemInputError(ValueError):
    """A system that validates as a file but cannot be built as given: `problems` are `error:` lines."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


class CountingTrace(AgentTrace):
    """An AgentTrace that also counts, per agent, the commitment events (COMMITMENT_EVENTS) and,
    per receiver, the messages sent."""

    def __init__(self, stream=None, keep: bool = False, kinds: frozenset[str] = SYSTEM_TRACE_KINDS):
        super().__init__(stream=stream, keep=keep, kinds=kinds)
        self.commitment_counts: Counter = Counter()
        self.sent_to: Counter = Counter()

    def record(self, t: float, kind: str, fields: dict) -> dict | None:  # type: ignore[override]
        event = super().record(t, kind, fields)
        if event is not None:
            if kind in COMMITMENT_EVENTS:
                self.commitment_counts[(event.get("agent"), COMMITMENT_EVENTS[kind])] += 1
            elif kind == "send":
                self.sent_to[event["msg"]["to"]] += 1
        return event


@dataclass
class BuiltAgentSystem:
    """A system scenario wired on a kernel, not yet run."""

    scenario: SystemScenario
    kernel: Kernel
    system: System
    placement: dict[str, str]


@dataclass
class SystemRunResult:
    """What a system run gives: the summary (SYSTEM_SUMMARY_KEYS), the system (minds to look at)
    and the trace recorder."""

    summary: dict[str, Any]
    system: System
    built: BuiltAgentSystem
    trace: CountingTrace = field(repr=False)


# ------------------------------------------------------------------------------------------ build

def _programs(scenario: SystemScenario) -> list[tuple[Any, list[str]]]:
    """Every agent the programs define, in file order, with its file's lines; DiagnosticError."""
    from aop.lang import check_files
    from aop.lang.diagnostics import DiagnosticError

    programs, diagnostics = check_files([str(p) for p in scenario.programs])
    errors = [d for d in diagnostics if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    return [(agent, list(program.lines)) for program in programs for agent in program.agents]


def _suggest(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _network(scenario: SystemScenario, names: list[str]) -> tuple[Network, dict[str, str]]:
    """The kernel's Network and the placement (agent -> transputer)."""
    from aop.scenario.build import network_of

    if scenario.network is not None:
        placement = {name: scenario.agents[name].transputer for name in names}
        return network_of(scenario.network_for_build()), placement
    # no [network]: one transputer per agent, in a chain (a T800 has four links; a chain needs two)
    processors = [f"t{i}" for i in range(len(names))]
    placement = dict(zip(names, processors))
    return Network.from_dict({"processors": {p: {} for p in processors},
                              "links": [[a, b] for a, b in zip(processors, processors[1:])],
                              "placement": placement}), placement


def build_system(scenario: SystemScenario, trace: Any = None, schedule: Any = None) -> BuiltAgentSystem:
    """Wire `scenario` on a new kernel (with `trace`) and return it, not yet run. `schedule`, an
    aop.verify.control.Controller, takes every scheduling and OR decision (docs/verification.md).

    Raises DiagnosticError (.aop errors), ScenarioError (a located problem of the system file),
    SystemInputError or BindingsError (bindings that cannot be loaded or matched) — all bad input.
    """
    agents = _programs(scenario)
    names = [agent.name for agent, _ in agents]
    problems: list[Problem] = []

    def problem(path: tuple, message: str) -> None:
        problems.extend(scenario.problem(path, message).problems)

    for name in scenario.agents:
        if name not in names:
            problem(("agents", name), f"no program defines agent {name!r} (agents: {', '.join(names)})"
                                      f"{_suggest(name, names)}")
    if scenario.network is not None:
        for name in names:
            if name not in scenario.agents:
                problem(("network",), f"agent {name!r} is not placed: add [agents.{name}] with a transputer")
    externals = scenario.senders()
    for port in externals:
        if port in names:
            problem(("inject",) if port in {i.sender for i in scenario.inject} else ("externals",),
                    f"{port!r} is an agent of the system, not an external port: give the injection "
                    "another sender")
    for index, injection in enumerate(scenario.inject):
        if injection.to not in names:
            problem(("inject", index, "to"), f"no agent named {injection.to!r} (agents: {', '.join(names)})"
                                             f"{_suggest(injection.to, names)}")
        if injection.at > scenario.duration:
            problem(("inject", index, "at"), f"{injection.at:g} s is after the end of the run "
                                             f"({scenario.duration:g} s)")
    if problems:
        raise ScenarioError(problems)

    bound = registries(scenario.bindings)
    lines_out: list[str] = []
    for agent, _ in agents:
        if agent.actions and agent.name not in bound:
            declared = ", ".join(a.name for a in agent.actions)
            lines_out.append(f"error: agent {agent.name!r} declares primitive actions ({declared}) that no "
                             f"bindings module binds: give --bindings MODULE_OR_FILE.py holding "
                             f"actions = Actions({agent.name!r})")
    for name, (_, source) in bound.items():
        if name not in names:
            lines_out.append(f"error: bindings {source}: Actions({name!r}) names no agent of the system "
                             f"(agents: {', '.join(names)}){_suggest(name, names)}")
    if lines_out:
        raise SystemInputError(lines_out)

    network, placement = _network(scenario, names)
    kernel = Kernel(network, trace=trace, schedule="fifo" if schedule is None else schedule)
    specs = []
    for agent, lines in agents:
        placed = scenario.agents.get(agent.name)
        specs.append(AgentSpec(agent, bound[agent.name][0] if agent.name in bound else None,
                               name=agent.name, period=placed.period if placed else None, lines=lines))
    try:
        system = System(kernel, specs, externals=externals, seed=scenario.seed,
                        choice=scenario.choice if schedule is None else schedule, snapshots=scenario.trace_minds)
    except RuntimeModelError as error:
        raise SystemInputError([f"error: {error}; add it to the programs, or name it in externals = [...] "
                                "of a system scenario"]) from None
    for name, agent in system.agents.items():
        placed = scenario.agents.get(name)
        budget = placed.cpu_budget if placed is not None else None
        agent.cpu_budget_s = budget if budget is not None else DEFAULT_CPU_BUDGET_PERIODS * agent.period
    _spawn_bench(scenario, system)

    def end_of_run():
        """A timer at the duration: the clock reaches it even when every agent sleeps, so the
        counters (ticks slept through included) and the utilisations cover the whole run."""
        yield after(scenario.duration)
    kernel.spawn(end_of_run(), "end-of-run")
    return BuiltAgentSystem(scenario, kernel, system, placement)


def _spawn_bench(scenario: SystemScenario, system: System) -> None:
    """One world process per sender that sends its injections at their times, in file order for
    equal times."""
    for sender in scenario.senders():
        items = sorted((i for i in scenario.inject if i.sender == sender), key=lambda i: i.at)
        if not items:
            continue
        port = system.external(sender).port

        def bench(port=port, items=items):
            for injection in items:
                if injection.at > port.kernel.now:
                    yield after(injection.at)
                yield from port.send(injection.to, Performative(injection.act), injection.payload(),
                                     express=injection.express)
        system.kernel.spawn(bench(), f"{sender}.bench")


# -------------------------------------------------------------------------------------------- run

def run_system(scenario: SystemScenario, *, trace_path: str | Path | None = None,
               summary_path: str | Path | None = None,
               progress: Callable[[float, float, float], None] | None = None,
               keep_trace: bool = False, schedule: Any = None) -> SystemRunResult:
    """Run `scenario` for its duration and return the SystemRunResult; write `trace_path` and
    `summary_path` (atomically, only when the run finished). Raises the bad-input errors of
    `build_system`, OSError for an output that cannot be written, and aop.scenario.runner's
    RunFailure (SimulationDeadlock, RunawayAgent) when the simulation fails. `schedule`: see
    `build_system`."""
    with RunOutputs(trace_path, summary_path) as outputs:
        kinds = SYSTEM_TRACE_KINDS | ({"mind"} if scenario.trace_minds else set())
        trace = CountingTrace(stream=outputs.trace_stream, keep=keep_trace, kinds=frozenset(kinds))
        built = build_system(scenario, trace, schedule)
        wall_start = time.perf_counter()
        _run_kernel(built, progress, wall_start)
        wall = time.perf_counter() - wall_start
        summary = summarize_system(built, trace, wall)
        outputs.commit(summary)
    return SystemRunResult(summary, built.system, built, trace)


def _run_kernel(built: BuiltAgentSystem, progress, wall_start: float) -> None:
    """Run in slices of PROGRESS_INTERVAL_S up to the duration, looking for a deadlock after each."""
    duration, kernel = built.scenario.duration, built.kernel
    t = 0.0
    while t < duration:
        t = min(duration, t + PROGRESS_INTERVAL_S)
        result = _run_slice(kernel, t)
        stuck = stuck_after_run(kernel, result, built.system.bus.now_waits)
        if stuck is not None:
            raise SimulationDeadlock(f"the simulation deadlocked: {stuck}", stuck)
        if progress is not None:
            progress(t, duration, time.perf_counter() - wall_start)


def summarize_system(built: BuiltAgentSystem, trace: CountingTrace, wall_time_s: float) -> dict[str, Any]:
    """The summary of a finished system run (docs/systems.md lists the keys)."""
    scenario, system, kernel = built.scenario, built.system, built.kernel
    sim_time = kernel.now
    counters = system.counters()
    agents: dict[str, Any] = {}
    totals = dict.fromkeys(COMMITMENT_EVENTS.values(), 0)
    for name, count in counters.items():
        made = {what: trace.commitment_counts[(name, what)] for what in COMMITMENT_EVENTS.values()}
        for what, n in made.items():
            totals[what] += n
        agents[name] = {"transputer": built.placement.get(name), **count, "commitments": made}
    summary = {
        "kind": "system",
        "scenario": scenario.name,
        "seed": scenario.seed,
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else math.inf,
        "messages": system.messages,
        "injected": len(scenario.inject),
        "deadline_misses": system.deadline_misses,
        "commitments": totals,
        "agents": agents,
        "external": {port: {"sent": sum(1 for i in scenario.inject if i.sender == port),
                            "received": trace.sent_to[port]} for port in system.externals},
        "cpu_utilisation": {name: cpu.busy_s / sim_time for name, cpu in kernel.processors.items()},
        "link_utilisation": {f"{a}->{b}": d.busy_s / sim_time for (a, b), d in kernel.links.items()},
        "trace_sha256": trace.sha256(),
    }
    return {key: _json_ready(summary[key]) for key in SYSTEM_SUMMARY_KEYS}


__all__ = ["BindingsError", "BuiltAgentSystem", "COMMITMENT_EVENTS", "CountingTrace", "SYSTEM_SUMMARY_KEYS",
           "SYSTEM_TRACE_KINDS", "SystemInputError", "SystemRunResult", "build_system", "run_system",
           "summarize_system"]
