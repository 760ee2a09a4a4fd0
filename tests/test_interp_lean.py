"""The lean cycle: instantaneous actions run by the control module, processes started when needed,
Generators made on first draw — without changing what the agents do."""

from __future__ import annotations

import numpy as np

from aop.lang import parse_source
from aop.runtime import Kernel, Trace
from aop.runtime.bindings import Actions
from aop.runtime.channels import delay
from aop.runtime.system import AgentSpec, System, _agent_seeds
from aop.testing import build_system

COUNTER = """
agent counter period 1 s
beliefs:
    B(count, 0)
capabilities:
    CAN(increment)
    CAN(wait.a.bit)
rules:
    COMMIT(true, count < 3, (counter, increment))
    COMMIT(true, count == 1, (counter, wait.a.bit))
action increment()
action wait.a.bit()
"""


def _actions(log: list, generator_wait: bool) -> Actions:
    actions = Actions("counter")

    @actions.primitive("increment")
    def increment(ctx):
        log.append(("increment", ctx.now))
        ctx.believe("count", ctx.belief("count") + 1)

    if generator_wait:
        @actions.primitive("wait.a.bit")
        def wait_a_bit(ctx):
            log.append(("wait", ctx.now))
            yield delay(2.5)                   # keeps the actions process busy over two ticks
    else:
        @actions.primitive("wait.a.bit")
        def wait_a_bit(ctx):
            log.append(("wait", ctx.now))
    return actions


def _processes(system) -> set[str]:
    return {p.name for p in system.kernel.live_processes}


def test_instantaneous_actions_need_no_actions_process_or_mail_box():
    log: list = []
    system = build_system(COUNTER, {"counter": _actions(log, generator_wait=False)})
    system.run(until=5.5)
    agent = system.agents["counter"]
    assert agent.mind.belief("count") == 3
    assert [t for name, t in log if name == "increment"] == [0.0, 1.0, 2.0]   # at the tick (unplaced)
    assert "counter.actions" not in _processes(system)
    assert "counter.mailbox" not in _processes(system)
    assert agent.deadline_misses == 0


def test_an_action_that_waits_goes_to_the_actions_process_and_keeps_the_order():
    log: list = []
    system = build_system(COUNTER, {"counter": _actions(log, generator_wait=True)})
    system.run(until=6.5)
    assert "counter.actions" in _processes(system)
    # at tick 1 increment (due first) runs at once and wait.a.bit goes to the actions process;
    # the tick-2 increment queues behind the waiting action instead of overtaking it
    names = [name for name, _ in log]
    assert names == ["increment", "increment", "wait", "increment"]
    times = dict(enumerate(t for _, t in log))
    assert times[3] >= times[2] + 2.5                     # after the wait, in the actions process
    assert system.agents["counter"].mind.belief("count") == 3


def test_a_message_starts_the_receivers_mail_box():
    log: list = []
    system = build_system(COUNTER, {"counter": _actions(log, generator_wait=False)})
    assert "counter.mailbox" not in _processes(system)
    system.external("world").post_inform("counter", "count", 2.0)
    system.run(until=2.5)
    assert "counter.mailbox" in _processes(system)
    assert system.agents["counter"].mind.belief("count") == 3


def test_agent_generators_are_the_spawned_children_of_the_seed():
    lazy = [make().integers(1 << 40, size=3).tolist() for make in _agent_seeds(11, 4)]
    eager = [np.random.default_rng(s).integers(1 << 40, size=3).tolist()
             for s in np.random.SeedSequence(11).spawn(4)]
    assert lazy == eager


def test_same_seed_same_trace_with_random_choice():
    source = """
agent chooser period 0.5 s
capabilities:
    CAN(a)
    CAN(b)
commitments:
    OBL(chooser, pick)
action a()
action b()
macro pick:
    DO a OR b
"""
    def run() -> bytes:
        actions = Actions("chooser")
        actions.primitive("a")(lambda ctx: ctx.believe("last", "a"))
        actions.primitive("b")(lambda ctx: ctx.believe("last", "b"))
        kernel = Kernel(trace=Trace())
        kernel.add_processor("t0")
        System(kernel, [AgentSpec(parse_source(source).agents[0], actions, processor="t0")],
               seed=5, choice="random").run(until=10.0)
        return kernel.trace.to_jsonl_bytes()
    first = run()
    assert first == run()
    assert b'"value":"a"' in first and b'"value":"b"' in first
