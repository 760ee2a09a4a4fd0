"""Executable actions: each AST action compiled once into a plan with `capable` and `run`.

A plan is shared by every agent made from one AST; the per-agent state lives in the Interpreter
passed as `it`. `run` is a generator (it may yield kernel commands: compute, channel operations).

- ELSE: the first capable alternative, in written order (strict priority);
- OR: one capable alternative by the interpreter's choice policy ("first": the first capable in
  written order; "random": uniform among the capable ones, from the agent's seeded generator);
- THEN (Seq): the steps in order; the sequence stops at a step that is not capable, and fails;
- IF: when its mental condition holds, its action with the condition's bindings; else nothing;
- BELIEVE / FORGET: a private belief update, at once;
- a Call or Var runs the action value it names (a primitive, a macro, or a combinator value).

`run` returns False when the action could not be carried out (a step or every alternative not
capable when reached: the commitment then ends as "failed"), True otherwise.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Generator

from aop.lang import ast

from . import compile as c


class Plan(ABC):
    """An action ready to run: each kind of action node compiles to one subclass."""

    __slots__ = ()

    @abstractmethod
    def capable(self, env: dict, it: Any) -> bool:
        """Whether the agent `it` could carry this action out now, with the bindings `env`."""

    @abstractmethod
    def run(self, env: dict, it: Any) -> Generator:
        """Carry the action out: a generator of kernel commands, run in the agent's process."""


class ValuePlan(Plan):
    """A call (`set.pitch(theta)`, `keep.maneuvering`) or an action variable: run its value."""

    __slots__ = ("value",)

    def __init__(self, node: Any):
        self.value = c.term(c.action_term(node))

    def capable(self, env: dict, it: Any) -> bool:
        try:
            return it.capable(self.value(env, it.beliefs))
        except c.Unbound:
            return False

    def run(self, env: dict, it: Any) -> Generator:
        return it.run_value(self.value(env, it.beliefs))


class ElsePlan(Plan):
    __slots__ = ("alternatives",)

    def __init__(self, alternatives: list[Plan]):
        self.alternatives = alternatives

    def capable(self, env: dict, it: Any) -> bool:
        return any(a.capable(env, it) for a in self.alternatives)

    def run(self, env: dict, it: Any) -> Generator:
        for a in self.alternatives:
            if a.capable(env, it):
                return (yield from a.run(env, it))
        it.note("none capable", "ELSE")
        return False


class ChoicePlan(ElsePlan):
    __slots__ = ()

    def run(self, env: dict, it: Any) -> Generator:
        if it.choice == "first":
            return (yield from ElsePlan.run(self, env, it))
        capable = [a for a in self.alternatives if a.capable(env, it)]
        if not capable:
            it.note("none capable", "OR")
            return False
        chosen = capable[int((it._chooser or it.rng).integers(len(capable)))] if len(capable) > 1 else capable[0]
        return (yield from chosen.run(env, it))


class SeqPlan(Plan):
    __slots__ = ("steps",)

    def __init__(self, steps: list[Plan]):
        self.steps = steps

    def capable(self, env: dict, it: Any) -> bool:
        return self.steps[0].capable(env, it)

    def run(self, env: dict, it: Any) -> Generator:
        for k, step in enumerate(self.steps):
            if it.express:             # an action boundary: express messages first (at most once a step)
                yield from it.take_express()
            if not it.still_committed():
                return False
            if not step.capable(env, it):
                it.note("sequence stopped", f"step {k + 1} not capable")
                return False
            ok = yield from step.run(env, it)
            if ok is False:             # a step that could not be carried out fails the sequence
                return False
        return True


class SendPlan(Plan):
    """INFORM / REQUEST / UNREQUEST in its ABCM/1 mode."""

    __slots__ = ("kind", "to", "content", "value", "mode", "timeout", "reply", "express", "name")

    def __init__(self, node: ast.Send):
        self.kind = node.kind
        self.to = c.term(node.to)
        self.content = c.term(node.content if node.kind == "INFORM" else c.action_term(node.content))
        self.value = c.term(node.value) if node.value is not None else None
        self.mode = node.mode
        self.timeout = c.term(node.timeout) if node.timeout is not None else None
        self.reply = node.reply
        self.express = node.express

    def capable(self, env: dict, it: Any) -> bool:
        return not it.refrained_send(self.kind)

    def run(self, env: dict, it: Any) -> Generator:
        beliefs = it.beliefs
        to = self.to(env, beliefs)
        content = self.content(env, beliefs)
        if self.kind == "INFORM":
            if self.value is not None:
                value = self.value(env, beliefs)
            else:       # the sender's belief about the fact; a fact it holds no belief on: true
                value = beliefs.value(content, True)
            content = (content, value)
        timeout = self.timeout(env, beliefs) if self.timeout is not None else None
        return (yield from it.send(self.kind, to, content, self.mode, timeout, self.reply, self.express))


class RefrainPlan(Plan):
    __slots__ = ("action",)

    def __init__(self, node: ast.Refrain):
        self.action = c.term(c.action_term(node.action))

    def capable(self, env: dict, it: Any) -> bool:
        return True

    def run(self, env: dict, it: Any) -> Generator:
        it.refrain(self.action(env, it.beliefs), it.current_to())
        return True
        yield  # a generator like the others


class IfPlan(Plan):
    """`IF condition DO action`: capable when the condition fails (nothing to do) or the action is."""

    __slots__ = ("condition", "action")

    def __init__(self, node: ast.If):
        self.condition = c.condition(node.condition)
        self.action = plan(node.action)

    def capable(self, env: dict, it: Any) -> bool:
        solution = c.holds(self.condition, env, it)
        return True if solution is None else self.action.capable(solution, it)

    def run(self, env: dict, it: Any) -> Generator:
        it.instructions += it.costs.rule
        it.derive()                            # the condition sees the derived beliefs up to date
        solution = c.holds(self.condition, env, it)
        if solution is None:
            return True
        return (yield from self.action.run(solution, it))


class BeliefUpdatePlan(Plan):
    """BELIEVE(fact, value[, at]) / FORGET(fact): change the agent's own beliefs at once."""

    __slots__ = ("value",)

    def __init__(self, node: ast.Believe | ast.Forget):
        self.value = c.term(c.action_term(node))

    def capable(self, env: dict, it: Any) -> bool:
        return True

    def run(self, env: dict, it: Any) -> Generator:
        return it.update_belief(self.value(env, it.beliefs))
        yield  # a generator like the others


def plan(node: Any) -> Plan:
    """Compile an action AST node into a Plan."""
    if isinstance(node, (ast.Call, ast.Var)):
        return ValuePlan(node)
    if isinstance(node, ast.Send):
        return SendPlan(node)
    if isinstance(node, ast.Refrain):
        return RefrainPlan(node)
    if isinstance(node, (ast.Believe, ast.Forget)):
        return BeliefUpdatePlan(node)
    if isinstance(node, ast.If):
        return IfPlan(node)
    if isinstance(node, ast.Else):
        return ElsePlan([plan(a) for a in node.alternatives])
    if isinstance(node, ast.Choice):
        return ChoicePlan([plan(a) for a in node.alternatives])
    if isinstance(node, ast.Seq):
        return SeqPlan([plan(s) for s in node.steps])
    raise TypeError(f"not an action: {node!r}")
