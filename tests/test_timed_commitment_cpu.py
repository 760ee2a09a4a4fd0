"""A timed commitment runs at the first tick at or after its due time also when the agent runs on a
processor with the CPU model: the process switch that resumes a sleeping agent at its due tick
(about 1 µs on a T800) puts it a little after the tick's start, which must not count as that tick
having passed."""

from __future__ import annotations

import pytest

from aop.lang import parse_source
from aop.runtime import Kernel, Trace
from aop.runtime.bindings import Actions
from aop.runtime.channels import compute
from aop.runtime.system import AgentSpec, System

PERIOD = 1.0

CLERK = """
agent clerk period 1 s
commitments:
    OBL(clerk, ring at 6 s)
capabilities:
    CAN(ring)
    CAN(chat)
rules:
    COMMIT(REQUEST(world, chat), true, (world, chat))
action ring()
action chat()
"""


def _clerk_actions(log: list, generator: bool, name: str = "clerk") -> Actions:
    actions = Actions(name)

    if generator:                          # goes to the actions process
        @actions.primitive("ring")
        def ring(ctx):
            log.append((ctx.agent, "ring", ctx.now))
            yield compute(instructions=100)
    else:                                  # run by the control module itself
        @actions.primitive("ring")
        def ring(ctx):
            log.append((ctx.agent, "ring", ctx.now))

    @actions.primitive("chat")
    def chat(ctx):
        log.append((ctx.agent, "chat", ctx.now))
    return actions


def _system(log: list, *, generator: bool = False, names: tuple[str, ...] = ("clerk",)) -> System:
    kernel = Kernel(trace=Trace())
    kernel.add_processor("t0")             # the default cost table: a T800, 1 µs process switch
    specs = [AgentSpec(parse_source(CLERK.replace("clerk", n)).agents[0], _clerk_actions(log, generator, n),
                       processor="t0") for n in names]
    return System(kernel, specs, externals=("world",))


def _at_due_tick(t: float, due: float) -> bool:
    """At the due tick: its CPU time after the tick's start, never a whole period late."""
    return due <= t < due + PERIOD / 2


@pytest.mark.parametrize("generator", [False, True], ids=["plain", "generator"])
def test_a_sleeping_agent_on_a_processor_runs_its_timed_commitment_at_the_due_tick(generator):
    log: list = []
    system = _system(log, generator=generator)
    system.run(until=20.0)
    (ring,) = log
    assert ring[1] == "ring" and _at_due_tick(ring[2], 6.0), ring
    trace = system.kernel.trace
    (done,) = [e for e in trace.of_kind("done") if e["agent"] == "clerk"]
    assert done["due"] == pytest.approx(6.0) and _at_due_tick(done["t"], 6.0), done
    # it slept from tick 0 to the due tick (it did not tick its way there) and ran tick 6, not 7
    ticks = [e["tick"] for e in trace.of_kind("tick") if e["agent"] == "clerk"]
    assert ticks[:2] == [0, 6], ticks
    assert system.agents["clerk"].deadline_misses == 0


def test_agents_sharing_a_processor_each_run_their_commitment_at_the_due_tick():
    # they all wake at 6 s and queue for the one CPU: each resumes later than the last
    log: list = []
    names = ("clerk", "ann", "ben", "cid")
    system = _system(log, names=names)
    system.run(until=20.0)
    assert sorted(agent for agent, _, _ in log) == sorted(names)
    assert all(_at_due_tick(t, 6.0) for _, _, t in log), log
    assert len({t for _, _, t in log}) == len(names)        # the CPU is shared: one after another


def test_a_message_wakes_it_at_the_next_tick_and_the_timer_still_at_the_due_tick():
    # a request arriving mid-tick while it sleeps is taken at the next tick boundary (3 s), not
    # held until the timer; the timer then wakes it at the due tick as before
    log: list = []
    system = _system(log)
    system.run(until=2.5)
    system.external("world").post("clerk", "REQUEST", "chat")
    system.run(until=20.0)
    assert [what for _, what, _ in log] == ["chat", "ring"]
    (_, _, chat), (_, _, ring) = log
    assert _at_due_tick(chat, 3.0) and _at_due_tick(ring, 6.0), log
