"""The abstract syntax tree of an AOP program.

Every node is a frozen dataclass with slots carrying a source `Span`. Spans are left out of equality
(`compare=False`), so two nodes are equal when they say the same thing wherever they are written: the
checker relies on this to find duplicated rules and alternatives.

The tree is semantics-ready: the interpreter can walk it without looking at the grammar.

- Terms (the values of beliefs, the arguments of facts and actions):
  `Number`, `String`, `Bool`, `Symbol`, `Var`, `Compound`, and, in arithmetic, `BeliefRef`, `BinOp`, `Neg`.
- Mental conditions: `Belief`, `Commitment` (as "is committed to"), `Capable`, `Compare`,
  `And`, `Or`, `Not`, `Bool`.
- Actions: `Call` (a primitive action or a macro), `Send` (INFORM / REQUEST / UNREQUEST with its
  ABCM/1 mode), `Refrain`, `Var` (an action-valued parameter), and the macro combinators
  `Choice` (OR), `Else` (ELSE) and `Seq` (THEN / `;`).
- Definitions: `Program` → `Agent` → `Belief`, `Commitment`, `CapabilityRule`, `CommitRule`,
  `ActionDecl`, `Macro`; `ExternAgent` declares an agent defined elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union


@dataclass(frozen=True, slots=True)
class Span:
    """Where a node is written: 1-based line and column; `end_col` is one past the last character."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


def _span() -> Span:
    return field(compare=False, repr=False)  # type: ignore[return-value]


# ----------------------------------------------------------------------------------------- terms


@dataclass(frozen=True, slots=True)
class Number:
    """A number, converted to SI base units (s, m, rad); `unit` is the unit as written, or None."""

    value: float
    unit: str | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class String:
    """A double-quoted string, escapes resolved."""

    value: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Bool:
    """`true` or `false`: a term, and as a condition the condition that always / never holds."""

    value: bool
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Symbol:
    """A constant name: a fact, a belief value (`safe`), an agent (`pilot`)."""

    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Var:
    """A variable (written `?x`, or bare when bound by `forall` or a macro parameter); `name` has no `?`."""

    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Compound:
    """A structured term `functor(arg, ...)`, e.g. the fact `obstacle(x, z)`."""

    functor: str
    args: tuple[Term, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class BeliefRef:
    """A bare name used as a number (`R4 < limit`): the current value of the belief `B(name, value)`."""

    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Now:
    """`now`: the agent's current virtual time, in seconds (a number in arithmetic and comparisons)."""

    span: Span = _span()


@dataclass(frozen=True, slots=True)
class BinOp:
    """Arithmetic `left op right`, op one of `+ - * /`."""

    op: Literal["+", "-", "*", "/"]
    left: Term
    right: Term
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Neg:
    """Unary minus."""

    operand: Term
    span: Span = _span()


Term = Union[Number, String, Bool, Symbol, Var, Compound, BeliefRef, Now, BinOp, Neg]


# ------------------------------------------------------------------------------- mental conditions


@dataclass(frozen=True, slots=True)
class Belief:
    """`B(fact)`, `B(fact, value)` or `B(time, fact, value)`, as a condition also `B(...) since t`.

    `time` is the time the belief is *about* (AGENT0's `B(t, fact)`: "at time t, fact has value"),
    None for a belief about no particular time. `since` (conditions only) is a pattern for the time
    the agent *came to believe* it. As an initial belief: the agent believes `fact` has `value`
    (None means `true`) from the start. As a condition: holds when the agent believes so (variables bind).
    """

    fact: Term
    value: Term | None
    time: Term | None
    span: Span = _span()
    since: Term | None = None


@dataclass(frozen=True, slots=True)
class Capable:
    """`CAN(action)` as a condition: holds when the agent is capable of `action` now."""

    action: Action
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Compare:
    """A numeric comparison; op one of `< <= > >= == !=`."""

    op: Literal["<", "<=", ">", ">=", "==", "!="]
    left: Term
    right: Term
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class And:
    """All of `items` hold (variables bound by one item are visible to the others)."""

    items: tuple[Condition, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Or:
    """At least one of `items` holds (tried in order)."""

    items: tuple[Condition, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Not:
    """`item` does not hold (negation as failure; variables inside stay local)."""

    item: Condition
    span: Span = _span()


# ------------------------------------------------------------------------------------- actions


@dataclass(frozen=True, slots=True)
class Call:
    """A primitive action or a macro, with arguments: `set.pitch(theta)`, `keep.maneuvering`."""

    name: str
    args: tuple[Term, ...]
    span: Span = _span()


SendKind = Literal["INFORM", "REQUEST", "UNREQUEST"]
SendMode = Literal["past", "now", "future"]


@dataclass(frozen=True, slots=True)
class Send:
    """A communicative action, with its ABCM/1 mode.

    INFORM(to, fact[, value]) tells `to` the fact (without `value`: the sender's current belief about
    it); REQUEST(to, action) asks `to` to do `action`; UNREQUEST(to, action) withdraws that request.
    `mode` is "past" (send and go on), "now" (wait for the reply at most `timeout` seconds) or
    "future" (go on; the reply is believed later as `B(reply, content)`); `express` jumps the queue.
    """

    kind: SendKind
    to: Term
    content: Term | Action
    value: Term | None
    mode: SendMode
    timeout: Term | None
    reply: str | None
    express: bool
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Refrain:
    """REFRAIN(action): a commitment not to do `action` (it counts as not capable while held)."""

    action: Action
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Believe:
    """BELIEVE(fact), BELIEVE(fact, value), BELIEVE(time, fact, value): a private belief update,
    effective at once (the next step of the macro sees it); source "self"."""

    fact: Term
    value: Term | None
    time: Term | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Forget:
    """FORGET(fact): stop believing anything about `fact`, at once."""

    fact: Term
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class If:
    """`IF condition DO action` (AGENT0's conditional action): when the mental condition holds, do
    `action` with the condition's bindings; when it does not, do nothing (and go on)."""

    condition: "Condition"
    action: Action
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Choice:
    """`DO a OR b ...`: one capable alternative, by the interpreter's choice policy."""

    alternatives: tuple[Action, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Else:
    """`DO a ELSE DO b ...`: the first capable alternative, in written order (strict priority)."""

    alternatives: tuple[Action, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Seq:
    """`DO a THEN DO b` (or `;`): the steps in order; the sequence stops at a step not capable."""

    steps: tuple[Action, ...]
    span: Span = _span()


Action = Union[Call, Send, Refrain, Believe, Forget, If, Choice, Else, Seq, Var]
Condition = Union[Belief, "Commitment", Capable, Compare, And, Or, Not, Bool]


# ----------------------------------------------------------------------------------- definitions


@dataclass(frozen=True, slots=True)
class Commitment:
    """`OBL(agent, action)`: an obligation to `agent` to do `action`.

    In an agent's `commitments:` it is a standing commitment held from the start (with `due`: a
    commitment done once, at that time); in a condition it holds when the agent has such a
    commitment; in a commit rule it is the commitment the rule adds. `due` (`... at TIME`) is the
    time the action is due, a term over beliefs, bindings and `now`; None: due at once.
    """

    agent: Term
    action: Action
    span: Span = _span()
    due: Term | None = None


@dataclass(frozen=True, slots=True)
class CapabilityRule:
    """`forall v...: condition -> CAN(action)`, or the unconditional `CAN(action)` (condition None).

    The agent is capable of an action matching `action` whenever `condition` holds. `variables` are
    the names quantified by `forall` (free `?x` variables are universally quantified as well).
    """

    variables: tuple[str, ...]
    condition: Condition | None
    action: Action
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class DerivedRule:
    """`forall v...: condition -> B(fact, value)`: a belief rule (a derived belief).

    The agent believes `fact` with `value` (its variables bound by the condition) whenever
    `condition` holds; the rules for one fact are tried in written order and the first that holds
    gives the value; when none holds the fact is not believed. Re-evaluated whenever a belief it
    reads changes (docs/language.md, "Derived beliefs").
    """

    variables: tuple[str, ...]
    condition: Condition
    belief: Belief
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class MessageCondition:
    """A pattern over one received message: kind, sender and content (and, for INFORM, value).

    The content of a REQUEST / UNREQUEST pattern is an action pattern: a `Call`, a `Var`, or a `Send`
    (an INFORM pattern: a request to inform, i.e. a question)."""

    kind: SendKind
    sender: Term
    content: Term | Action
    value: Term | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class CommitRule:
    """When `messages` arrive (empty: at every tick) and `condition` holds, add `commitments`.

    Several message patterns (`INFORM(a, x) and REQUEST(b, y)`) are a conjunction: the rule fires
    for each combination of distinct messages taken in one tick that match them all.
    `form` records the spelling: "paper" for `OBL(sender, KIND, content, beneficiary, action)`,
    "agent0" for `COMMIT(msgcond, mentalcond, (agent, action)...)`.
    """

    messages: tuple[MessageCondition, ...]
    condition: Condition | None
    commitments: tuple[Commitment, ...]
    form: Literal["paper", "agent0"]
    span: Span = _span()

    @property
    def message(self) -> MessageCondition | None:
        """The first (usually the only) message pattern, or None for a rule without one."""
        return self.messages[0] if self.messages else None


@dataclass(frozen=True, slots=True)
class Param:
    """A parameter of an action or macro, with an optional type (number, symbol, string, term)."""

    name: str
    type: str | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ActionDecl:
    """`action name(params)`: a primitive action whose body is bound to Python."""

    name: str
    params: tuple[Param, ...]
    span: Span = _span()
    name_span: Span = _span()


@dataclass(frozen=True, slots=True)
class Macro:
    """`macro name(params): body`: a named combination of actions."""

    name: str
    params: tuple[Param, ...]
    body: Action
    span: Span = _span()
    name_span: Span = _span()


@dataclass(frozen=True, slots=True)
class PropertyDecl:
    """A property of the agent's `properties:` section, checked by `aop verify` on every explored run
    (docs/verification.md): `never C` / `always C` over the agent's mind, `respond to P within T`
    (every message of performative P the agent receives from S is followed by a message to S within
    T), `send to B every T` (a message to B, to a vehicle's `plant` a command, at least every T),
    `no deadlock`, `no runaway`. `kind` is "never", "always", "respond", "send", "no_deadlock" or
    "no_runaway"; `within` is the time bound of respond and send, `receiver` send's B."""

    kind: str
    condition: "Condition | None"
    performative: str | None
    within: "Term | None"
    receiver: str | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Agent:
    """`agent name period T` and its data bases: beliefs, commitments, capabilities, rules."""

    name: str
    period: Number
    beliefs: tuple[Belief, ...]
    commitments: tuple[Commitment, ...]
    capabilities: tuple[CapabilityRule, ...]
    rules: tuple[CommitRule, ...]
    actions: tuple[ActionDecl, ...]
    macros: tuple[Macro, ...]
    span: Span = _span()
    name_span: Span = _span()
    derived: tuple[DerivedRule, ...] = ()
    properties: tuple[PropertyDecl, ...] = ()

    def action(self, name: str) -> ActionDecl | None:
        """The primitive action declared with this name, if any."""
        return next((a for a in self.actions if a.name == name), None)

    def macro(self, name: str) -> Macro | None:
        """The macro defined with this name, if any."""
        return next((m for m in self.macros if m.name == name), None)


@dataclass(frozen=True, slots=True)
class ExternAgent:
    """`extern agent name`: an agent defined in another file, which this file may talk to."""

    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Program:
    """One source file: its agents and extern declarations; `lines` is the source text, for diagnostics."""

    path: str
    agents: tuple[Agent, ...]
    externs: tuple[ExternAgent, ...]
    lines: tuple[str, ...] = field(compare=False, repr=False)
