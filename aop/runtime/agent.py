"""A running agent: its interpreter, its bindings, and its processes on its transputer.

Three processes per agent (the paper's Fig. 2 and §5):
- the **mail box** (ABCM/1, abcm.py; HIGH priority) buffers messages (started when first needed);
- the **control module** ticks at the agent's period (kernel timers): takes the messages and runs
  the stages of the cycle (interpreter.py), then hands the commitments due to
- the **actions process** (started with the first commitment handed to it), which runs them
  concurrently with the next ticks' updating of the data bases ("the execution of actions to which
  the pilot is committed runs concurrently with the updating of the three data bases").

Instantaneous actions — a primitive bound to a plain Python function, which takes no virtual time
but its CPU charge — are run by the control module itself when the actions process is idle with
nothing queued: they could not overlap anything anyway (both processes share one CPU at the same
priority, and such an action never blocks), so the hand-over would only add a process switch. Every
action that can take time (a generator primitive, a send, a macro) goes to the actions process, so
the concurrency of §5 holds where it can be observed: the control module keeps ticking while an
action waits.

Both the control module and the actions process talk to the one mail box port; a small lock keeps
their requests apart. While an action holds the port (a now-type send waiting for its reply) the
control module skips taking messages (they stay buffered) and goes on with its other stages.

A tick's deadline is the next tick: a tick whose control work or actions are not finished by then is
a **deadline miss** (counted once per tick in `deadline_misses`, traced as "deadline_miss").
"""

from __future__ import annotations

import math
from typing import Any, Generator

from .abcm import TIMEOUT, AgentPort, Performative
from .bindings import ActionContext, Binding
from .channels import ComputeThenWait, Timeout, after, alt, compute, compute_then_after
from .errors import RuntimeModelError
from .interpreter import CompiledAgent, InterpreterCosts, Interpreter
from .mental import MentalState
from .processors import LOW

_EPS = 1e-12


class RuntimeAgent:
    """One agent on the kernel. Read `mind` (beliefs, commitments, capabilities) at any time;
    `ticks`, `deadline_misses`, `messages_sent`, `messages_received` count its work."""

    def __init__(self, compiled: CompiledAgent, name: str, bindings: dict[str, Binding], port: AgentPort,
                 environment: Any, *, costs: InterpreterCosts, choice: str, rng: Any,
                 period: float | None = None, start: float = 0.0, snapshots: bool = False,
                 trace_stages: bool = False, history_length: int = 16, extra_beliefs: dict | None = None,
                 connected: set | None = None):
        self.name = name
        self.compiled = compiled
        self.bindings = bindings
        self.port = port
        self.kernel = port.kernel
        self.processor = port.processor
        self.environment = environment
        self.period = float(period if period is not None else compiled.period)
        if self.period <= 0:
            raise RuntimeModelError(f"agent {name!r}: the period must be > 0 s, not {self.period}")
        self.start = float(start)
        self.snapshots = snapshots
        self.trace_stages = trace_stages
        self.interp = Interpreter(compiled, name, self, costs, choice, rng, history_length)
        self.ctx = ActionContext(name, environment, self.interp, self.kernel)
        self._ticks = 0
        self._asleep_from: int | None = None
        self.deadline_misses = 0
        self.messages_sent = 0
        self.messages_received = 0
        self.arrivals = 0                  # messages that reached the mail box's inbox
        self._connected = connected        # None: ask the bus
        self._extra_beliefs = extra_beliefs
        self._queue: list = []             # (tick index, commitment) waiting for the actions process
        self._actions = None               # the actions process, once started
        self._actions_idle = True          # not started, or waiting for work on _wake
        self._plain: dict = {}             # action name -> (binding or None), see _plain_primitive
        self._wake = None                  # channels of the actions process, made when it starts
        self._port_held = False
        self._port_waiter = None
        self._actions_want_port = False
        self._futures: list = []           # (future, reply name, content name)
        self._held: list = []              # ordinary messages taken with express ones, for the next tick
        self._last_missed = -1
        self._sleeping = False
        self._doorbell = self.kernel.channel(f"{name}.doorbell")

    # --------------------------------------------------------------------------- inspection

    @property
    def ticks(self) -> int:
        """Ticks due so far (those slept through while idle included)."""
        if self._asleep_from is None:
            return self._ticks
        due = int((self.kernel.now - self.start) / self.period + 1e-9) + 1
        return self._ticks + max(0, due - self._asleep_from)

    @property
    def mind(self) -> MentalState:
        """Beliefs, commitments and capabilities (see mental.py)."""
        return self.interp.mind

    def __repr__(self) -> str:
        return (f"<agent {self.name} on {self.processor or 'no processor'} period={self.period:g}s "
                f"ticks={self.ticks} misses={self.deadline_misses}>\n{self.mind.dump()}")

    def _repr_html_(self) -> str:
        return self.mind._repr_html_()

    # ---------------------------------------------------------------------------- processes

    def spawn(self) -> None:
        """Load the initial data bases and start the control module (the actions process starts
        with the first commitment handed to it)."""
        self.interp.start(self.kernel.trace, self.kernel.now, self._extra_beliefs)
        self.kernel.spawn(self.control_module(), f"{self.name}.control", processor=self.processor,
                          priority=LOW, daemon=True, channels=())

    def control_module(self) -> Generator:
        """Tick at the period: take messages, fire rules, update capabilities, hand the due
        commitments to the actions process (or run instantaneous ones itself while it is idle), and
        charge the interpreter's CPU time."""
        interp, kernel, period, port = self.interp, self.kernel, self.period, self.port
        costs = interp.costs
        mind = interp.mind
        beliefs, commitments = mind.beliefs, mind.commitments     # mind.version is their sum
        fire_rules, update_capabilities = interp.fire_rules, interp.update_capabilities
        due_commitments = interp.due_commitments
        stages = self.trace_stages and kernel.trace is not None
        start = self.start
        reads_time = interp.compiled.reads_time
        k = 0
        waited = False                     # the last command already waited until tick k's time
        idle_version = -1                  # mind version at the end of the last tick that did nothing
        trace_kinds = getattr(kernel.trace, "kinds", None)   # a trace that leaves "tick" out: no event
        # the tick's charge-and-wait command, refilled each tick: the kernel reads it when it is
        # yielded (and, while the burst runs, its wait time), never after this process resumes
        charge = ComputeThenWait(0.0, 0.0, 0.0, 0.0)
        while True:
            if not waited:
                yield after(start + k * period)
            self._ticks += 1
            mind.tick = k
            trace = kernel._trace         # the property's value, without the call
            if trace is not None and (trace_kinds is None or "tick" in trace_kinds):
                trace.emit("tick", agent=self.name, tick=k)
            messages = None
            if (port.pending or self._futures) and not self._port_held:
                self._port_held = True
                if port.pending:
                    messages = yield from self.port.take_all()
                    if interp.express:
                        interp.express = max(0, interp.express - sum(1 for m in messages if m.express))
                if self._futures:
                    yield from self._poll_futures()
                self._release_port()
            if self._held:
                messages = self._with_held(messages)
            if messages:
                self.messages_received += len(messages)
                if stages:
                    self._stage("take_messages")
                interp.take_messages(messages)
            version = beliefs.version + commitments.version
            if messages or version != idle_version or self._futures or kernel.now >= interp.next_due \
                    or reads_time:
                interp.instructions += costs.tick
                if stages:
                    self._stage("fire_rules")
                fire_rules()
                if stages:
                    self._stage("update_capabilities")
                update_capabilities()
                if stages:
                    self._stage("execute")
                due = due_commitments()
                acted = bool(due)
                if due and self._actions_idle and not self._queue:
                    due = self._run_instantaneous(due, k)
                if interp.replies and not self._port_held:
                    self._port_held = True
                    yield from self._send_replies()
                    self._release_port()
                if due:
                    self._queue.extend((k, c) for c in due)
                    if self._actions is None:
                        self._actions_idle = False
                        self._wake = kernel.channel(f"{self.name}.actions.wake")
                        self._port_waiter = kernel.channel(f"{self.name}.port.free")
                        self._actions = kernel.spawn(self.actions_process(), f"{self.name}.actions",
                                                     processor=self.processor, priority=LOW, daemon=True,
                                                     channels=())
                    elif self._actions_idle:
                        self._actions_idle = False
                        yield self._wake.write(None)
                idle_version = -1 if acted else beliefs.version + commitments.version
            if self.snapshots and trace is not None:
                trace.emit("mind", **mind.snapshot())
            next_t = start + (k + 1) * period
            spent, interp.instructions = interp.instructions, 0.0
            idle = idle_version == beliefs.version + commitments.version
            if idle and self._can_sleep():
                if spent:
                    yield compute(instructions=spent)
                ended = kernel.now
            elif spent:
                # charge the tick and wait for the next one in one command (compute_then_after)
                charge.instructions = spent
                charge.time = next_t
                ended = yield charge
            else:
                ended = kernel.now
            waited = ended < next_t and spent > 0 and kernel.now >= next_t
            if ended > next_t + _EPS:
                self._miss(k, "control")
            # ticks whose time has passed while this one worked are missed, not run late
            k = k + 1 if waited else max(k + 1, int((ended - start) / period + 1 - 1e-9))
            if not waited and idle_version == beliefs.version + commitments.version and self._can_sleep():
                # Nothing can change before a message arrives: sleep through the idle ticks
                # (counted, not traced) and wake at the first tick boundary after the arrival.
                # A timed commitment wakes it at the first tick at or after its due time.
                self._sleeping = True
                self._asleep_from = k
                timer = -1                 # the tick the due-time timer wakes it for
                if interp.next_due == float("inf"):
                    yield self._doorbell.read()
                else:
                    timer = max(k, math.ceil((interp.next_due - start) / period - 1e-9))
                    fired, _ = yield alt(self._doorbell.guard(), Timeout(start + timer * period))
                    self._sleeping = False
                    if fired == 0:
                        timer = -1
                self._asleep_from = None
                # Woken by the timer, it runs the tick it set the timer for: on a shared CPU the
                # process resumes a little after the tick's start, which is not a tick boundary
                # passed (rounding `now` up would run the due commitment one tick late).
                woke = timer if timer >= 0 else max(k, int((kernel.now - start) / period + 1 - 1e-9))
                self._ticks += woke - k
                k = woke

    def _with_held(self, messages: list | None) -> list:
        """This tick's messages with the ordinary ones an express boundary took earlier: the new
        express messages first, then the held ordinary ones, then the new ordinary ones."""
        held, self._held = self._held, []
        if not messages:
            return held
        express = [m for m in messages if m.express]
        return express + held + [m for m in messages if not m.express]

    def take_express(self) -> Generator:
        """An action boundary with an express message in the inbox (`interp.express`): run the
        take-messages stage for the express messages only — INFORM updates beliefs, UNREQUEST drops
        commitments (a running sequence stops at its next step), REQUEST fires commitment rules —
        and answer what that leaves to answer. Ordinary messages taken with them are held for the
        next tick, ahead of the ones that arrive meanwhile."""
        interp = self.interp
        yield from self._acquire_port()
        try:
            if not interp.express or not self.port.pending:   # the control module took them meanwhile
                interp.express = 0
                return
            messages = yield from self.port.take_all()
            express = [m for m in messages if m.express]
            interp.express = max(0, interp.express - len(express))
            self._held.extend(m for m in messages if not m.express)
            if express:
                self.messages_received += len(express)
                self._stage("take_express")
                interp.take_messages(express)
            if interp.replies:
                yield from self._send_replies()
        finally:
            self._port_held = False

    def _run_instantaneous(self, due: list, k: int) -> list:
        """Run, in order, the leading due commitments that call a plain-function primitive (no
        generator: zero virtual time apart from its CPU charge) while the actions process is idle;
        return the rest for the actions process. Running them here is what the actions process
        would do next (its queue is empty), minus its hand-over; their CPU is charged with the tick."""
        interp = self.interp
        plain_of = self._plain
        for i, commitment in enumerate(due):
            action = commitment.action
            binding = plain_of.get(action) if type(action) is str else None   # the usual case
            if binding is None:
                plain = self._plain_primitive(action)
                if plain is None:
                    return due[i:]
                name, binding, args = plain
            else:
                name, args = action, ()
            if not interp.prepare(commitment, k):
                continue
            interp.current = commitment
            try:
                self._call_plain(name, binding, args)
            finally:
                interp.current = None
            interp.settle(commitment)
        return []

    def actions_process(self) -> Generator:
        """Run the committed actions, in the order they fell due."""
        interp = self.interp
        while True:
            if not self._queue:
                self._actions_idle = True
                yield self._wake.read()
                continue
            k, commitment = self._queue.pop(0)
            if interp.express:                 # an action boundary: express messages first
                yield from self.take_express()
            plain = self._plain_primitive(commitment.action)
            if plain is None:
                yield from interp.execute(commitment, k)
            elif interp.prepare(commitment, k):     # no generator to drive: call it here
                interp.current = commitment
                try:
                    self._call_plain(*plain)
                finally:
                    interp.current = None
                interp.settle(commitment)
            if interp.replies:                 # answer now/future requests as soon as carried out
                yield from self._acquire_port()
                try:
                    yield from self._send_replies()
                finally:
                    self._port_held = False
            if interp.instructions:
                spent, interp.instructions = interp.instructions, 0.0
                yield compute(instructions=spent)
            if self.kernel.now > self.start + (k + 1) * self.period + _EPS:
                self._miss(k, "actions")

    def _can_sleep(self) -> bool:
        return (not self.interp.compiled.reads_time
                and not self._queue and self._actions_idle and not self._futures and not self._port_held
                and not self.port.pending and not self.interp.replies and not self._held
                and not any(c.standing and c.kind == "do" for c in self.interp.commitments.held))

    def message_arrived(self, msg: Any = None) -> None:
        """The port's `on_arrival` hook: a message reached the mail box's inbox; wake a sleeping agent."""
        self.arrivals += 1
        if msg is not None and msg.express:
            self.interp.express += 1
        if self._sleeping:
            self._sleeping = False
            # ring the doorbell at once (no process); a control module already woken by its timer
            # and not yet resumed gets the poke process, so the doorbell still wins its rescan
            if not self.kernel.post(self._doorbell, None):
                self.kernel.spawn(_poke(self._doorbell), f"{self.name}.doorbell")

    def _miss(self, k: int, where: str) -> None:
        if k > self._last_missed:
            self._last_missed = k
            self.deadline_misses += 1
            if self.kernel.trace is not None:
                self.kernel.trace.emit("deadline_miss", agent=self.name, tick=k, where=where)

    def _stage(self, name: str) -> None:
        if self.trace_stages and self.kernel.trace is not None:
            self.kernel.trace.emit("stage", agent=self.name, stage=name)

    # ------------------------------------------------------------------------- the mail box

    def _release_port(self) -> Generator | None:
        self._port_held = False
        if self._actions_want_port:
            self._actions_want_port = False
            # the actions process is blocked on _port_waiter; hand it over at once (no process)
            if not self.kernel.post(self._port_waiter, None):
                self.kernel.spawn(_poke(self._port_waiter), f"{self.name}.port.handover")

    def _acquire_port(self) -> Generator:
        while self._port_held:
            self._actions_want_port = True
            yield self._port_waiter.read()
        self._port_held = True

    def _send_replies(self) -> Generator:
        interp = self.interp
        replies, interp.replies = interp.replies, []
        for request, content in replies:
            self.messages_sent += 1
            yield from self.port.reply(request, Performative.INFORM, content)

    def _poll_futures(self) -> Generator:
        pending = []
        for future, reply_name, content_name in self._futures:
            ready = yield from future.ready()
            if ready:
                reply = yield from future.result()
                self._believe_reply(reply, reply_name)
            else:
                pending.append((future, reply_name, content_name))
        self._futures = pending

    def _believe_reply(self, reply: Any, reply_name: str | None) -> None:
        self.messages_received += 1
        interp = self.interp
        interp.take_messages([reply])
        if reply_name is not None:
            content = reply.content
            value = content[1] if type(content) is tuple and len(content) == 2 else content
            interp.believe(reply_name, value, reply.sender)

    def send(self, kind: str, to: Any, content: Any, mode: str, timeout: Any, reply_name: str | None,
             express: bool) -> Generator:
        """Send a communicative action in its ABCM/1 mode (called from the actions process).

        An INFORM that answers the now/future REQUEST being carried out goes as its reply. A
        now-type send that times out makes the agent believe `timeout(name)` true (name: the
        fact or the action's name); a reply makes it false and is believed as an INFORM. A
        future-type send `as r` believes the reply, and `B(r, value)`, at the first tick after it lands.
        """
        if not isinstance(to, str):
            raise RuntimeModelError(f"agent {self.name!r} sends {kind} to {to!r}, which is not an agent name")
        if to != self.name and not (to in self._connected if self._connected is not None
                                    else self.port.bus.connected(self.name, to)):
            raise RuntimeModelError(
                f"agent {self.name!r} sends to {to!r} but has no channel to it: list {to!r} in the "
                f"agent's talks_to (the system connects only agents that name each other in sends)")
        performative = Performative(kind)
        interp = self.interp
        if interp.instructions:                # a message leaves after the work that made it
            spent, interp.instructions = interp.instructions, 0.0
            yield compute(instructions=spent)
        yield from self._acquire_port()
        try:
            self.messages_sent += 1
            current = interp.current
            request = current.request if current is not None else None
            if (kind == "INFORM" and request is not None and request.sender == to
                    and request.mode.value != "past"):
                current.request = None
                yield from self.port.reply(request, performative, content, express=express)
                return True
            if mode == "past":
                yield from self.port.send(to, performative, content, express=express)
                return True
            name = _content_name(kind, content)
            if mode == "now":
                reply = yield from self.port.ask(to, performative, content, float(timeout), express=express)
                if reply is TIMEOUT:       # an event, not a failure: the timeout belief says it
                    interp.believe(("timeout", name), True, "self")
                    return True
                interp.believe(("timeout", name), False, "self")
                self._believe_reply(reply, None)
                return True
            future = yield from self.port.ask_later(to, performative, content, express=express)
            self._futures.append((future, reply_name, name))
            return True
        finally:
            self._port_held = False

    def _plain_primitive(self, action: Any) -> tuple | None:
        """(name, binding, args) when `action` calls a primitive whose binding is a plain function."""
        is_tuple = type(action) is tuple
        name = action[0] if is_tuple and action else action
        try:
            binding = self._plain[name]
        except KeyError:
            binding = None
            if name in self.interp.compiled.primitives and not self.bindings[name].is_generator:
                binding = self.bindings[name]
            self._plain[name] = binding
        except TypeError:                      # an unhashable action value: not a primitive call
            return None
        if binding is None:
            return None
        return name, binding, (action[1:] if is_tuple else ())

    def _call_plain(self, name: str, binding: Binding, args: tuple) -> Any:
        """call_primitive for a plain function binding (same charge and trace, no generator)."""
        interp = self.interp
        interp.instructions += interp.costs.primitive if binding.instructions is None else binding.instructions
        trace = self.kernel._trace
        if trace is not None:
            trace.emit("action", agent=self.name, action=name, args=list(args))
        return binding.fn(self.ctx, *args)

    def call_primitive(self, name: str, args: tuple) -> Generator:
        """Run the Python binding of primitive action `name` with the agent's context."""
        binding = self.bindings[name]
        interp = self.interp
        interp.instructions += interp.costs.primitive if binding.instructions is None else binding.instructions
        if binding.is_generator and interp.instructions:
            # a generator may wait or talk: its start must already be late by the work before it
            spent, interp.instructions = interp.instructions, 0.0
            yield compute(instructions=spent)
        trace = self.kernel.trace
        if trace is not None:
            trace.emit("action", agent=self.name, action=name, args=list(args))
        result = binding.fn(self.ctx, *args)
        if binding.is_generator:
            result = yield from (result if self.cpu_budget_s is None else self._budgeted(name, result))
        return result

    cpu_budget_s: float | None = None
    """Virtual CPU time one primitive action may charge before it is stopped as a runaway
    (RunawayAction); None: no limit. Set per agent by the scenario wiring."""

    def _budgeted(self, name: str, action: Generator) -> Generator:
        """Drive a generator action, adding up the CPU its compute commands charge; past the
        budget, close it and raise RunawayAction naming the agent and the action."""
        from .channels import Compute, ComputeThenWait
        from .errors import RunawayAction

        cpu = self.kernel.processors.get(self.kernel.network.node_of(self.port.processor)) \
            if self.kernel.network is not None and self.port.processor is not None else None
        cost = cpu.cost if cpu is not None else None
        budget, charged = self.cpu_budget_s, 0.0
        value: Any = None
        error: BaseException | None = None
        while True:
            try:
                cmd = action.throw(error) if error is not None else action.send(value)
            except StopIteration as stop:
                return stop.value
            error = None
            if cmd.__class__ is Compute or cmd.__class__ is ComputeThenWait:
                charged += cmd.seconds + (cost.seconds(cmd.instructions, cmd.flops) if cost is not None
                                          else cmd.instructions / 10e6 + cmd.flops / 1.5e6)
                if charged > budget:
                    action.close()
                    raise RunawayAction(self.name, name, charged, budget)
            try:
                value = yield cmd
            except GeneratorExit:
                action.close()
                raise
            except BaseException as exc:      # thrown in by the kernel (poison): pass it on
                error = exc


def _content_name(kind: str, content: Any) -> Any:
    """The name a now-type timeout is believed under: the INFORM's fact, the action's name."""
    if kind == "INFORM":
        fact = content[0] if type(content) is tuple and len(content) == 2 else content
    else:
        fact = content
    return fact[0] if type(fact) is tuple and fact else fact


def _poke(channel: Any) -> Generator:
    yield channel.write(None)
