"""MessageBus connections: connect="all" (every pair) or "explicit" (bus.connect), arrival counts."""

import pytest

from aop.runtime import Kernel, Network, RuntimeModelError, delay
from aop.runtime.abcm import INFORM, MessageBus


def _bus(connect):
    net = Network.from_dict({"processors": {"t0": {}, "t1": {}}, "links": [["t0", "t1"]],
                             "placement": {"a": "t0", "b": "t1", "c": "t1"}})
    k = Kernel(net)
    bus = MessageBus(k, connect=connect)
    return k, bus, [bus.agent(n) for n in ("a", "b", "c")]


def _pairs(bus):
    return sorted(f"{a}->{b}" for a in bus.ports for b in bus.peers(a))


def test_all_connects_every_ordered_pair_without_a_process():
    k, bus, _ = _bus("all")
    assert _pairs(bus) == ["a->b", "a->c", "b->a", "b->c", "c->a", "c->b"]
    assert bus.connected("a", "c") and bus.connected("c", "b") and bus.connected("a", "a")
    assert k.live_processes == []          # messages travel without couriers; mail boxes start lazily


def test_explicit_connects_only_the_named_pairs_both_ways_once():
    k, bus, _ = _bus("explicit")
    assert _pairs(bus) == []
    bus.connect("a", "b")
    bus.connect("b", "a")          # already connected: a no-op
    bus.connect("a", "c", both=False)
    assert _pairs(bus) == ["a->b", "a->c", "b->a"]
    assert bus.peers("a") == {"b", "c"} and bus.peers("c") == set()
    assert not bus.connected("c", "a")


def test_order_is_preserved_per_connected_pair():
    k, bus, (a, b, c) = _bus("explicit")
    bus.connect("a", "b")
    bus.connect("c", "b")
    got = []

    def sender(port, tag):
        for i in range(5):
            yield from port.send("b", INFORM, (tag, i))

    def receiver(port):
        while True:
            got.extend(m.content for m in (yield from port.take_all()))
            yield delay(1e-4)

    k.spawn(sender(a, "a"), "a", processor="t0")
    k.spawn(sender(c, "c"), "c", processor="t1")
    k.spawn(receiver(b), "b", processor="t1", daemon=True)
    k.run(until=0.01)
    assert [i for tag, i in got if tag == "a"] == list(range(5))
    assert [i for tag, i in got if tag == "c"] == list(range(5))
    assert b.arrivals == 10 and b.pending == 0


def test_sending_to_an_unconnected_agent_is_a_clear_error():
    k, bus, (a, b, c) = _bus("explicit")
    bus.connect("a", "b")

    def sender(port):
        yield from port.send("c", INFORM, ("x", 1))

    k.spawn(sender(a), "a", processor="t0")
    with pytest.raises(Exception) as info:
        k.run()
    cause = info.value.__cause__
    assert isinstance(cause, RuntimeModelError)
    assert "'a' sends to 'c' but is not connected to it" in str(cause)


def test_connect_checks_names_time_and_mode():
    k, bus, _ = _bus("explicit")
    with pytest.raises(RuntimeModelError, match="unknown agent 'z'"):
        bus.connect("a", "z")
    with pytest.raises(ValueError):
        MessageBus(k, connect="some")
    k.run(until=0.0)
    with pytest.raises(RuntimeModelError, match="before the first"):
        bus.connect("a", "b")


def test_pending_and_the_arrival_hook():
    k, bus, (a, b, c) = _bus("explicit")
    bus.connect("a", "b")
    seen = []
    b.on_arrival = lambda msg: seen.append((k.now, msg.content, b.pending))

    def sender(port):
        yield from port.send("b", INFORM, ("x", 1))
        yield from port.send("b", INFORM, ("x", 2))

    k.spawn(sender(a), "a", processor="t0")
    k.run(until=0.01)
    assert [(content, pending) for _, content, pending in seen] == [(("x", 1), 1), (("x", 2), 2)]
    assert b.pending == 2 and b.arrivals == 2

    taken = []

    def taker(port):
        taken.extend((yield from port.take_all()))

    k.spawn(taker(b), "b", processor="t1")
    k.run(until=0.02)
    assert len(taken) == 2 and b.pending == 0 and b.arrivals == 2
