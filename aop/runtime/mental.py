"""An agent's mental state: the three data bases of the paper's §5 (beliefs, commitments, capabilities).

Values: numbers are floats (or ints written by Python), symbols and strings are `str`, `true` /
`false` are `bool`, a compound term `f(a, b)` is the tuple `("f", a, b)`. A fact is a symbol or a
compound; an action value is a name (`"follow.terrain"`) or a tuple `(name, *args)`; the macro
combinators and communicative actions are tagged tuples (`("ELSE", a, b)`, `("INFORM", to, fact,
value)`, `("REFRAIN", a)`).

Consistency (AGENT0): one value per fact. A new belief about a fact replaces the old one — newest
wins, and within one tick the message taken later wins; the record keeps the source ("initial",
"self", or the informing agent) and two times: `time`, when the agent came to believe it (the time
*since* which it is believed), and `at`, the time the fact is *about* (AGENT0's `B(t, fact)`: "at
time t, fact"), None for a belief about no particular time. Facts believed with an `at` also keep a
bounded history of their earlier records, so a belief about an earlier time stays queryable.
"""

from __future__ import annotations

import html
import json
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Iterator

from .trace import to_jsonable

COMMITMENT_STATUSES = ("pending", "active", "done", "failed", "dropped", "refused")


def show_value(value: Any) -> str:
    """A value written the way the language writes it: `obstacle(3.0, 2.0)`, `follow.terrain`."""
    if isinstance(value, tuple) and value and isinstance(value[0], str):
        return f"{value[0]}({', '.join(show_value(v) for v in value[1:])})"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return repr(value)
    return str(value) if isinstance(value, str) else repr(value)


@dataclass(slots=True)
class BeliefRecord:
    """What the agent believes about one fact: its value, since when (`time`, virtual s), and who said so.

    `at` is the time the fact is about (`B(t, fact, value)`), or None for a belief without one.
    """

    fact: Any
    value: Any
    time: float
    source: str
    at: Any = None

    def to_trace(self) -> dict:
        return {"fact": self.fact, "value": self.value, "time": self.time, "source": self.source,
                "at": self.at}


class Beliefs:
    """The belief data base: fact → BeliefRecord, plus bounded histories of time-indexed facts.

    `version` grows by one at every change, so callers can cache results derived from beliefs.
    """

    __slots__ = ("records", "histories", "history_length", "version", "clock", "changed")

    def __init__(self, history_length: int = 16):
        self.records: dict[Any, BeliefRecord] = {}
        self.histories: dict[Any, deque[BeliefRecord]] = {}
        self.history_length = history_length
        self.version = 0
        self.clock: Any = None      # zero-argument function giving the virtual time (`now` in terms)
        # the names (a compound fact's functor) changed since the belief rules last ran, or None
        # when the agent has no belief rules (nothing to record)
        self.changed: set | None = None

    def set(self, fact: Any, value: Any, time: float, source: str, at: Any = None) -> BeliefRecord:
        """Believe `fact` has `value` (newest wins); returns the new record."""
        old = self.records.get(fact)
        record = BeliefRecord(fact, value, time, source, at)
        self.records[fact] = record
        if at is not None or fact in self.histories:
            history = self.histories.get(fact)
            if history is None:
                history = self.histories[fact] = deque(maxlen=self.history_length)
            if old is not None:
                history.append(old)
        self.version += 1
        if self.changed is not None:
            self.changed.add(fact[0] if type(fact) is tuple else fact)
        return record

    def forget(self, fact: Any) -> bool:
        """Stop believing anything about `fact`; True if something was believed."""
        if self.records.pop(fact, None) is None:
            return False
        self.version += 1
        if self.changed is not None:
            self.changed.add(fact[0] if type(fact) is tuple else fact)
        return True

    def get(self, fact: Any) -> BeliefRecord | None:
        """The record of `fact`, or None."""
        return self.records.get(fact)

    def value(self, fact: Any, default: Any = None) -> Any:
        """The believed value of `fact`, or `default` when not believed."""
        record = self.records.get(fact)
        return default if record is None else record.value

    def about(self, fact: Any, at: Any) -> BeliefRecord | None:
        """The record believed about `fact` at the time `at` (the current one, else the newest of the
        bounded history with that `at`), or None."""
        record = self.records.get(fact)
        if record is not None and record.at == at:
            return record
        for old in reversed(self.histories.get(fact, ())):
            if old.at == at:
                return old
        return None

    def history(self, fact: Any) -> list[BeliefRecord]:
        """Earlier records of a time-indexed fact, oldest first (bounded), then the current one."""
        out = list(self.histories.get(fact, ()))
        if fact in self.records:
            out.append(self.records[fact])
        return out

    def __contains__(self, fact: Any) -> bool:
        return fact in self.records

    def __iter__(self) -> Iterator[BeliefRecord]:
        return iter(self.records.values())

    def __len__(self) -> int:
        return len(self.records)

    def as_dict(self) -> dict:
        """fact (as written) → value, for quick looks."""
        return {show_value(r.fact): r.value for r in self.records.values()}


@dataclass(slots=True, eq=False)
class Commitment:
    """An obligation: to `to`, do `action` (a value), due at `due` (virtual s).

    `standing` commitments (the `commitments:` section) run at every tick they are capable and not
    already fulfilled, and stay held; the others are done once. `kind` is "do" or "refrain" (a commitment not to do `action`).
    `timed`: made for a later time (`... at TIME`); it waits, pending, until `due`.
    `request` is the message that made it (a REQUEST), for answering now/future requests.
    `why` says why it was refused, dropped, or how it ended.
    """

    ident: int
    to: str
    action: Any
    due: float
    standing: bool = False
    kind: str = "do"
    status: str = "pending"
    why: str = ""
    made_at: float = 0.0
    request: Any = None
    timed: bool = False

    def to_trace(self) -> dict:
        return {"id": self.ident, "to": self.to, "action": self.action, "due": self.due,
                "standing": self.standing, "kind": self.kind, "status": self.status, "why": self.why,
                "timed": self.timed, "made_at": self.made_at}

    def describe(self) -> str:
        action = show_value(self.action)
        prefix = "REFRAIN " if self.kind == "refrain" else ""
        return f"OBL({self.to}, {prefix}{action})"


class Commitments:
    """The commitment data base: held commitments (pending/active) and a bounded log of ended ones."""

    __slots__ = ("held", "ended", "version", "_next_id")

    def __init__(self, ended_length: int = 64):
        self.held: list[Commitment] = []
        self.ended: deque[Commitment] = deque(maxlen=ended_length)
        self.version = 0
        self._next_id = 0

    def new(self, to: str, action: Any, due: float, now: float, *, standing: bool = False,
            kind: str = "do", request: Any = None) -> Commitment:
        """A fresh commitment (not yet held: `hold` or `end` it)."""
        self._next_id += 1
        return Commitment(self._next_id, to, action, due, standing, kind, made_at=now, request=request)

    def find(self, to: str, action: Any, kind: str = "do") -> Commitment | None:
        """A held commitment to `to` for exactly `action`, if any (commitments are a set)."""
        for c in self.held:
            if c.to == to and c.kind == kind and c.action == action:
                return c
        return None

    def hold(self, commitment: Commitment) -> None:
        self.held.append(commitment)
        self.version += 1

    def end(self, commitment: Commitment, status: str, why: str) -> None:
        """Move `commitment` out of the held list with its final `status` and the reason."""
        commitment.status = status
        commitment.why = why
        try:
            self.held.remove(commitment)       # identity (eq=False): one scan
        except ValueError:
            pass
        self.ended.append(commitment)
        self.version += 1

    def __iter__(self) -> Iterator[Commitment]:
        return iter(self.held)

    def __len__(self) -> int:
        return len(self.held)


@dataclass
class MentalState:
    """`agent.mind`: beliefs, commitments and the capabilities computed at the last tick.

    `capabilities` is the list of action values (with `?x` left for unbound variables) that the
    capability rules allow at the last capability stage; `refused` logs refused commitments.
    """

    name: str
    beliefs: Beliefs = field(default_factory=Beliefs)
    commitments: Commitments = field(default_factory=Commitments)
    capabilities: list = field(default_factory=list)
    tick: int = 0
    capable: Any = field(default=None, repr=False)   # the interpreter's `capable`, set when it starts

    @property
    def version(self) -> int:
        """Grows whenever beliefs or commitments change."""
        return self.beliefs.version + self.commitments.version

    def believes(self, fact: Any, value: Any = ...) -> bool:
        """Whether `fact` is believed (with `value`, when given; `...` means any value but false)."""
        record = self.beliefs.get(fact)
        if record is None:
            return False
        if value is ...:
            return record.value is not False and record.value is not None
        return record.value == value and (type(record.value) is bool) == (type(value) is bool)

    def belief(self, fact: Any, default: Any = None) -> Any:
        """The believed value of `fact`, or `default`."""
        return self.beliefs.value(fact, default)

    def committed(self, action: Any, to: str | None = None) -> bool:
        """Whether a held commitment is for `action` (to `to`, when given)."""
        return any(c.action == action and (to is None or c.to == to) for c in self.commitments.held)

    def capable_of(self, action: Any) -> bool:
        """Whether the agent is capable of `action` now (the interpreter's own test: capability rules
        with their variables, macros, refrains); without an interpreter, whether `action` is among
        the capabilities listed at the last tick."""
        if self.capable is not None:
            return self.capable(action)
        return action in self.capabilities

    def believed_since(self, fact: Any) -> float | None:
        """Since when (virtual s) the current belief about `fact` is held, or None."""
        record = self.beliefs.get(fact)
        return None if record is None else record.time

    def belief_about(self, fact: Any, at: Any, default: Any = None) -> Any:
        """The value believed for `fact` at the time `at` (AGENT0's `B(at, fact)`), or `default`."""
        record = self.beliefs.about(fact, at)
        return default if record is None else record.value

    def pending(self) -> list[Commitment]:
        """The held commitments waiting to be carried out (pending), timed ones with their due time."""
        return [c for c in self.commitments.held if c.status == "pending" and c.kind == "do"]

    def snapshot(self) -> dict:
        """A JSON-ready picture of the three data bases."""
        return {
            "agent": self.name, "tick": self.tick,
            "beliefs": [to_jsonable(r) for r in self.beliefs],
            "commitments": [to_jsonable(c) for c in self.commitments.held],
            "capabilities": [to_jsonable(a) for a in self.capabilities],
        }

    def dump(self) -> str:
        """A readable multi-line dump (used by assertion messages)."""
        lines = [f"mind of {self.name} (tick {self.tick})", "  beliefs:"]
        for r in self.beliefs:
            at = f" at {show_value(r.at)}" if r.at is not None else ""
            lines.append(f"    B({show_value(r.fact)}, {show_value(r.value)}){at}  "
                         f"[from {r.source}, t={r.time:g}]")
        lines.append("  commitments:")
        for c in self.commitments.held:
            lines.append(f"    {c.describe()}  [{c.status}{', standing' if c.standing else ''}"
                         f"{', timed' if c.timed else ''}, due {c.due:g}]")
        for c in list(self.commitments.ended)[-8:]:
            lines.append(f"    ({c.status}) {c.describe()}  {c.why}")
        lines.append("  capabilities:")
        lines.extend(f"    CAN({show_value(a)})" for a in self.capabilities)
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"<MentalState {self.name} tick={self.tick} beliefs={len(self.beliefs)} "
                f"commitments={len(self.commitments)} capabilities={len(self.capabilities)}>")

    def _repr_html_(self) -> str:
        def table(title: str, header: tuple, rows: list) -> str:
            head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
            body = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                           for row in rows)
            return f"<h4>{html.escape(title)}</h4><table><tr>{head}</tr>{body}</table>"

        beliefs = [(show_value(r.fact), show_value(r.value), r.source, f"{r.time:g}")
                   for r in self.beliefs]
        commitments = [(c.to, show_value(c.action), c.kind, c.status, f"{c.due:g}")
                       for c in self.commitments.held]
        capabilities = [(show_value(a),) for a in self.capabilities]
        return (f"<div><b>{html.escape(self.name)}</b> (tick {self.tick})"
                + table("beliefs", ("fact", "value", "source", "since"), beliefs)
                + table("commitments", ("to", "action", "kind", "status", "due"), commitments)
                + table("capabilities", ("action",), capabilities) + "</div>")

    def to_json(self) -> str:
        """The snapshot as canonical JSON text."""
        return json.dumps(self.snapshot(), sort_keys=True, separators=(",", ":"))
