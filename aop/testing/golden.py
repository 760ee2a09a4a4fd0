"""Golden traces: compare a run's trace with a stored JSON Lines file and explain the first differences.

A run's trace is deterministic (same seed, same bytes), so a test can keep one as a *golden file* and
fail as soon as the behaviour changes. This module holds everything but the pytest glue (that is
`aop.testing.plugin`):

- `events_of(source)` — the events of a `Trace`, a list of event dicts, JSON Lines bytes or a file;
- `first_differences(expected, actual)` — the first differing events, field by field;
- `describe_mismatch(...)` — the readable failure text (event number, time, kind, the fields that
  differ, a few events of context);
- `GoldenStore` — a folder of golden files, `check(name, events)` compares or (in update mode)
  rewrites one atomically;
- `scenario_events(...)` — run a bundled scenario (or a `Scenario`) for a short time and return its
  trace events.

Events are compared as canonical JSON (`aop.runtime.trace.encode_event`): equal bytes are equal runs.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from aop.runtime.trace import Trace, encode_event

GOLDEN_SUFFIX = ".jsonl"
UPDATE_HINT = "run pytest with --update-golden to accept the new trace on purpose"


class GoldenFileError(ValueError):
    """A golden file (or a trace file) that cannot be read as JSON Lines of event objects."""


class GoldenMismatch(AssertionError):
    """A trace that differs from its golden file (or has none); the message is the readable diff."""


# ------------------------------------------------------------------------------------------ reading

def read_events(path: str | os.PathLike) -> list[dict]:
    """The events of a JSON Lines trace file, in order.

    Raises GoldenFileError (naming the file and line) for a line that is not a JSON object, and
    FileNotFoundError when there is no file.
    """
    events = []
    with open(path, "rb") as f:
        for number, raw in enumerate(f, start=1):
            if not raw.strip():
                continue
            try:
                event = json.loads(raw)
            except (json.JSONDecodeError, UnicodeDecodeError) as error:
                raise GoldenFileError(f"{path}:{number}: not a JSON line ({error})") from None
            if not isinstance(event, dict):
                raise GoldenFileError(f"{path}:{number}: a trace line must be a JSON object")
            events.append(event)
    return events


def events_of(source: Trace | Iterable[dict] | bytes | str | os.PathLike) -> list[dict]:
    """The events of `source` in canonical JSON form: a kept `Trace`, event dicts, JSON Lines bytes,
    or the path of a JSON Lines file. Event dicts are normalised through the canonical encoding, so a
    live trace and the file it was written to give equal lists."""
    if isinstance(source, Trace):
        raw = source.to_jsonl_bytes()
        return [json.loads(line) for line in raw.splitlines() if line]
    if isinstance(source, bytes):
        return [json.loads(line) for line in source.splitlines() if line.strip()]
    if isinstance(source, (str, os.PathLike)):
        return read_events(source)
    return [json.loads(encode_event(dict(e))) for e in source]


def to_jsonl_bytes(events: Sequence[dict]) -> bytes:
    """`events` as canonical JSON Lines (sorted keys, no spaces), the golden file's bytes."""
    return b"".join(encode_event(e) for e in events)


# -------------------------------------------------------------------------------------- differences

@dataclass(frozen=True)
class FieldDifference:
    """One differing field of an event: a dotted path (`msg.content[1].x`), expected and actual
    values (`MISSING` when a side lacks the field)."""

    path: str
    expected: Any
    actual: Any


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()


@dataclass(frozen=True)
class EventDifference:
    """The event number (0-based position in the trace) and its differing fields; `expected` or
    `actual` is None when that trace has ended before this event."""

    index: int
    expected: dict | None
    actual: dict | None
    fields: tuple[FieldDifference, ...]


def field_differences(expected: Any, actual: Any, *, abs_tol: float = 0.0, path: str = "") -> list[FieldDifference]:
    """The leaves where `expected` and `actual` (JSON values) differ, depth first in key order.

    Numbers within `abs_tol` of each other are equal (0.0: exact, as a deterministic trace needs).
    """
    if isinstance(expected, dict) and isinstance(actual, dict):
        out: list[FieldDifference] = []
        for key in sorted(set(expected) | set(actual)):
            sub = f"{path}.{key}" if path else str(key)
            if key not in expected:
                out.append(FieldDifference(sub, MISSING, actual[key]))
            elif key not in actual:
                out.append(FieldDifference(sub, expected[key], MISSING))
            else:
                out.extend(field_differences(expected[key], actual[key], abs_tol=abs_tol, path=sub))
        return out
    if isinstance(expected, list) and isinstance(actual, list) and len(expected) == len(actual):
        out = []
        for i, (e, a) in enumerate(zip(expected, actual)):
            out.extend(field_differences(e, a, abs_tol=abs_tol, path=f"{path}[{i}]"))
        return out
    if _numbers_close(expected, actual, abs_tol):
        return []
    return [] if expected == actual and type(expected) is type(actual) else [FieldDifference(path or "<event>", expected, actual)]


def _numbers_close(a: Any, b: Any, abs_tol: float) -> bool:
    numeric = (int, float)
    if isinstance(a, bool) or isinstance(b, bool) or not (isinstance(a, numeric) and isinstance(b, numeric)):
        return False
    return a == b or (abs_tol > 0 and math.isclose(a, b, rel_tol=0.0, abs_tol=abs_tol))


def first_differences(expected: Sequence[dict], actual: Sequence[dict], *, limit: int = 3,
                      abs_tol: float = 0.0) -> list[EventDifference]:
    """The first `limit` events, position by position, that differ (or exist on one side only)."""
    out: list[EventDifference] = []
    for index in range(max(len(expected), len(actual))):
        e = expected[index] if index < len(expected) else None
        a = actual[index] if index < len(actual) else None
        if e is not None and a is not None:
            fields = field_differences(e, a, abs_tol=abs_tol)
            if not fields:
                continue
        else:
            fields = ()
        out.append(EventDifference(index, e, a, tuple(fields)))
        if len(out) >= limit:
            break
    return out


# ------------------------------------------------------------------------------------------ showing

_SKIP_IN_LINE = ("t", "seq", "kind")


def _short(value: Any, width: int = 60) -> str:
    if value is MISSING:
        return repr(value)
    text = value if isinstance(value, str) and value else json.dumps(value, sort_keys=True, separators=(",", ":"))
    return text if len(text) <= width else text[: width - 1] + "…"


def event_line(index: int, event: dict | None, width: int = 110) -> str:
    """One event in a line: `#index t=… kind  field=value …` (values shortened)."""
    if event is None:
        return f"#{index} <no event: the trace has ended>"
    t = event.get("t")
    stamp = f"t={t:.6f}" if isinstance(t, (int, float)) else f"t={t}"
    fields = " ".join(f"{k}={_short(v, 40)}" for k, v in sorted(event.items()) if k not in _SKIP_IN_LINE)
    line = f"#{index} {stamp} {event.get('kind', '?')}  {fields}"
    return line if len(line) <= width else line[: width - 1] + "…"


def describe_mismatch(name: str, expected: Sequence[dict], actual: Sequence[dict], *, limit: int = 3,
                      context: int = 2, abs_tol: float = 0.0, golden_path: str | None = None) -> str | None:
    """The readable explanation of how `actual` differs from the golden `expected`, or None when
    they are equal. Shows the counts, then for each of the first `limit` differing events the
    `context` events before it (as recorded now), the event on both sides and each differing field."""
    diffs = first_differences(expected, actual, limit=limit, abs_tol=abs_tol)
    if not diffs:
        return None
    where = f" ({golden_path})" if golden_path else ""
    lines = [f"trace differs from golden {name!r}{where}: {len(expected)} events expected, "
             f"{len(actual)} recorded; first difference at event #{diffs[0].index}"]
    shown_until = -1
    for diff in diffs:
        lines.append("")
        for i in range(max(shown_until + 1, diff.index - context), diff.index):
            lines.append("    " + event_line(i, actual[i] if i < len(actual) else expected[i]))
        lines.append("  expected " + event_line(diff.index, diff.expected))
        lines.append("  recorded " + event_line(diff.index, diff.actual))
        for field in diff.fields[:8]:
            lines.append(f"      {field.path}: expected {_short(field.expected)!s}, recorded {_short(field.actual)!s}")
        if len(diff.fields) > 8:
            lines.append(f"      … and {len(diff.fields) - 8} more field(s)")
        shown_until = diff.index
    total = sum(1 for _ in first_differences(expected, actual, limit=10**9, abs_tol=abs_tol))
    if total > len(diffs):
        lines.append(f"\n  … {total - len(diffs)} more differing event(s)")
    lines.append(UPDATE_HINT)
    return "\n".join(lines)


# -------------------------------------------------------------------------------------------- store

def write_atomically(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder and a rename, so a reader
    never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)          # mkstemp makes it private; a golden file is for everyone to read
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class GoldenStore:
    """A folder of golden traces, `NAME.jsonl` each.

    `check(name, source)` compares the events of `source` with the golden file: equal → returns;
    different or missing → raises GoldenMismatch with the readable diff. With `update=True` it
    (re)writes the file instead and records the name in `written`. `abs_tol` allows numbers to differ
    by that much (default 0: byte-identical runs are the contract).
    """

    def __init__(self, folder: str | os.PathLike, *, update: bool = False, abs_tol: float = 0.0,
                 limit: int = 3, context: int = 2):
        self.folder = Path(folder)
        self.update = update
        self.abs_tol = abs_tol
        self.limit = limit
        self.context = context
        self.written: list[Path] = []

    def path(self, name: str) -> Path:
        """The golden file of `name` (a plain name: letters, digits, `-`, `_`, `.`)."""
        if not name or any(c in name for c in "/\\") or name.startswith("."):
            raise ValueError(f"golden name {name!r} must be a plain file name (no folders, not hidden)")
        return self.folder / f"{name}{GOLDEN_SUFFIX}"

    def check(self, name: str, source: Trace | Iterable[dict] | bytes | str | os.PathLike) -> list[dict]:
        """Compare (or, updating, store) the trace `source` as golden `name`; returns its events."""
        actual = events_of(source)
        path = self.path(name)
        if self.update:
            data = to_jsonl_bytes(actual)
            if not path.is_file() or path.read_bytes() != data:
                write_atomically(path, data)
                self.written.append(path)
            return actual
        if not path.is_file():
            raise GoldenMismatch(f"no golden trace {name!r} ({path}); {UPDATE_HINT.replace('accept', 'create')}")
        expected = read_events(path)
        message = describe_mismatch(name, expected, actual, limit=self.limit, context=self.context,
                                    abs_tol=self.abs_tol, golden_path=str(path))
        if message is not None:
            raise GoldenMismatch(message)
        return actual


# ------------------------------------------------------------------------------------------ running

def scenario_events(scenario: Any, *, duration_s: float | None = None, seed: int | None = None,
                    overrides: Mapping[str, Any] | None = None, kinds: Iterable[str] | None = None) -> list[dict]:
    """Run `scenario` (a bundled name, a TOML path, or a `Scenario`) and return its trace events.

    `duration_s` and `seed` override the scenario's (keep golden runs short: a few seconds of
    simulated time), `overrides` are further dotted keys (`{"guidance.z0_m": 8.0}`), and `kinds`
    keeps only events of those kinds (None: every event). The events are those `aop run --trace`
    writes (`aop.scenario.runner.run_scenario`). Raises ScenarioError / RunInputError for bad input,
    as `aop run` does.
    """
    from aop.scenario import Scenario, load
    from aop.scenario.runner import run_scenario

    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    changes: dict[str, Any] = dict(overrides or {})
    if duration_s is not None:
        changes["duration_s"] = float(duration_s)
    if seed is not None:
        changes["seed"] = int(seed)
    if changes:
        sc = sc.with_overrides(changes)
    events = events_of(run_scenario(sc, keep_trace=True).trace.events)
    if kinds is not None:
        wanted = set(kinds)
        events = [e for e in events if e["kind"] in wanted]
    return events
