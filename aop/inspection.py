"""An agent's mental state at a time of a recorded run, rebuilt from the run's trace.

    from aop.inspection import mind_at, read_trace
    events = read_trace("run.jsonl")               # or a Trace, or a list of event dicts
    mind = mind_at(events, "shopkeeper", 10.0)     # state after every event at t <= 10 s
    mind                                           # readable text (a notebook shows it too)
    mind.belief(("price", "bread")), mind.commitments, mind.to_json()

An ordinary trace (`aop run ... --trace`) is enough: beliefs are replayed from the `belief` and
`forget` events (value, source, the time they were believed and the time index `at` they carry), and
the commitments held at the time are those with a `commit` event and no ending event (`done`,
`drop`, `refuse`, `failed`) by then, with their `due` time when the trace records one.
Capabilities are computed by the interpreter and are not traced event by event: they are shown
when the run recorded `mind` snapshots (`aop run --minds`, `trace_minds = true`), from the last
snapshot of the agent at or before the time.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable

from aop.runtime.mental import show_value
from aop.runtime.trace import to_jsonable

ENDING_EVENTS = {"done": "done", "drop": "dropped", "refuse": "refused", "failed": "failed"}
"""Trace kinds that end a commitment, and the status each gives it."""

_BELIEF_KEYS = {"t", "seq", "kind", "agent", "fact", "value", "source", "at"}
_COMMIT_KEYS = {"t", "seq", "kind", "agent", "id", "to", "action", "standing", "commitment_kind", "due"}


class InspectError(ValueError):
    """A trace that cannot be read, or a question it cannot answer; `problems` are `error:` lines."""

    def __init__(self, problems: Iterable[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def show(value: Any) -> str:
    """A traced value written as the language writes it (JSON arrays are compound terms)."""
    return show_value(_as_term(value))


def _as_term(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_as_term(v) for v in value)
    return value


def _key(value: Any) -> str:
    return json.dumps(to_jsonable(value), sort_keys=True)


@dataclass(frozen=True)
class BeliefAt:
    """One belief held at the time: `fact` and `value` as traced (compound terms as lists), `since`
    (when it was believed), `source` ("initial", "self" or the informing agent), `at` (the time
    index it carries, or None) and any further fields the trace records for it (`extra`)."""

    fact: Any
    value: Any
    since: float
    source: str
    at: Any = None
    extra: dict = field(default_factory=dict)

    def text(self) -> str:
        at = f" at {show(self.at)}" if self.at is not None else ""
        more = "".join(f", {k}={show(v)}" for k, v in sorted(self.extra.items()))
        return f"B({show(self.fact)}, {show(self.value)}){at}  [from {self.source}, since t={self.since:g}{more}]"


@dataclass(frozen=True)
class CommitmentAt:
    """A commitment held at the time: to `to`, do `action`; made at `made`, due at `due` (None when
    the trace does not say), `standing` or not, `kind` "do" or "refrain"."""

    id: int
    to: str
    action: Any
    made: float
    due: float | None = None
    standing: bool = False
    kind: str = "do"
    extra: dict = field(default_factory=dict)

    def text(self) -> str:
        refrain = "REFRAIN " if self.kind == "refrain" else ""
        due = f", due t={self.due:g}" if isinstance(self.due, (int, float)) else ""
        flags = ", standing" if self.standing else ""
        more = "".join(f", {k}={show(v)}" for k, v in sorted(self.extra.items()))
        return f"OBL({self.to}, {refrain}{show(self.action)})  [#{self.id}, made t={self.made:g}{due}{flags}{more}]"


@dataclass(frozen=True)
class EndedAt:
    """A commitment that ended at or before the time: `status` done / dropped / refused / failed at `t`."""

    id: int | None
    to: str | None
    action: Any
    status: str
    t: float
    why: str = ""

    def text(self) -> str:
        return f"({self.status} t={self.t:g}) OBL({self.to}, {show(self.action)})  {self.why}".rstrip()


@dataclass(frozen=True)
class MindAt:
    """An agent's mental state at time `t` of a recorded run (see the module docstring).

    `capabilities` is None when the trace holds no `mind` snapshot of the agent up to `t`; then
    `capabilities_t` is None too, else the time of the snapshot they come from.
    """

    agent: str
    t: float
    beliefs: tuple[BeliefAt, ...]
    commitments: tuple[CommitmentAt, ...]
    ended: tuple[EndedAt, ...]
    capabilities: tuple | None = None
    capabilities_t: float | None = None

    def belief(self, fact: Any, default: Any = None) -> Any:
        """The value believed for `fact` (a tuple or list for a compound term), or `default`."""
        key = _key(fact)
        for b in self.beliefs:
            if _key(b.fact) == key:
                return b.value
        return default

    def believes(self, fact: Any) -> bool:
        """Whether `fact` is believed at the time (with any value but false)."""
        value = self.belief(fact, None)
        return value is not None and value is not False

    def committed(self, action: Any, to: str | None = None) -> CommitmentAt | None:
        """The held commitment for `action` (to `to`, when given), or None."""
        key = _key(action)
        for c in self.commitments:
            if _key(c.action) == key and (to is None or c.to == to):
                return c
        return None

    def as_dict(self) -> dict:
        """A JSON-ready dict of everything shown."""
        return to_jsonable(asdict(self))

    def to_json(self) -> str:
        """`as_dict()` as JSON text (keys sorted)."""
        return json.dumps(self.as_dict(), sort_keys=True, indent=2)

    def text(self, ended: int = 8) -> str:
        """The readable dump: beliefs, held commitments, the last `ended` ended ones, capabilities."""
        lines = [f"mind of {self.agent} at t={self.t:g} s", "  beliefs:"]
        lines += [f"    {b.text()}" for b in self.beliefs] or ["    (none)"]
        lines.append("  commitments:")
        lines += [f"    {c.text()}" for c in self.commitments] or ["    (none held)"]
        if self.ended and ended:
            lines.append(f"  ended (last {min(ended, len(self.ended))} of {len(self.ended)}):")
            lines += [f"    {e.text()}" for e in self.ended[-ended:]]
        if self.capabilities is None:
            lines.append("  capabilities: not recorded (run with --minds to trace them)")
        else:
            lines.append(f"  capabilities (snapshot at t={self.capabilities_t:g}):")
            lines += [f"    CAN({show(a)})" for a in self.capabilities] or ["    (none)"]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()

    def __repr__(self) -> str:
        return self.text()

    def _repr_html_(self) -> str:
        def table(title: str, header: tuple, rows: list) -> str:
            head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
            body = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                           for row in rows)
            return f"<h4>{html.escape(title)}</h4><table><tr>{head}</tr>{body}</table>"

        parts = [f"<div><b>{html.escape(self.agent)}</b> at t={self.t:g} s",
                 table("beliefs", ("fact", "value", "at", "source", "since"),
                       [(show(b.fact), show(b.value), "" if b.at is None else show(b.at), b.source, f"{b.since:g}")
                        for b in self.beliefs]),
                 table("commitments", ("id", "to", "action", "kind", "made", "due"),
                       [(c.id, c.to, show(c.action), c.kind, f"{c.made:g}", "" if c.due is None else f"{c.due:g}")
                        for c in self.commitments])]
        if self.capabilities is not None:
            parts.append(table(f"capabilities (t={self.capabilities_t:g})", ("action",),
                               [(show(a),) for a in self.capabilities]))
        return "".join(parts) + "</div>"


# ------------------------------------------------------------------------------------------ reading

def read_trace(path: str | Path) -> list[dict]:
    """The events of a JSON Lines trace file. Raises InspectError naming the file and line."""
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except OSError as error:
        raise InspectError([f"error: {path}: cannot read the trace: {error.strerror or error}"]) from None
    except UnicodeDecodeError:
        raise InspectError([f"error: {path}: not a trace (not UTF-8 text)"]) from None
    events = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            event = json.loads(line)
        except json.JSONDecodeError as error:
            raise InspectError([f"error: {path}:{number}: not a trace line (JSON Lines expected): "
                                f"{error.msg} at column {error.colno}"]) from None
        if not isinstance(event, dict) or not isinstance(event.get("kind"), str) or \
                not isinstance(event.get("t"), (int, float)):
            raise InspectError([f"error: {path}:{number}: not a trace event (an object with t and kind)"])
        events.append(event)
    return events


def _events(trace: Any) -> list[dict]:
    if isinstance(trace, (str, Path)):
        return read_trace(trace)
    events = getattr(trace, "events", trace)
    return list(events)


def agents_in(trace: Any) -> list[str]:
    """The agents a trace has events of, in order of appearance."""
    return list(dict.fromkeys(e["agent"] for e in _events(trace) if isinstance(e.get("agent"), str)))


def end_time(trace: Any) -> float:
    """The time of the last event of a trace (0 for an empty one)."""
    events = _events(trace)
    return float(events[-1]["t"]) if events else 0.0


def mind_at(trace: Any, agent: str, t: float | None = None) -> MindAt:
    """`agent`'s mental state after every event at time <= `t` (None: the end of the trace).

    `trace` is a trace file path, a Trace (its kept `events`), or a list of event dicts. Raises
    InspectError for an agent the trace does not know or a time that is not a finite number >= 0.
    """
    events = _events(trace)
    if t is None:
        t = float(events[-1]["t"]) if events else 0.0
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
        raise InspectError([f"error: the time must be a finite number of seconds >= 0, not {t!r}"])
    known = list(dict.fromkeys(e["agent"] for e in events if isinstance(e.get("agent"), str)))
    if agent not in known:
        import difflib
        close = difflib.get_close_matches(agent, known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InspectError([f"error: the trace has no agent {agent!r} (agents: {', '.join(known) or 'none'}){hint}"])
    beliefs: dict[str, BeliefAt] = {}
    held: dict[Any, CommitmentAt] = {}
    ended: list[EndedAt] = []
    snapshot: dict | None = None
    for e in events:
        if e["t"] > t:
            break
        if e.get("agent") != agent:
            continue
        kind = e["kind"]
        if kind == "belief":
            extra = {k: v for k, v in e.items() if k not in _BELIEF_KEYS}
            beliefs[_key(e["fact"])] = BeliefAt(e["fact"], e.get("value"), float(e["t"]),
                                                str(e.get("source")), e.get("at"), extra)
        elif kind == "forget":
            beliefs.pop(_key(e["fact"]), None)
        elif kind == "commit":
            extra = {k: v for k, v in e.items() if k not in _COMMIT_KEYS}
            held[e.get("id")] = CommitmentAt(e.get("id"), e.get("to"), e.get("action"), float(e["t"]),
                                             e.get("due"), bool(e.get("standing")),
                                             str(e.get("commitment_kind", "do")), extra)
        elif kind in ENDING_EVENTS:
            held.pop(e.get("id"), None)
            ended.append(EndedAt(e.get("id"), e.get("to"), e.get("action"), ENDING_EVENTS[kind],
                                 float(e["t"]), str(e.get("why", ""))))
        elif kind == "mind":
            snapshot = e
    commitments = tuple(_with_snapshot_due(c, snapshot) for c in held.values())
    capabilities = tuple(snapshot.get("capabilities", ())) if snapshot is not None else None
    return MindAt(agent, float(t), tuple(beliefs.values()), commitments, tuple(ended), capabilities,
                  float(snapshot["t"]) if snapshot is not None else None)


def _with_snapshot_due(commitment: CommitmentAt, snapshot: dict | None) -> CommitmentAt:
    """The commitment with its due time from the last mind snapshot when the commit event had none."""
    if commitment.due is not None or snapshot is None:
        return commitment
    for record in snapshot.get("commitments", ()):
        if isinstance(record, dict) and record.get("id") == commitment.id and record.get("due") is not None:
            from dataclasses import replace
            return replace(commitment, due=record["due"])
    return commitment


__all__ = ["BeliefAt", "CommitmentAt", "ENDING_EVENTS", "EndedAt", "InspectError", "MindAt", "agents_in",
           "end_time", "mind_at", "read_trace", "show"]
