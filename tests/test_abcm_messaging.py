"""ABCM/1 messaging: past, now (timeout), future (readiness), express overtaking, per-pair order, links."""

import pytest

from aop.runtime import Kernel, Network, delay
from aop.runtime.abcm import INFORM, REQUEST, TIMEOUT, MessageBus, Mode


def setup(placement=None):
    net = Network.from_dict({"processors": {"t0": {}, "t1": {}, "t2": {}},
                             "links": [["t0", "t1"], ["t1", "t2"]],
                             "placement": placement or {"pilot": "t0", "mapper": "t2"}})
    k = Kernel(net)
    bus = MessageBus(k)
    return k, bus, bus.agent("pilot"), bus.agent("mapper")


def responder(port, log, think=0.0):
    while True:
        for m in (yield from port.take_all()):
            log.append(m)
            if m.performative == REQUEST:
                yield delay(think)
                yield from port.reply(m, INFORM, f"done:{m.content}")
        yield delay(1e-4)


def test_past_send_does_not_wait_and_order_is_kept_per_pair():
    k, bus, pilot, mapper = setup()
    sent_at, got = [], []

    def control(port):
        for i in range(5):
            yield from port.send("mapper", INFORM, i)
            sent_at.append(k.now)

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(responder(mapper, got), "mapper", processor="t2", daemon=True)
    k.run(until=0.01)
    assert [m.content for m in got] == [0, 1, 2, 3, 4]
    assert sent_at[-1] < 2e-5          # five sends to the mail box cost only switches, not the 2 hops
    assert all(m.mode is Mode.PAST for m in got)


def test_now_type_ask_gets_the_reply_or_timeout():
    k, bus, pilot, mapper = setup()
    results = []

    def control(port):
        results.append((yield from port.ask("mapper", REQUEST, "quick", timeout=0.01)))
        t0 = k.now
        results.append((yield from port.ask("mapper", REQUEST, "slow", timeout=0.001)))
        results.append(k.now - t0)
        yield delay(0.01)
        results.append((yield from port.take_all()))   # the late reply lands in the inbox

    def mapper_ctl(port):
        while True:
            for m in (yield from port.take_all()):
                yield delay(0.005 if m.content == "slow" else 0.0)
                yield from port.reply(m, INFORM, f"done:{m.content}")
            yield delay(1e-4)

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(mapper_ctl(mapper), "mapper", processor="t2", daemon=True)
    k.run(until=0.1)
    assert results[0].content == "done:quick" and results[0].reply_to == "pilot:1"
    assert results[1] is TIMEOUT
    assert results[2] == pytest.approx(0.001, abs=1e-5)   # plus a few switches
    assert [m.content for m in results[3]] == ["done:slow"]


def test_future_type_readiness_then_result():
    k, bus, pilot, mapper = setup()
    seen = []

    def control(port):
        fut = yield from port.ask_later("mapper", REQUEST, "map")
        seen.append((yield from fut.ready()))
        seen.append((yield from fut.result(timeout=1e-6)))
        yield delay(0.01)
        seen.append((yield from fut.ready()))
        seen.append((yield from fut.result()).content)
        seen.append((yield from port.take_all()))

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(responder(mapper, [], think=0.002), "mapper", processor="t2", daemon=True)
    k.run(until=0.1)
    assert seen == [False, TIMEOUT, True, "done:map", []]


def test_express_overtakes_ordinary_messages():
    k, bus, pilot, mapper = setup()
    batches = []

    def control(port):
        for i in range(4):
            yield from port.send("mapper", INFORM, f"ordinary{i}")
        yield from port.send("mapper", INFORM, "urgent", express=True)

    def mapper_ctl(port):
        yield delay(0.01)                # let everything arrive
        batches.append([m.content for m in (yield from port.take_all())])

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(mapper_ctl(mapper), "mapper", processor="t2")
    k.run()
    assert batches[0][0] == "urgent"
    assert batches[0][1:] == ["ordinary0", "ordinary1", "ordinary2", "ordinary3"]


def test_express_jumps_the_senders_outgoing_queue():
    k, bus, pilot, mapper = setup()
    arrivals = []

    def control(port):
        for i in range(6):
            yield from port.send("mapper", INFORM, ("big", i, b"x" * 2000))
        yield from port.send("mapper", INFORM, "urgent", express=True)

    def mapper_ctl(port):
        for _ in range(200):
            arrivals.extend(m.content if isinstance(m.content, str) else m.content[1]
                            for m in (yield from port.take_all()))
            yield delay(1e-4)

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(mapper_ctl(mapper), "mapper", processor="t2")
    k.run()
    assert arrivals.index("urgent") < arrivals.index(5)
    assert [a for a in arrivals if a != "urgent"] == [0, 1, 2, 3, 4, 5]


def test_agents_on_one_transputer_pay_no_link_cost():
    k, bus, pilot, mapper = setup({"pilot": "t1", "mapper": "t1"})

    def control(port):
        yield from port.send("mapper", INFORM, "hello")

    k.spawn(control(pilot), "pilot", processor="t1")
    k.spawn(responder(mapper, []), "mapper", processor="t1", daemon=True)
    k.run(until=0.01)
    assert all(d.messages == 0 for d in k.links.values())


def test_messages_between_remote_agents_cross_every_hop():
    k, bus, pilot, mapper = setup()

    def control(port):
        yield from port.send("mapper", INFORM, 1.0)

    k.spawn(control(pilot), "pilot", processor="t0")
    k.spawn(responder(mapper, []), "mapper", processor="t2", daemon=True)
    k.run(until=0.01)
    assert k.links[("t0", "t1")].messages == 1 and k.links[("t1", "t2")].messages == 1
    assert k.links[("t0", "t1")].bytes_sent == 16 + 8    # header + a float
