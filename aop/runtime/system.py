"""Building a system of agents on a kernel, and running it.

    from aop.runtime import Kernel, Network, Trace
    from aop.runtime.system import AgentSpec, System

    kernel = Kernel(Network.from_dict({...}), trace=Trace())
    system = System(kernel, [AgentSpec(pilot_ast, pilot_module, processor="t0", environment=plant),
                             AgentSpec(mapper_ast, mapper_actions, processor="t1")],
                    externals=["sonar"], seed=7)
    sonar = system.external("sonar")           # a port for world processes (sensors, the plant)
    def sensor():                               # a world process: yield from the port's methods
        yield from sonar.inform("pilot", "altitude", 3.2)
    kernel.spawn(sensor(), "sensor")
    system.run(until=10.0)
    system.agents["pilot"].mind.believes("altitude")

Agents are connected (a route and a queue each way) only to the agents they name in their sends,
or to every agent when a send's target is a variable, or to `talks_to`; external ports are connected
to every agent. Commands that actions produce reach the world through the environment object given
in the agent's spec (`ctx.env` in a primitive), or as messages to an external port.
"""

from __future__ import annotations

import gc
from collections import Counter
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Callable, Generator, Iterable, Mapping, Sequence

import numpy as np

from aop.lang import ast

from .abcm import AgentPort, Message, MessageBus, Performative
from .agent import RuntimeAgent
from .bindings import Actions, check_bindings, registry_of
from .compile import action_term, constant
from .errors import RuntimeModelError
from .interpreter import CompiledAgent, InterpreterCosts
from .kernel import Kernel, RunResult
from .processors import HIGH


@dataclass
class AgentSpec:
    """One agent to build: its checked AST, its primitive bindings (an Actions registry or the module
    holding one; None if it declares no actions), where it runs, and what its actions act on.

    `name` renames the instance (several agents from one AST); `beliefs` adds or overrides initial
    beliefs; `talks_to` lists the agents it may send to (None: found from its sends); `period` and
    `start` override the tick period and the first tick time; `lines` are the .aop source lines
    for diagnostics (read from the span's file when omitted).
    """

    agent: ast.Agent
    actions: Actions | ModuleType | None = None
    processor: str | None = None
    environment: Any = None
    name: str | None = None
    beliefs: Mapping[Any, Any] | None = None
    talks_to: Sequence[str] | None = None
    period: float | None = None
    start: float = 0.0
    lines: Sequence[str] | None = None


class ExternalPort:
    """A mail box for a non-agent world process (a sensor, the plant, a test driver).

    Its methods are generators for world processes (`yield from port.inform(...)`); `post_*`
    helpers spawn a one-shot world process for you. Messages agents send to it are read with
    `take_all` or, from plain Python between runs, `received` (drained into `inbox`).
    """

    def __init__(self, system: "System", port: AgentPort):
        self.system = system
        self.port = port
        self.name = port.name
        self.inbox: list[Message] = []

    def inform(self, to: str, fact: Any, value: Any = True, *, express: bool = False) -> Generator:
        """INFORM `to` that `fact` has `value` (content `(fact, value)`)."""
        return (yield from self.port.send(to, Performative.INFORM, (fact, value), express=express))

    def request(self, to: str, action: Any, *, express: bool = False) -> Generator:
        """REQUEST `to` to do `action` (a name, or a tuple `(name, *args)`)."""
        return (yield from self.port.send(to, Performative.REQUEST, action, express=express))

    def unrequest(self, to: str, action: Any, *, express: bool = False) -> Generator:
        """UNREQUEST `action` of `to` (drops its commitments to this port's name for it)."""
        return (yield from self.port.send(to, Performative.UNREQUEST, action, express=express))

    def refrain(self, to: str, action: Any, *, express: bool = False) -> Generator:
        """Ask `to` to REFRAIN from `action`."""
        return (yield from self.port.send(to, Performative.REFRAIN, action, express=express))

    def ask(self, to: str, action: Any, timeout: float) -> Generator:
        """Now-type REQUEST: the reply Message, or TIMEOUT."""
        return (yield from self.port.ask(to, Performative.REQUEST, action, timeout))

    def take_all(self) -> Generator:
        """Every message agents sent to this port so far."""
        messages = yield from self.port.take_all()
        self.inbox.extend(messages)
        return messages

    def post(self, to: str, performative: str, content: Any, *, express: bool = False) -> None:
        """Send from plain Python: spawn a world process that sends one message now."""
        def sender() -> Generator:
            yield from self.port.send(to, Performative(performative), content, express=express)
        self.system.kernel.spawn(sender(), f"{self.name}.post")

    def post_inform(self, to: str, fact: Any, value: Any = True) -> None:
        """`post` an INFORM of `(fact, value)`."""
        self.post(to, "INFORM", (fact, value))

    def received(self) -> list[Message]:
        """Drain, from plain Python, the messages that reached this port: runs a world process that
        takes them (zero virtual time) and returns `inbox`, every message received so far."""
        if self.port.pending:
            def taker() -> Generator:
                yield from self.take_all()
            self.system.kernel.spawn(taker(), f"{self.name}.take")
            self.system.kernel.run(until=self.system.kernel.now)
        return self.inbox


def send_targets(agent: ast.Agent) -> set[str] | None:
    """The agent names `agent` sends to, from its program; None when some target is a variable."""
    targets: set[str] = set()
    stack: list = [m.body for m in agent.macros]
    stack += [o.action for o in agent.commitments]
    stack += [o.action for r in agent.rules for o in r.commitments]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Send):
            if not isinstance(node.to, ast.Symbol):
                return None
            targets.add(node.to.name)
            if node.kind != "INFORM":
                stack.append(node.content)
        elif isinstance(node, ast.Refrain):
            stack.append(node.action)
        elif isinstance(node, (ast.Choice, ast.Else)):
            stack.extend(node.alternatives)
        elif isinstance(node, ast.Seq):
            stack.extend(node.steps)
    return targets


def _agent_seeds(seed: Any, n: int) -> list:
    """One Generator factory per agent: `default_rng` of the i-th child of the seed's SeedSequence
    (what `SeedSequence(seed).spawn(n)[i]` gives), made only when an agent first draws."""
    if isinstance(seed, np.random.SeedSequence):
        return [_generator_of(child) for child in seed.spawn(n)]
    root = np.random.SeedSequence(seed)
    return [_child_generator(root, i) for i in range(n)]


def _generator_of(seq: np.random.SeedSequence) -> Callable[[], np.random.Generator]:
    return lambda: np.random.default_rng(seq)


def _child_generator(root: np.random.SeedSequence, i: int) -> Callable[[], np.random.Generator]:
    # the same child SeedSequence.spawn would make: same entropy, spawn key extended by i
    return lambda: np.random.default_rng(np.random.SeedSequence(
        root.entropy, spawn_key=root.spawn_key + (i,), pool_size=root.pool_size))


class System:
    """Agents (with mail boxes, control modules, actions processes) and external ports on a kernel.

    `seed` derives each agent's numpy Generator (used by the "random" OR policy and `ctx.rng`);
    `choice` is the OR policy ("first" or "random"); `costs` the interpreter's CPU cost table;
    `snapshots=True` emits a "mind" trace event per tick; `trace_stages=True` a "stage" event per
    stage. All agents and external ports exist before the kernel first runs.
    """

    def __init__(self, kernel: Kernel, specs: Iterable[AgentSpec], *, externals: Iterable[str] = (),
                 seed: int | np.random.SeedSequence | None = 0, choice: str = "first",
                 costs: InterpreterCosts = InterpreterCosts(), snapshots: bool = False,
                 trace_stages: bool = False, history_length: int = 16):
        # Building makes many long-lived objects and no garbage: the cyclic collector would only
        # rescan them (about half the build time for 1000 agents), so it pauses meanwhile.
        paused = gc.isenabled()
        gc.disable()
        try:
            self._build(kernel, specs, externals, seed, choice, costs, snapshots, trace_stages,
                        history_length)
        finally:
            if paused:
                gc.enable()

    def _build(self, kernel: Kernel, specs: Iterable[AgentSpec], externals: Iterable[str], seed: Any,
               choice: str, costs: InterpreterCosts, snapshots: bool, trace_stages: bool,
               history_length: int) -> None:
        self.kernel = kernel
        self.bus = MessageBus(kernel, connect="explicit")
        self.agents: dict[str, RuntimeAgent] = {}
        self.externals: dict[str, ExternalPort] = {}
        self.steps = 0
        specs = list(specs)
        seeds = _agent_seeds(seed, len(specs))
        compiled_cache: dict[tuple, tuple[CompiledAgent, dict]] = {}
        targets_cache: dict[int, set[str] | None] = {}
        names = [s.name or s.agent.name for s in specs]
        duplicates = {n for n, count in Counter(names).items() if count > 1}
        if duplicates:
            raise RuntimeModelError(f"two agents named {sorted(duplicates)[0]!r}: give each spec a name=")
        planned = []
        for spec, name, ss in zip(specs, names, seeds):
            key = id(spec.agent), id(spec.actions)
            if key not in compiled_cache:
                registry = registry_of(spec.actions, spec.agent.name)
                bindings = check_bindings(spec.agent, registry, spec.lines)
                compiled_cache[key] = (CompiledAgent(spec.agent), bindings)
            compiled, bindings = compiled_cache[key]
            port = self.bus.agent(name, spec.processor)
            planned.append((spec, name, ss, compiled, bindings, port))
        for spec, name, ss, compiled, bindings, port in planned:
            agent = RuntimeAgent(compiled, name, bindings, port, spec.environment, costs=costs,
                                 choice=choice, rng=ss, period=spec.period,
                                 start=spec.start, snapshots=snapshots, trace_stages=trace_stages,
                                 history_length=history_length, extra_beliefs=dict(spec.beliefs or {}))
            self.agents[name] = agent
            port.on_arrival = agent.message_arrived
        for ext in externals:
            port = self.bus.agent(ext)
            self.externals[ext] = ExternalPort(self, port)
        for spec, name, *_ in planned:
            if spec.talks_to is not None:
                targets = set(spec.talks_to)
            else:
                key = id(spec.agent)
                if key not in targets_cache:
                    targets_cache[key] = send_targets(spec.agent)
                targets = targets_cache[key]
            peers = set(self.agents) if targets is None else targets
            for peer in sorted(peers):
                if peer not in self.bus.ports:
                    raise RuntimeModelError(f"agent {name!r} sends to {peer!r}, which is not in the system "
                                            f"(agents: {', '.join(sorted(self.agents))})")
                self.bus.connect(name, peer)
            for ext in self.externals:
                self.bus.connect(name, ext)
        for agent in self.agents.values():
            agent.spawn()
        self.period = min((a.period for a in self.agents.values()), default=1.0)

    # ------------------------------------------------------------------------------- access

    def external(self, name: str) -> ExternalPort:
        """The external port `name` (declared in `externals=`)."""
        try:
            return self.externals[name]
        except KeyError:
            raise RuntimeModelError(f"no external port {name!r}; declare it with System(..., "
                                    f"externals=[{name!r}])") from None

    def __getitem__(self, name: str) -> RuntimeAgent:
        return self.agents[name]

    # ------------------------------------------------------------------------------ running

    def step(self) -> RunResult:
        """Advance one system tick P (the shortest agent period): step n runs the agent ticks due
        in [(n-1)P, nP), so after the first step every agent has run its tick 0."""
        self.steps += 1
        return self.kernel.run(until=self.steps * self.period * (1 - 1e-9))

    def run(self, until: float | None = None) -> RunResult:
        """Run the kernel until virtual time `until` (None: until no work is left)."""
        result = self.kernel.run(until=until)
        if until is not None:
            self.steps = max(self.steps, int(until / self.period + 1e-9))
        return result

    def run_until(self, predicate: Callable[[], bool], max_ticks: int) -> int | None:
        """Step until `predicate()` holds, at most `max_ticks` steps; the number of steps taken
        (0 if it already held), or None if it never held."""
        if predicate():
            return 0
        for n in range(1, max_ticks + 1):
            self.step()
            if predicate():
                return n
        return None

    # ----------------------------------------------------------------------------- counters

    @property
    def messages(self) -> int:
        """Messages sent through the bus (agents and external ports)."""
        return self.bus.messages_sent

    def counters(self) -> dict[str, dict[str, int]]:
        """Per agent: ticks, deadline misses, messages sent and received."""
        return {name: {"ticks": a.ticks, "deadline_misses": a.deadline_misses,
                       "messages_sent": a.messages_sent, "messages_received": a.messages_received}
                for name, a in self.agents.items()}

    @property
    def deadline_misses(self) -> int:
        """Deadline misses summed over the agents."""
        return sum(a.deadline_misses for a in self.agents.values())

