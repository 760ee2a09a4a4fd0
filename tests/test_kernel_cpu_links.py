"""Processors (CPU contention, priorities, switch cost, utilisation) and link transfer arithmetic."""

import pytest

from aop.runtime import HIGH, LOW, CostTable, Kernel, Network, compute, delay

US = 1e-6


def two_node(**link):
    return Network.from_dict({"processors": {"t0": {}, "t1": {}},
                              "links": [{"between": ["t0", "t1"], **link}]})


def test_busy_processor_delays_a_cohosted_process():
    k = Kernel()
    k.add_processor("t0", CostTable(switch_s=0.0))
    done = {}

    def worker(name, instructions):
        yield compute(instructions=instructions)
        done[name] = k.now

    k.spawn(worker("a", 10_000), "a", processor="t0")   # 1 ms at 10 MIPS
    k.spawn(worker("b", 5_000), "b", processor="t0")    # 0.5 ms, but waits for a
    k.spawn(worker("c", 5_000), "c")                    # unplaced: no contention
    k.run()
    assert done["a"] == pytest.approx(1e-3)
    assert done["b"] == pytest.approx(1.5e-3)
    assert done["c"] == pytest.approx(0.5e-3)
    assert k.utilisation()["t0"] == pytest.approx(1.0)


def test_switch_cost_and_flops_are_charged():
    k = Kernel()
    k.add_processor("t0")   # T800 defaults
    times = []

    def worker():
        yield compute(flops=1500)          # 1 ms at 1.5 MFLOPS
        times.append(k.now)

    k.spawn(worker(), processor="t0")
    k.run()
    assert times == [pytest.approx(1 * US + 1e-3)]
    assert k.processors["t0"].busy_s == pytest.approx(1 * US + 1e-3)


def test_high_priority_preempts_a_low_priority_compute_burst():
    k = Kernel()
    k.add_processor("t0", CostTable(switch_s=0.0))
    done = {}

    def low():
        yield compute(seconds=1.0)
        done["low"] = k.now

    def high():
        yield delay(0.25)
        yield compute(seconds=0.5)
        done["high"] = k.now

    k.spawn(low(), "low", processor="t0", priority=LOW)
    k.spawn(high(), "high", processor="t0", priority=HIGH)
    k.run()
    assert done["high"] == pytest.approx(0.75)
    assert done["low"] == pytest.approx(1.5)      # 0.25 before, 0.75 after the preemption
    assert k.utilisation()["t0"] == pytest.approx(1.0)


def test_high_priority_runs_first_and_low_priority_keeps_fifo_order():
    k = Kernel()
    k.add_processor("t0", CostTable(switch_s=0.0))
    order = []

    def job(name):
        yield compute(seconds=1.0)
        order.append(name)

    k.spawn(job("first"), processor="t0", priority=LOW)
    k.spawn(job("low"), processor="t0", priority=LOW)
    k.spawn(job("high"), processor="t0", priority=HIGH)
    k.run()
    # "first" holds the CPU when "high" arrives, but its burst yields to it; then lows in FIFO order
    assert order == ["high", "first", "low"]


def test_one_hop_transfer_time_is_bytes_over_bandwidth_plus_latency():
    k = Kernel(two_node(bandwidth_bps=1e6, latency_s=1e-3))
    for cpu in k.processors.values():
        cpu.cost = CostTable(switch_s=0.0)
    ch = k.channel("c", src="t0", dst="t1")
    got = []

    def writer(out):
        yield out.write(b"x" * 996)          # 1000 bytes with the length prefix

    def reader(inp):
        got.append(((yield inp.read()), k.now))

    k.spawn(writer(ch), processor="t0")
    k.spawn(reader(ch), processor="t1")
    k.run()
    assert got[0][1] == pytest.approx(1000 * 8 / 1e6 + 1e-3)
    link = k.links[("t0", "t1")]
    assert (link.messages, link.bytes_sent) == (1, 1000)


def test_two_hops_store_and_forward_charges_each_link():
    net = Network.from_dict({"processors": {"a": {"switch_s": 0}, "b": {"switch_s": 0}, "c": {"switch_s": 0}},
                             "links": [{"between": ["a", "b"], "bandwidth_bps": 8e6, "latency_s": 1e-6},
                                       {"between": ["b", "c"], "bandwidth_bps": 4e6, "latency_s": 2e-6}]})
    k = Kernel(net)
    ch = k.channel("c", src="a", dst="c")
    got = []

    def writer(out):
        yield out.write(1.0)                 # 8 bytes

    def reader(inp):
        yield inp.read()
        got.append(k.now)

    k.spawn(writer(ch), processor="a")
    k.spawn(reader(ch), processor="c")
    k.run()
    hop1 = 8 * 8 / 8e6 + 1e-6
    hop2 = 8 * 8 / 4e6 + 2e-6
    assert got == [pytest.approx(hop1 + hop2)]
    assert k.links[("a", "b")].busy_s == pytest.approx(hop1)
    assert k.links[("b", "c")].busy_s == pytest.approx(hop2)
    assert k.link_utilisation()["b->c"] == pytest.approx(hop2 / (hop1 + hop2))


def test_a_busy_link_makes_the_next_message_wait():
    k = Kernel(two_node(bandwidth_bps=8e6, latency_s=0.0))
    for cpu in k.processors.values():
        cpu.cost = CostTable(switch_s=0.0)
    c1, c2 = k.channel("c1", src="t0", dst="t1"), k.channel("c2", src="t0", dst="t1")
    got = {}

    def writer(out, payload):
        yield out.write(payload)

    def reader(inp):
        yield inp.read()
        got[inp.name] = k.now

    k.spawn(writer(c1, b"x" * 996), processor="t0")   # 1000 bytes: 1 ms
    k.spawn(writer(c2, b"y" * 996), processor="t0")
    k.spawn(reader(c1))
    k.spawn(reader(c2))
    k.run()
    assert got == {"c1": pytest.approx(1e-3), "c2": pytest.approx(2e-3)}


def test_same_processor_channel_has_no_link_cost():
    k = Kernel(two_node())
    ch = k.channel("local", src="t0", dst="t0")
    assert type(ch).__name__ == "Channel" and ch.route == ()
