"""Trace recorder: events as dicts, serialised as canonical JSON Lines, hashed with SHA-256.

An event is `{"t": virtual time, "seq": sequence number, "kind": ..., **fields}`. Serialisation is
canonical so that equal runs give byte-identical files: keys sorted, no spaces, floats as Python's
shortest round-trip repr, and no NaN/Infinity (non-finite floats become the strings "nan", "inf",
"-inf"). Values that are not JSON are converted by `to_jsonable` (numpy arrays and scalars, enums,
dataclasses, tuples, sets, objects with a `to_trace()` method); anything else becomes its type name,
never its repr (a repr may hold a memory address, which would break reproducibility). The converter
of each class is found once; a frozen dataclass's `to_trace()` is converted once per instance (its
fields cannot change), so a value traced several times is converted once.

The kernel emits kinds "start", "end", "comm", "timer", "link", "poison", "deadlock"; ABCM/1 emits
"send" and "receive"; other layers emit their own kinds (belief, commit, action, state, sample,
fault) through `Trace.emit`.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
from typing import Any, Callable, IO, Iterator

import numpy as np


def to_jsonable(value: Any) -> Any:
    """A JSON-ready copy of `value` (see the module docstring for the conversion rules)."""
    cls = value.__class__
    if cls is str or cls is bool or cls is int or value is None:
        return value
    if cls is float:
        if value - value == 0.0:        # finite (inf - inf and nan - nan are nan)
            return value
        return "nan" if value != value else ("inf" if value > 0 else "-inf")
    if cls is tuple or cls is list:
        return [v if (c := v.__class__) is str or (c is float and v - v == 0.0) else to_jsonable(v)
                for v in value]
    if cls is dict:
        return {k if k.__class__ is str else str(k):
                v if (c := v.__class__) is str or (c is float and v - v == 0.0) else to_jsonable(v)
                for k, v in value.items()}
    return _to_jsonable_other(value)


def _to_jsonable_other(value: Any) -> Any:
    """`to_jsonable` for everything but the exact built-in scalars, tuples and lists: by the
    converter of the value's class, found once per class (a message or a ping is converted many
    times per run)."""
    converter = _CONVERTERS.get(value.__class__)
    if converter is None:
        converter = _CONVERTERS[value.__class__] = _converter_for(value)
    return converter(value)


def _via_to_trace(value: Any) -> Any:
    return to_jsonable(value.to_trace())


_FROZEN_CONVERTED: dict[int, tuple[Any, Any]] = {}   # id -> (frozen value, its JSON-ready form)


def _via_to_trace_frozen(value: Any) -> Any:
    """`to_trace()` of a frozen dataclass, converted once per instance: its fields cannot change,
    and one value (a ping) is traced several times (sent, believed, passed on). The entry holds the
    instance, so its id is not reused while it is cached; the result is shared, never mutated."""
    entry = _FROZEN_CONVERTED.get(id(value))
    if entry is not None and entry[0] is value:
        return entry[1]
    converted = to_jsonable(value.to_trace())
    if len(_FROZEN_CONVERTED) >= 256:
        _FROZEN_CONVERTED.clear()
    _FROZEN_CONVERTED[id(value)] = (value, converted)
    return converted


def _via_enum(value: Any) -> Any:
    return value.name


def _converter_for(value: Any) -> Callable[[Any], Any]:
    """The conversion of `value`'s class: `to_trace()` or the enum's name when the class has one,
    else the general rules (`_convert_other`)."""
    if isinstance(value, (bool, str, int, float, list, tuple, dict, set, frozenset, np.generic, np.ndarray)):
        return _convert_other          # those rules come first, whatever else the class has
    if isinstance(value, enum.Enum):
        return _via_enum
    if callable(getattr(value.__class__, "to_trace", None)):
        params = getattr(value.__class__, "__dataclass_params__", None)
        return _via_to_trace_frozen if params is not None and params.frozen else _via_to_trace
    return _convert_other


_CONVERTERS: dict[type, Callable[[Any], Any]] = {}


def _convert_other(value: Any) -> Any:
    """The general rules of `to_jsonable` for a value of any other class."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted((to_jsonable(v) for v in value), key=repr)
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    to_trace = getattr(value, "to_trace", None)
    if callable(to_trace):
        return to_jsonable(to_trace())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return f"<{type(value).__name__}>"


# The canonical encoder, built once: what json.dumps(event, sort_keys=True, separators=(",", ":"),
# allow_nan=False, ensure_ascii=False) runs on every call (the C encoder when there is one), without
# building a JSONEncoder and its encoder function per event. Same bytes.
_ENCODER = json.JSONEncoder(sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
_c_make_encoder = getattr(json.encoder, "c_make_encoder", None)
if _c_make_encoder is not None:
    _c_encode = _c_make_encoder({}, _ENCODER.default, json.encoder.encode_basestring, None, ":", ",",
                                True, False, False)

    def _encode(event: dict) -> str:
        return "".join(_c_encode(event, 0))
else:  # pragma: no cover - CPython always has the C encoder
    _encode = _ENCODER.encode


def encode_event(event: dict) -> bytes:
    """One event as one canonical JSON line (with the trailing newline), as UTF-8 bytes."""
    return (_encode(event) + "\n").encode("utf-8")


class Trace:
    """Records trace events in order; optionally streams each line to a binary file as it happens.

    `keep=False` with a `stream` records nothing in memory (long runs); `sha256()` still covers every
    event because the hash is updated line by line. The clock is bound by the kernel that uses this
    trace (`Kernel(trace=...)`); before that, events are stamped t=0.0. `kinds` (a set of kinds, None
    for all) keeps only those kinds; the kernel and the interpreter then skip building the others.
    """

    def __init__(self, stream: IO[bytes] | None = None, keep: bool = True,
                 kinds: frozenset[str] | None = None):
        self.kinds: frozenset[str] | None = kinds
        self.events: list[dict] = []
        self._keep = keep
        self._stream = stream
        self._hash = hashlib.sha256()
        self._seq = 0
        self.clock: Callable[[], float] = lambda: 0.0

    def wants(self, kind: str) -> bool:
        """Whether an event of `kind` would be recorded (`kinds` is None or holds it)."""
        return self.kinds is None or kind in self.kinds

    def emit(self, kind: str, **fields: Any) -> dict:
        """Record an event of `kind` at the bound clock's time; fields are converted by `to_jsonable`."""
        return self.record(self.clock(), kind, fields)

    def record(self, t: float, kind: str, fields: dict) -> dict:
        """Record an event at an explicit virtual time `t` (the kernel's fast entry point); None
        when `kinds` leaves its kind out."""
        if self.kinds is not None and kind not in self.kinds:
            return None
        event = {k: v if (c := v.__class__) is str or c is int or (c is float and v - v == 0.0) or v is None
                 else to_jsonable(v) for k, v in fields.items()}
        event["t"] = t if t.__class__ is float and t - t == 0.0 else to_jsonable(float(t))
        event["seq"] = self._seq
        event["kind"] = kind
        self._seq += 1
        line = encode_event(event)
        self._hash.update(line)
        if self._stream is not None:
            self._stream.write(line)
        if self._keep:
            self.events.append(event)
        return event

    def __len__(self) -> int:
        return self._seq

    def __iter__(self) -> Iterator[dict]:
        return iter(self.events)

    def of_kind(self, *kinds: str) -> list[dict]:
        """The kept events whose kind is one of `kinds`, in order."""
        return [e for e in self.events if e["kind"] in kinds]

    def to_jsonl_bytes(self) -> bytes:
        """Every kept event as canonical JSON Lines (requires keep=True)."""
        if not self._keep:
            raise ValueError("this trace was created with keep=False; its lines went only to the stream")
        return b"".join(encode_event(e) for e in self.events)

    def sha256(self) -> str:
        """Hex SHA-256 of exactly the JSON Lines bytes of every event recorded so far."""
        return self._hash.hexdigest()

    def write_jsonl(self, path: str) -> None:
        """Write the kept events to `path` as JSON Lines."""
        with open(path, "wb") as f:
            f.write(self.to_jsonl_bytes())
