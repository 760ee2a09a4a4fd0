"""Trace format and reproducibility: canonical JSONL, SHA-256, same seed → same bytes, seeds differ."""

import hashlib
import io
import json

import numpy as np

from aop.runtime import Kernel, Network, Trace, delay
from aop.runtime.abcm import INFORM, MessageBus


def racy_run(seed: int) -> tuple[list[str], Trace]:
    """Four processes append to a shared list at the same instants: the order is the interleaving."""
    trace = Trace()
    k = Kernel(schedule="random", seed=seed, trace=trace)
    order: list[str] = []

    def racer(name):
        for _ in range(3):
            yield delay(1.0)
            order.append(name)
            trace.emit("action", who=name)

    for name in "abcd":
        k.spawn(racer(name), name)
    k.run()
    return order, trace


def messaging_run(seed: int) -> bytes:
    net = Network.from_dict({"processors": {"t0": {}, "t1": {}}, "links": [["t0", "t1"]],
                             "placement": {"pilot": "t0", "mapper": "t1"}})
    trace = Trace()
    k = Kernel(net, schedule="random", seed=seed, trace=trace)
    bus = MessageBus(k)
    pilot, mapper = bus.agent("pilot"), bus.agent("mapper")

    def talk(port, other):
        for i in range(3):
            yield from port.send(other, INFORM, {"i": i, "x": 0.1 * i})
            yield delay(0.001)
            yield from port.take_all()

    k.spawn(talk(pilot, "mapper"), "pilot", processor="t0")
    k.spawn(talk(mapper, "pilot"), "mapper", processor="t1")
    k.run()
    return trace.to_jsonl_bytes()


def test_same_seed_gives_byte_identical_trace():
    assert racy_run(7)[1].to_jsonl_bytes() == racy_run(7)[1].to_jsonl_bytes()
    assert messaging_run(3) == messaging_run(3)


def test_different_seeds_give_different_interleavings():
    orders = {tuple(racy_run(seed)[0]) for seed in range(6)}
    assert len(orders) > 1


def test_fifo_schedule_is_spawn_order():
    k = Kernel()
    order = []

    def racer(name):
        yield delay(1.0)
        order.append(name)

    for name in "abcd":
        k.spawn(racer(name), name)
    k.run()
    assert order == list("abcd")


def test_jsonl_is_canonical_and_hash_matches_the_bytes():
    tr = Trace()
    tr.emit("sample", z=0.1, a=np.float64(2.5), arr=np.arange(3), bad=float("nan"), tup=(1, "x"))
    data = tr.to_jsonl_bytes()
    assert data == (b'{"a":2.5,"arr":[0,1,2],"bad":"nan","kind":"sample","seq":0,"t":0.0,'
                    b'"tup":[1,"x"],"z":0.1}\n')
    assert tr.sha256() == hashlib.sha256(data).hexdigest()


def test_streaming_writer_writes_the_same_lines():
    stream = io.BytesIO()
    streamed = Trace(stream=stream, keep=False)
    kept = Trace()
    for tr in (streamed, kept):
        tr.emit("belief", fact="altitude", value=3.2)
        tr.emit("commit", action="follow.terrain")
    assert stream.getvalue() == kept.to_jsonl_bytes()
    assert streamed.sha256() == kept.sha256()


def test_kernel_events_are_recorded_with_virtual_time():
    trace = Trace()
    k = Kernel(trace=trace)
    ch = k.channel("c")

    def w(out):
        yield delay(0.5)
        yield out.write(1)

    def r(inp):
        yield inp.read()

    k.spawn(w(ch), "w")
    k.spawn(r(ch), "r")
    k.run()
    kinds = [(e["kind"], e["t"]) for e in trace]
    assert ("timer", 0.5) in kinds
    comm = trace.of_kind("comm")[0]
    assert (comm["chan"], comm["src"], comm["dst"], comm["value"], comm["t"]) == ("c", "w", "r", 1, 0.5)
    assert [json.loads(line)["seq"] for line in trace.to_jsonl_bytes().splitlines()] == list(range(len(trace)))


def test_encode_event_is_json_dumps_canonical_form():
    from aop.runtime.trace import encode_event, to_jsonable
    import enum as _enum

    class Colour(_enum.Enum):
        RED = 1

    events = [{"t": 0.1, "seq": 3, "kind": "x", "a": [1.5, "s", (2, 3.25e-7)], "b": {"z": None, "é": True}},
              to_jsonable({"v": float("nan"), "w": (float("inf"), -float("inf")), 3: np.float64(2.5),
                           "e": Colour.RED, "arr": np.arange(3.0), "set": {2, 1}, "n": np.int64(4)})]
    for event in events:
        expected = (json.dumps(event, sort_keys=True, separators=(",", ":"), allow_nan=False,
                               ensure_ascii=False) + "\n").encode("utf-8")
        assert encode_event(event) == expected
    assert events[1] == {"v": "nan", "w": ["inf", "-inf"], "3": 2.5, "e": "RED", "arr": [0.0, 1.0, 2.0],
                         "set": [1, 2], "n": 4}


def test_trace_kinds_filter_skips_kernel_events():
    trace = Trace(kinds=frozenset({"note"}))
    kernel = Kernel(trace=trace)

    def proc():
        yield delay(0.5)
        trace.emit("note", x=1)

    kernel.spawn(proc(), "p")
    kernel.run()
    assert [e["kind"] for e in trace] == ["note"] and trace.wants("note") and not trace.wants("timer")
    assert kernel._ktrace is None
