"""The trace encoder's fast paths give exactly the bytes of the general rules."""

import dataclasses
import enum
import json

import numpy as np

from aop.runtime.trace import Trace, encode_event, to_jsonable


class Colour(enum.Enum):
    RED = 1


class Level(enum.IntEnum):
    HIGH = 3


@dataclasses.dataclass(frozen=True)
class Ping:
    ranges: tuple

    def to_trace(self) -> dict:
        return {"ranges": list(self.ranges), "n": len(self.ranges)}


class Counter:
    def __init__(self) -> None:
        self.n = 0

    def to_trace(self) -> dict:
        return {"n": self.n}


def canonical(event: dict) -> bytes:
    return (json.dumps(event, sort_keys=True, separators=(",", ":"), allow_nan=False,
                       ensure_ascii=False) + "\n").encode()


def test_recorded_lines_are_the_canonical_json_of_the_converted_fields():
    trace = Trace()
    ping = Ping((1.5, float("inf"), 2.0))
    fields = [{"a": 1, "b": 0.1, "c": None, "d": True, "e": "é"},
              {"colour": Colour.RED, "level": Level.HIGH, "x": np.float64(2.5), "v": np.arange(3)},
              {"msg": ("ping", ping), "again": ping, "nan": float("nan")},
              {"t_int": 7, "nested": {"k": [1, (2.0, -float("inf"))]}}]
    for k, f in enumerate(fields):
        trace.record(0.25 * k, "kind", f)
    for k, (f, event) in enumerate(zip(fields, trace.events)):
        expected = {key: to_jsonable(value) for key, value in f.items()}
        expected.update(t=0.25 * k, seq=k, kind="kind")
        assert encode_event(event) == canonical(expected)
    assert trace.events[1]["level"] == 3 and trace.events[1]["colour"] == "RED"
    assert trace.events[2]["again"] == {"ranges": [1.5, "inf", 2.0], "n": 3}


def test_a_mutable_value_is_converted_anew_each_time():
    trace = Trace()
    c = Counter()
    trace.record(0.0, "k", {"c": c})
    c.n = 5
    trace.record(0.0, "k", {"c": c})
    assert [e["c"]["n"] for e in trace.events] == [0, 5]
