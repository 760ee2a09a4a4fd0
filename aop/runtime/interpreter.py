"""The AGENT0 interpreter: an agent's compiled program and the named stages of its cycle.

`CompiledAgent` is built once per AST (conditions, patterns and plans as closures) and shared by
every agent made from it. `Interpreter` is one agent's mind at work. At each tick the control
module (agent.py) calls, in order:

1. `take_messages(messages)` — express first (the mail box's order): INFORM updates beliefs (the
   sender as source) and fires INFORM rules, REQUEST fires REQUEST rules, REFRAIN adds a commitment
   to the sender not to do the action, UNREQUEST drops the matching commitments to the sender and
   fires UNREQUEST rules; then the rules whose message condition is a conjunction, over the
   messages taken together;
2. `fire_rules()` — the commitment rules without a message condition whose mental condition holds;
3. `update_capabilities()` — recompute the capable actions from the beliefs and drop every pending
   commitment no longer capable (standing ones stay: they run when capable);
4. `due_commitments()` — the commitments due now (those made for a later time wait, pending), made
   ones first in the order made, then the standing ones; handed to the actions process, which runs
   them (`execute`) concurrently with the next ticks' updating of the data bases. Each is checked
   again for capability when its turn comes (`prepare`): an incapable one is refused, a standing one
   already fulfilled in its tick (its action ran, directly or inside another) is skipped.

A commitment rule whose action is not capable is refused (AGENT0: commit only to what you can do).
A commitment whose action stops at a step it cannot do ends as failed.
Costs are counted in instructions (`InterpreterCosts`) and charged by the agent's processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Generator

from aop.lang import ast

from . import compile as c
from .mental import Commitment, MentalState, show_value
from .plans import Plan, plan


@dataclass(frozen=True)
class InterpreterCosts:
    """Virtual CPU charged for the interpreter's own work, in instructions (T800: 10 MIPS).

    Rough counts of a compiled interpreter on a transputer: a tick's fixed overhead, each message
    handled, each commitment rule and capability rule evaluated, each belief written, each macro
    expanded, each send; `primitive` is the default for a primitive action whose binding gives none.
    """

    tick: float = 200
    message: float = 300
    rule: float = 150
    capability: float = 100
    belief_update: float = 80
    macro_expansion: float = 120
    send: float = 250
    primitive: float = 1000


@dataclass(frozen=True)
class _Rule:
    kind: str | None               # message kind, or None for a mental-condition rule
    sender: Any                    # pattern
    content: Any                   # pattern
    value: Any                     # pattern or None
    condition: Any                 # condition fn or None
    commitments: tuple             # ((agent term fn, action node, action value fn, due fn|None), ...)
    span: ast.Span
    patterns: tuple = ()           # a conjunction: ((kind, sender, content, value) patterns, ...)


@dataclass(frozen=True)
class _Capability:
    action: Any                    # pattern
    action_term: Any               # term fn (to list the capabilities)
    condition: Any                 # condition fn or None
    span: ast.Span
    variables: tuple = ()          # the target's variables (listed as ?name when left unbound)


@dataclass(frozen=True)
class _Derivation:
    """The belief rules of one derived name, in written order, and the names their conditions read."""

    key: Any                       # the fact's name (a compound's functor), None: variable facts
    rules: tuple                   # ((condition fn, fact term fn, value term fn), ...)
    reads: frozenset               # belief names read ("*": any)
    reads_time: bool


@dataclass(frozen=True)
class _Macro:
    params: tuple[str, ...]
    body: Plan


DEFAULT_TICK_WORK = 10_000
"""Most rule solutions one tick considers by default (a scenario sets `limits.tick_work`): a condition
joining many beliefs can have more solutions than a tick could ever fire."""


class CompiledAgent:
    """An agent's AST compiled for the interpreter: rules, capability rules, macros, initial state."""

    def __init__(self, agent: ast.Agent):
        self.ast = agent
        self.name = agent.name
        self.period = float(agent.period.value)
        self.initial_beliefs = []
        for b in agent.beliefs:
            fact = c.constant(b.fact)
            value = True if b.value is None else c.constant(b.value)
            at = None if b.time is None else c.constant(b.time)
            self.initial_beliefs.append((fact, value, at))
        self.initial_commitments = [(c.constant(o.agent), c.constant(c.action_term(o.action)),
                                     isinstance(o.action, ast.Refrain),
                                     c.term(o.due) if o.due is not None else None)
                                    for o in agent.commitments]
        self.capabilities = [_Capability(c.pattern(c.action_term(r.action)), c.term(c.action_term(r.action)),
                                         c.condition(r.condition) if r.condition is not None else None,
                                         r.span, tuple(sorted(c.variables(c.action_term(r.action)))))
                             for r in agent.capabilities]
        rules = [self._rule(r) for r in agent.rules]
        self.message_rules = {kind: [r for r in rules if r.kind == kind and not r.patterns]
                              for kind in ("INFORM", "REQUEST", "UNREQUEST")}
        self.conjunction_rules = [r for r in rules if r.patterns]
        self.mental_rules = [r for r in rules if r.kind is None and not r.patterns]
        # macros whose capability a rule states by name: those rules decide, not the macro's body
        self.governed = {r.action.name for r in agent.capabilities if isinstance(r.action, ast.Call)}
        self.macros = {m.name: _Macro(tuple(p.name for p in m.params), plan(m.body)) for m in agent.macros}
        self.primitives = {a.name: len(a.params) for a in agent.actions}
        # whether a capability can change with the commitments alone (a CMT condition in a rule)
        self.capabilities_read_commitments = any(
            _mentions(r.condition, ast.Commitment) for r in agent.capabilities if r.condition is not None)
        # no capability rule reads a belief (no condition, no belief reference in its action): the
        # capability list is the same at every stage 3 (it is still charged per rule evaluated)
        self.capabilities_static = all(r.condition is None and not _mentions(r.action, ast.BeliefRef)
                                       for r in agent.capabilities)
        # whether a capability can change with the time alone (`now` in a capability rule)
        self.capabilities_read_time = any(_mentions((r.condition, r.action), ast.Now)
                                          for r in agent.capabilities)
        # whether the time alone can make a rule fire or a capability change: then every tick runs
        # the stages (an unchanged mind is not idle) and the agent never sleeps
        self.reads_time = self.capabilities_read_time or any(
            _mentions(r.condition, ast.Now) for r in agent.rules if not r.messages)
        self.commitment_plans: dict[Any, Plan] = {}
        self.derivations = _derivations(agent.derived)
        self.derived_keys = frozenset(d.key for d in self.derivations if d.key is not None)
        self.derived_read_time = any(d.reads_time for d in self.derivations)
        self.reads_time = self.reads_time or self.derived_read_time

    @staticmethod
    def _rule(rule: ast.CommitRule) -> _Rule:
        pairs = tuple((c.term(o.agent), o.action, c.term(c.action_term(o.action)),
                       c.term(o.due) if o.due is not None else None) for o in rule.commitments)
        cond = c.condition(rule.condition) if rule.condition is not None else None
        if not rule.messages:
            return _Rule(None, None, None, None, cond, pairs, rule.span)
        patterns = tuple(
            (m.kind, c.pattern(m.sender),
             c.pattern(m.content if m.kind == "INFORM" else c.action_term(m.content)),
             c.pattern(m.value) if m.value is not None else None) for m in rule.messages)
        kind, sender, content, value = patterns[0]
        return _Rule(kind, sender, content, value, cond, pairs, rule.span,
                     patterns if len(patterns) > 1 else ())


def head(value: Any) -> Any:
    """The name of an action value: `"emerge"` for `"emerge"`, `"set.pitch"` for `("set.pitch", 0.1)`."""
    return value[0] if type(value) is tuple and value else value


_COMBINATORS = frozenset({"OR", "ELSE", "THEN"})
_SENDS = frozenset({"INFORM", "REQUEST", "UNREQUEST", "REFRAIN", "BELIEVE", "FORGET"})


class Interpreter:
    """One agent's mind at work: the mental state, the cycle's stages, and action execution.

    `host` is the RuntimeAgent that owns it (its port, kernel, bindings); `choice` is "first" or
    "random" (OR among capable alternatives), `rng` the agent's numpy Generator.
    """

    def __init__(self, compiled: CompiledAgent, name: str, host: Any, costs: InterpreterCosts,
                 choice: str = "first", rng: Any = None, history_length: int = 16):
        self._chooser = None
        if not isinstance(choice, str):    # a decision controller (aop.verify.control) picks ORs
            self._chooser, choice = choice.bind_or(name), "random"
        if choice not in ("first", "random"):
            raise ValueError(f"choice policy must be 'first' or 'random', not {choice!r}")
        self.compiled = compiled
        self.name = name
        self.host = host
        self.costs = costs
        self.choice = choice
        self._rng = rng                    # a Generator, or a zero-argument function making one
        self.mind = MentalState(name)
        self.mind.beliefs.history_length = history_length
        self.beliefs = self.mind.beliefs
        self.commitments = self.mind.commitments
        self.instructions = 0.0            # charged by the host at its next compute
        self.work = 0                      # rule solutions considered in this tick (reset by fire_rules)
        self.work_limit: int | None = DEFAULT_TICK_WORK   # most of them in one tick; None: no bound
        self.replies: list = []            # (request message, content) the control module sends
        self.current: Commitment | None = None
        self.express = 0                   # express messages in the inbox not yet taken (host's on_arrival)
        self._cap_cache: dict = {}
        self._always: set = set()          # actions an unconditional capability rule allows (unless refrained)
        self._cap_version = (-1, -1)       # (beliefs version, commitments version or -1) of the cache
        self._caps_version = (-1, -1)      # the same, for mind.capabilities
        self._caps_static = None           # the capability list when no capability rule reads a belief
        self._expanding: set = set()
        self._refrains = 0
        self._trace = None
        self._trace_expand = None          # the trace when it records "expand" events, else None
        self.next_due = math.inf           # the earliest due time of a pending timed commitment
        self.failure: str | None = None    # why the running commitment's action could not be done
        self._ran: set = set()             # action values run for the commitments of tick _ran_tick
        self._ran_tick = -1
        self._unanswered: list = []        # now/future REQUESTs no single-message rule took (this batch)
        self.mind.capable = self.capable
        self.beliefs.clock = lambda: host.kernel.now
        # belief rules: what each derivation gave last (key → {fact: value}) and the beliefs'
        # version they were derived at
        self._derived: dict = {}
        self._derived_version = -1
        self._derived_time = math.nan
        self._deriving = False
        if compiled.derivations:
            self.beliefs.changed = set()

    @property
    def rng(self) -> Any:
        """The agent's numpy Generator (made on first use when the host passed a factory)."""
        rng = self._rng
        if callable(rng) and not hasattr(rng, "integers"):
            rng = self._rng = rng()
        return rng

    def _capability_version(self) -> tuple[int, int]:
        """What the capabilities depend on: the beliefs' version, and the commitments' version when a
        capability rule reads commitments or a refrain is held (otherwise -1: commitments do not matter)."""
        if self.compiled.capabilities_read_time:     # `now` in a rule: no caching across time
            return self.beliefs.version, self.commitments.version, self.host.kernel.now
        if self._refrains or self.compiled.capabilities_read_commitments:
            return self.beliefs.version, self.commitments.version
        return self.beliefs.version, -1

    # ------------------------------------------------------------------------- mental updates

    def start(self, trace: Any, now: float, extra_beliefs: dict | None = None) -> None:
        """Load the initial data bases (beliefs, standing commitments) at time `now`."""
        self._trace = trace
        self._trace_expand = _wanting(trace, "expand")
        for fact, value, at in self.compiled.initial_beliefs:
            self.believe(fact, value, "initial", at)
        for fact, value in (extra_beliefs or {}).items():
            self.believe(fact, value, "initial")
        for to, action, refrain, due_fn in self.compiled.initial_commitments:
            if due_fn is not None and not refrain:      # `OBL(agent, action at T)`: once, at T
                due = self._due_time(due_fn, {}, action)
                if due is not None:
                    self.commit(to, action, None, due)
                continue
            commitment = self.commitments.new(to, action, now, now, standing=True,
                                              kind="refrain" if refrain else "do")
            if refrain:
                commitment.action = action[1]
                self._refrains += 1
            self.commitments.hold(commitment)
            self._emit("commit", id=commitment.ident, to=to, action=commitment.action,
                       standing=True, commitment_kind=commitment.kind)
        self.derive()                      # the belief rules over the initial beliefs, at the start

    def believe(self, fact: Any, value: Any, source: str, at: Any = None) -> None:
        """Newest wins: replace the belief about `fact`, keeping its source and time."""
        self.beliefs.set(fact, value, self.host.kernel.now, source, at)
        self.instructions += self.costs.belief_update
        if self._trace is not None:
            self._trace.emit("belief", agent=self.name, fact=fact, value=value, source=source, at=at)

    def forget(self, fact: Any) -> None:
        """Stop believing anything about `fact`."""
        self.instructions += self.costs.belief_update
        if self.beliefs.forget(fact) and self._trace is not None:
            self._trace.emit("forget", agent=self.name, fact=fact)

    def update_belief(self, value: Any) -> bool:
        """Carry out a BELIEVE / FORGET action value at once (source "self")."""
        if value[0] == "FORGET":
            self.forget(value[1])
        else:
            self.believe(value[1], value[2], "self", value[3] if len(value) > 3 else None)
        self.derive()
        return True

    def derive(self, tick: bool = False) -> None:
        """Bring the derived beliefs up to date: the belief rules whose conditions read a belief
        changed since they last ran, in order of what they read, each derived fact set (source
        "derived") or forgotten only if it changed. `tick`: the cycle's own call (after the
        messages, before the rules), which also re-runs the rules that read `now` once per tick."""
        compiled = self.compiled
        if not compiled.derivations or self._deriving:
            return
        beliefs = self.beliefs
        now = self.host.kernel.now
        timed = tick and compiled.derived_read_time and now != self._derived_time
        if beliefs.version == self._derived_version and not timed:
            return
        self._deriving = True
        try:
            changed = beliefs.changed
            first = self._derived_version < 0
            for d in compiled.derivations:
                if not (first or (timed and d.reads_time) or "*" in d.reads or d.key in changed
                        or not d.reads.isdisjoint(changed)):
                    continue
                self._run_derivation(d)
            changed.clear()
            self._derived_version = beliefs.version
            if timed or first:
                self._derived_time = now
        finally:
            self._deriving = False

    def _run_derivation(self, d: "_Derivation") -> None:
        beliefs = self.beliefs
        values: dict = {}
        for cond, fact_fn, value_fn in d.rules:
            self.instructions += self.costs.rule
            for env in cond({}, self):
                try:
                    fact, value = fact_fn(env, beliefs), value_fn(env, beliefs)
                except c.Unbound:
                    continue
                if fact not in values:
                    values[fact] = value
                if d.key is not None:
                    break
            if d.key is not None and values:
                break                                  # the first rule that holds gives the value
        old = self._derived.get(d.key, {})
        for fact in old:
            if fact not in values:
                self.forget(fact)
        for fact, value in values.items():
            record = beliefs.records.get(fact)
            if record is None or record.source != "derived" or not c.same(record.value, value):
                self.believe(fact, value, "derived")
        self._derived[d.key] = values

    def _emit(self, kind: str, **fields: Any) -> None:
        if self._trace is not None:
            self._trace.emit(kind, agent=self.name, **fields)

    def note(self, what: str, detail: str) -> None:
        """A trace note about macro expansion (a stop or an empty choice); the first one of a
        commitment is why it failed."""
        if self.failure is None:
            self.failure = f"{what}: {detail}"
        self._emit("expand", what=what, detail=detail)

    # ------------------------------------------------------------------- stage 1: messages

    def take_messages(self, messages: list) -> None:
        """Stage 1: handle the messages taken from the mail box, in the order given (express first)."""
        for msg in messages:
            self.instructions += self.costs.message
            performative = msg.performative.value
            content = msg.content
            if performative == "INFORM":
                fact, value = _fact_value(content)
                self.believe(fact, value, msg.sender)
                self._fire_message_rules("INFORM", msg, fact, value)
            elif performative == "REQUEST":
                self._fire_message_rules("REQUEST", msg, content, None)
            elif performative == "REFRAIN":
                # committing not to act is always possible: held until the sender unrequests it
                if self.commitments.find(msg.sender, content, "refrain") is None:
                    self.refrain(content, msg.sender)
            else:
                self._unrequest(msg)
                self._fire_message_rules("UNREQUEST", msg, content, None)
        if self.compiled.conjunction_rules:
            unanswered = self._unanswered
            self._unanswered = []
            used = self._fire_conjunctions(messages)
            for msg in unanswered:
                if not any(m is msg for m in used):
                    self.replies.append((msg, (("refused", msg.content), "no rule")))
        self.derive()

    def _fire_conjunctions(self, messages: list) -> list:
        """The rules whose message condition is a conjunction: each combination of distinct
        messages, taken together, that matches all its patterns (bindings shared), and then the
        mental condition."""
        fired: list = []
        for rule in self.compiled.conjunction_rules:
            self.instructions += self.costs.rule
            for env, used in self._match_patterns(rule.patterns, 0, messages, {}, ()):
                solutions = (env,) if rule.condition is None else rule.condition(env, self)
                request = next((m for m in used if m.performative.value == "REQUEST"), None)
                for solution in solutions:
                    fired.extend(used)
                    self._commit_pairs(rule, solution, request)
        return fired

    def _match_patterns(self, patterns: tuple, k: int, messages: list, env: dict, used: tuple):
        if k == len(patterns):
            yield env, used
            return
        kind, sender, content, value = patterns[k]
        for msg in messages:
            if msg.performative.value != kind or any(m is msg for m in used):
                continue
            bound = sender(msg.sender, env)
            if bound is None:
                continue
            if kind == "INFORM":
                fact, fact_value = _fact_value(msg.content)
                bound = content(fact, bound)
                if bound is not None and value is not None:
                    bound = value(fact_value, bound)
            else:
                bound = content(msg.content, bound)
            if bound is not None:
                yield from self._match_patterns(patterns, k + 1, messages, bound, used + (msg,))

    def _fire_message_rules(self, kind: str, msg: Any, content: Any, value: Any) -> None:
        fired = False
        for rule in self.compiled.message_rules[kind]:
            self.instructions += self.costs.rule
            env = rule.sender(msg.sender, {})
            if env is None:
                continue
            env = rule.content(content, env)
            if env is None:
                continue
            if rule.value is not None:
                env = rule.value(value, env)
                if env is None:
                    continue
            if rule.condition is None:
                solutions = (env,)
            else:
                solutions = rule.condition(env, self)
            for solution in solutions:
                fired = True
                self.work += 1
                if self.work_limit is not None and self.work > self.work_limit:
                    return self._work_exceeded(rule)
                self._commit_pairs(rule, solution, msg if kind == "REQUEST" else None)
        if not fired and kind == "REQUEST" and msg.mode.value != "past":
            if self.compiled.conjunction_rules:      # a conjunction of the batch may still take it
                self._unanswered.append(msg)
            else:
                self.replies.append((msg, (("refused", content), "no rule")))

    def _unrequest(self, msg: Any) -> None:
        action = msg.content
        for commitment in list(self.commitments.held):
            if commitment.to == msg.sender and (commitment.action == action or (
                    commitment.kind == "refrain" and ("REFRAIN", commitment.action) == action)):
                self._end(commitment, "dropped", f"unrequested by {msg.sender}")

    # ------------------------------------------------------------------- stage 2: mental rules

    def fire_rules(self) -> None:
        """Stage 2: every commitment rule without a message condition whose mental condition holds."""
        if self.compiled.derivations:
            self.derive(tick=True)
        for rule in self.compiled.mental_rules:
            self.instructions += self.costs.rule
            solutions = (({},) if rule.condition is None else rule.condition({}, self))
            for solution in solutions:
                self.work += 1
                if self.work_limit is not None and self.work > self.work_limit:
                    self._work_exceeded(rule)
                    break
                self._commit_pairs(rule, solution, None)
            if self.work_limit is not None and self.work > self.work_limit:
                break
        self.work = 0

    def _work_exceeded(self, rule: Any) -> None:
        """The tick-work bound was passed: the rest of this tick's rule firing is skipped (traced once)."""
        if self.work == self.work_limit + 1 and self._trace is not None:
            self._trace.emit("tick_work_exceeded", agent=self.name, limit=self.work_limit,
                             rule=f"{rule.span.file}:{rule.span.line}")

    def _commit_pairs(self, rule: _Rule, env: dict, request: Any) -> None:
        beliefs = self.beliefs
        for to_fn, node, action_fn, due_fn in rule.commitments:
            try:
                to, action = to_fn(env, beliefs), action_fn(env, beliefs)
            except c.Unbound as exc:
                self._emit("refuse", to=None, action=show_value(node), why=f"unbound {exc}")
                continue
            due = None
            if due_fn is not None:
                due = self._due_time(due_fn, env, action)
                if due is None:
                    continue
            self.commit(to, action, request, due)

    def _due_time(self, due_fn: Any, env: dict, action: Any) -> float | None:
        """The value of a due time (`at TIME`), or None (traced as a refusal) when it has none."""
        try:
            due = due_fn(env, self.beliefs)
        except c.Unbound as exc:
            self._emit("refuse", to=None, action=action, why=f"due time unknown: {exc}")
            return None
        if not c.is_number(due):
            self._emit("refuse", to=None, action=action, why=f"due time {show_value(due)} is not a number")
            return None
        return float(due)

    def commit(self, to: str, action: Any, request: Any = None, due: float | None = None) -> Commitment | None:
        """Add a commitment to `to` for `action` if capable; otherwise record it as refused. With
        `due` later than now the commitment is timed: it waits, pending, until then."""
        now = self.host.kernel.now
        if type(action) is tuple and action and action[0] == "REFRAIN":
            inner = action[1]
            if self.commitments.find(to, inner, "refrain") is None:
                self.refrain(inner, to)
            return None
        existing = self.commitments.find(to, action) if self.commitments.held else None
        if existing is not None:
            if existing.request is None:
                existing.request = request
            return existing
        timed = due is not None and due > now
        commitment = self.commitments.new(to, action, due if timed else now, now, request=request)
        commitment.timed = timed
        if not self.capable(action):
            self.commitments.end(commitment, "refused", "not capable")
            if timed:
                self._emit("refuse", id=commitment.ident, to=to, action=action, why="not capable",
                           due=due)
            else:
                self._emit("refuse", id=commitment.ident, to=to, action=action, why="not capable")
            self._answer(commitment, "refused")
            return None
        self.commitments.hold(commitment)
        if self._trace is not None:
            if timed:
                self._trace.emit("commit", agent=self.name, id=commitment.ident, to=to, action=action,
                                 standing=False, commitment_kind="do", due=due)
            else:
                self._trace.emit("commit", agent=self.name, id=commitment.ident, to=to, action=action,
                                 standing=False, commitment_kind="do")
        if timed and due < self.next_due:
            self.next_due = due
        return commitment

    def _recompute_next_due(self) -> None:
        self.next_due = min((cm.due for cm in self.commitments.held
                             if cm.timed and cm.status == "pending"), default=math.inf)

    def refrain(self, action: Any, to: str) -> None:
        """Commit not to do `action` (held until unrequested): it counts as not capable."""
        now = self.host.kernel.now
        commitment = self.commitments.new(to, action, now, now, standing=True, kind="refrain")
        self.commitments.hold(commitment)
        self._refrains += 1
        self._emit("commit", id=commitment.ident, to=to, action=action, standing=True,
                   commitment_kind="refrain")

    def _end(self, commitment: Commitment, status: str, why: str) -> None:
        if commitment.kind == "refrain":
            self._refrains -= 1
        waiting = commitment.timed and commitment.status == "pending"
        self.commitments.end(commitment, status, why)
        if waiting:
            self._recompute_next_due()
        if self._trace is not None:
            kind = {"dropped": "drop", "refused": "refuse"}.get(status, status)
            if commitment.timed:
                self._trace.emit(kind, agent=self.name, id=commitment.ident, to=commitment.to,
                                 action=commitment.action, why=why, due=commitment.due)
            else:
                self._trace.emit(kind, agent=self.name, id=commitment.ident, to=commitment.to,
                                 action=commitment.action, why=why)
        if status != "done":
            self._answer(commitment, status)

    def _answer(self, commitment: Commitment, status: str) -> None:
        """Answer a now/future REQUEST that will not be carried out, so the asker need not wait."""
        request = commitment.request
        if request is not None and request.mode.value != "past":
            commitment.request = None
            self.replies.append((request, ((status, commitment.action), commitment.why or status)))

    # ---------------------------------------------------------------- stage 3: capabilities

    def update_capabilities(self) -> None:
        """Stage 3: recompute the capable actions; drop held commitments no longer capable."""
        version = self._capability_version()
        if self._caps_version != version:
            compiled = self.compiled
            if compiled.capabilities_static and self._caps_static is not None:
                # nothing a capability rule reads can have changed: same list, same charge
                self.instructions += self.costs.capability * len(compiled.capabilities)
                self.mind.capabilities = list(self._caps_static)
            else:
                caps = []
                for rule in compiled.capabilities:
                    self.instructions += self.costs.capability
                    solutions = ({},) if rule.condition is None else rule.condition({}, self)
                    for env in solutions:
                        value = _instantiate(rule, env, self.beliefs)
                        if value not in caps:
                            caps.append(value)
                self.mind.capabilities = caps
                if compiled.capabilities_static:
                    self._caps_static = tuple(caps)
            self._caps_version = version
        held = self.commitments.held
        if not held:
            return
        capable = self.capable
        now = self.host.kernel.now
        # a timed commitment due now is checked when it runs (stage 4): refused if not capable then
        lost = [cm for cm in held if cm.kind == "do" and cm.status == "pending" and not cm.standing
                and not (cm.timed and cm.due <= now) and not capable(cm.action)]
        for commitment in lost:
            if commitment.status == "pending":
                self._end(commitment, "dropped", "no longer capable")

    def capable(self, action: Any) -> bool:
        """Whether the agent can do `action` now: not refrained, and a capability rule allows it,
        or it is a macro with a capable expansion (unless a capability rule names the macro: then
        only such rules decide), a combinator with a capable expansion, or a communicative action."""
        if not self._refrains:
            try:
                if action in self._always:     # no belief or commitment can change that
                    return True
            except TypeError:
                pass
        if self._derived_version != self.beliefs.version:
            self.derive()
        version = self._capability_version()
        if version != self._cap_version:
            self._cap_cache.clear()
            self._cap_version = version
        try:
            return self._cap_cache[action]
        except KeyError:
            pass
        except TypeError:        # an unhashable value (a list from Python): no caching
            return self._capable(action)
        result = self._capable(action)
        if version == self._capability_version():
            self._cap_cache[action] = result
        return result

    def _capable(self, action: Any) -> bool:
        if self._refrains and self._refrained(action):
            return False
        for rule in self.compiled.capabilities:
            env = rule.action(action, {})
            if env is None:
                continue
            if rule.condition is None:
                try:
                    self._always.add(action)
                except TypeError:
                    pass
                return True
            if c.holds(rule.condition, env, self) is not None:
                return True
        name = head(action)
        macro = self.compiled.macros.get(name)
        if macro is not None and name not in self.compiled.governed:
            if action in self._expanding:
                return False
            env = _bind_params(macro.params, action)
            if env is None:
                return False
            self._expanding.add(action)
            try:
                return macro.body.capable(env, self)
            finally:
                self._expanding.discard(action)
        if name in _SENDS and type(action) is tuple:
            return True
        if name in _COMBINATORS and type(action) is tuple and len(action) > 1:
            if name == "THEN":
                return self.capable(action[1])
            return any(self.capable(a) for a in action[1:])
        return False

    def _refrained(self, action: Any) -> bool:
        return any(cm.kind == "refrain" and cm.action == action for cm in self.commitments.held)

    def refrained_send(self, kind: str) -> bool:
        return bool(self._refrains) and any(cm.kind == "refrain" and head(cm.action) == kind
                                            for cm in self.commitments.held)

    # ------------------------------------------------------------------ stage 4: execution

    def due_commitments(self) -> list[Commitment]:
        """Stage 4: the held commitments due now (not already running), marked active: the made
        ones in the order made, then the standing ones."""
        now = self.host.kernel.now
        due, standing = [], None
        for commitment in self.commitments.held:
            if commitment.kind == "do" and commitment.status == "pending" and commitment.due <= now:
                commitment.status = "active"
                if commitment.standing:
                    if standing is None:
                        standing = [commitment]
                    else:
                        standing.append(commitment)
                else:
                    due.append(commitment)
        if self.next_due <= now:
            self._recompute_next_due()
        if standing is not None:
            due.extend(standing)
        return due

    def prepare(self, commitment: Commitment, tick: int) -> bool:
        """When a due commitment's turn comes (tick: the tick that handed it over): whether to run it.

        A commitment dropped meanwhile is not run. A standing one is skipped (pending again) when its
        action already ran for a commitment of the same tick, directly or inside another action
        (it is fulfilled), or when it is not capable. Another one that is no longer capable is
        refused ("not capable when due": an earlier action, or a belief update, took its capability).
        """
        if commitment.status != "active":
            return False
        if tick != self._ran_tick:
            self._ran.clear()
            self._ran_tick = tick
        action = commitment.action
        if commitment.standing:
            try:
                fulfilled = action in self._ran
            except TypeError:
                fulfilled = False
            if fulfilled or not self.capable(action):
                commitment.status = "pending"
                return False
        elif not self.capable(action):
            self._end(commitment, "refused", "not capable when due")
            return False
        try:
            self._ran.add(action)
        except TypeError:
            pass
        return True

    def execute(self, commitment: Commitment, tick: int = -1) -> Generator:
        """Run one commitment's action (in the actions process) and settle its status."""
        if not self.prepare(commitment, tick):
            return
        self.current = commitment
        self.failure = None
        try:
            ok = yield from self.run_value(commitment.action)
        finally:
            self.current = None
        self.settle(commitment, ok is not False)

    def settle(self, commitment: Commitment, ok: bool = True) -> None:
        """After running `commitment`: a standing one is pending again, another one is done (and a
        now/future request answered) or, if its action stopped at a step it could not do, failed;
        one dropped while running stays dropped."""
        if commitment.status != "active":      # dropped while running (UNREQUEST)
            return
        if commitment.standing:
            commitment.status = "pending"
            commitment.due = self.host.kernel.now
            if not ok and self._trace is not None:
                self._trace.emit("failed", agent=self.name, id=commitment.ident, to=commitment.to,
                                 action=commitment.action, why=self.failure or "not carried out",
                                 standing=True)
        elif ok:
            request = commitment.request
            if request is not None and request.mode.value != "past":
                commitment.request = None
                self.replies.append((request, (("done", commitment.action), True)))
            self._end(commitment, "done", "executed")
        else:
            self._end(commitment, "failed", self.failure or "not carried out")

    def still_committed(self) -> bool:
        """False once the running commitment was dropped (checked at each step of a sequence)."""
        return self.current is None or self.current.status == "active"

    def take_express(self) -> Generator:
        """At an action boundary (`self.express` set): the take-messages stage for the express
        messages only, through the host (RuntimeAgent.take_express)."""
        return (yield from self.host.take_express())

    def current_to(self) -> str:
        return self.current.to if self.current is not None else self.name

    def run_value(self, action: Any) -> Generator:
        """Run an action value: a primitive, a macro call, or a combinator / send value. Returns
        False when it could not be carried out (a step or every alternative not capable)."""
        try:
            self._ran.add(action)              # what ran in this tick: fulfils standing commitments
        except TypeError:
            pass
        name = head(action)
        compiled = self.compiled
        if name in compiled.primitives:
            args = action[1:] if type(action) is tuple else ()
            yield from self.host.call_primitive(name, args)
            self.derive()
            return True
        macro = compiled.macros.get(name)
        if macro is not None:
            env = _bind_params(macro.params, action)
            if env is None:
                raise c.Unbound(f"macro {name} takes {len(macro.params)} argument(s): {show_value(action)}")
            self.instructions += self.costs.macro_expansion
            if self._trace_expand is not None:
                self._trace_expand.emit("expand", agent=self.name, macro=name, args=list(env.values()))
            return (yield from macro.body.run(env, self))
        if type(action) is tuple and name in _COMBINATORS:
            alternatives = [a for a in action[1:]]
            if name == "THEN":
                for k, step in enumerate(alternatives):
                    if self.express:           # an action boundary: express messages first
                        yield from self.host.take_express()
                    if not self.still_committed():
                        return False
                    if not self.capable(step):
                        self.note("sequence stopped", f"step {k + 1} not capable")
                        return False
                    ok = yield from self.run_value(step)
                    if ok is False:
                        return False
                return True
            capable = [a for a in alternatives if self.capable(a)]
            if not capable:
                self.note("none capable", name)
                return False
            pick = capable[0] if name == "ELSE" or self.choice == "first" or len(capable) == 1 \
                else capable[int((self._chooser or self.rng).integers(len(capable)))]
            return (yield from self.run_value(pick))
        if type(action) is tuple and name in ("INFORM", "REQUEST", "UNREQUEST"):
            if name == "INFORM":
                fact = action[2]
                content = (fact, action[3] if len(action) > 3 else self.beliefs.value(fact, True))
            else:
                content = action[2]
            return (yield from self.send(name, action[1], content, "past", None, None, False))
        if type(action) is tuple and name == "REFRAIN":
            self.refrain(action[1], self.current_to())
            return True
        if type(action) is tuple and name in ("BELIEVE", "FORGET"):
            return self.update_belief(action)
        raise c.Unbound(f"agent {self.name} has no action {show_value(action)}")

    def send(self, kind: str, to: Any, content: Any, mode: str, timeout: Any, reply: str | None,
             express: bool) -> Generator:
        """A communicative action through the agent's mail box (see RuntimeAgent.send)."""
        self.instructions += self.costs.send
        ok = yield from self.host.send(kind, to, content, mode, timeout, reply, express)
        self.derive()                          # a reply or a timeout is believed
        return ok


def _mentions(node: Any, kind: type) -> bool:
    """Whether the AST `node` contains a node of class `kind`."""
    if isinstance(node, kind):
        return True
    if isinstance(node, (list, tuple)):
        return any(_mentions(n, kind) for n in node)
    fields = getattr(node, "__dataclass_fields__", None)
    if fields is None:
        return False
    return any(_mentions(getattr(node, f), kind) for f in fields if f != "span")


def _derivations(rules: tuple) -> tuple:
    """The belief rules grouped by derived name, ordered so that a name comes after the derived
    names its rules read (the checker rejects a cycle); rules with a variable fact come last."""
    from aop.lang.checker import derived_key, fact_reads
    groups: dict = {}
    for r in rules:
        groups.setdefault(derived_key(r.belief.fact), []).append(r)
    made = {}
    for key, group in groups.items():
        compiled = tuple((c.condition(r.condition), c.term(r.belief.fact),
                          c.term(r.belief.value) if r.belief.value is not None else (lambda env, b: True))
                         for r in group)
        reads = frozenset().union(*(fact_reads(r.condition) for r in group))
        made[key] = _Derivation(key, compiled, reads, any(_mentions(r.condition, ast.Now) for r in group))
    order: list = []
    visiting: set = set()

    def visit(key: Any) -> None:
        if key in visiting or any(d.key == key for d in order):
            return
        visiting.add(key)
        for dep in sorted(k for k in made[key].reads if k in made and k is not None):
            visit(dep)
        visiting.discard(key)
        order.append(made[key])

    for key in sorted(k for k in made if k is not None):
        visit(key)
    if None in made:
        order.append(made[None])
    return tuple(order)


def _fact_value(content: Any) -> tuple[Any, Any]:
    """INFORM content is `(fact, value)`; a bare fact means `(fact, true)`."""
    if type(content) is tuple and len(content) == 2:
        return content[0], content[1]
    return content, True


def _bind_params(params: tuple[str, ...], action: Any) -> dict | None:
    args = action[1:] if type(action) is tuple else ()
    if len(args) != len(params):
        return None
    return dict(zip(params, args))


def _instantiate(rule: _Capability, env: dict, beliefs: Any) -> Any:
    """The action a capability rule allows, for the list: its value, a variable the condition left
    unbound shown as `?name` (`greet(?who)`: any `greet(...)`)."""
    missing = [name for name in rule.variables if name not in env]
    if missing:
        env = dict(env)
        for name in missing:
            env[name] = "?" + name
    try:
        return rule.action_term(env, beliefs)
    except c.Unbound as exc:
        return f"<{exc}>"


def _wanting(trace: Any, kind: str) -> Any:
    """`trace` if it records events of `kind` (a Trace whose `kinds` holds it, or any recorder
    without a `kinds` filter), else None."""
    if trace is None:
        return None
    kinds = getattr(trace, "kinds", None)
    return trace if kinds is None or kind in kinds else None
