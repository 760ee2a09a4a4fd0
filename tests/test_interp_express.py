"""Express messages are handled at the next action boundary, not only at the next tick."""

from __future__ import annotations

from aop.runtime.bindings import Actions
from aop.runtime.channels import delay
from aop.testing import build_system

SEQUENCE = """
agent server period 1.0 s
beliefs:
    B(ready, true)
    B(c.allowed, true)
capabilities:
    CAN(a)
    CAN(b)
    B(c.allowed, true) -> CAN(c)
rules:
    COMMIT(REQUEST(world, job), true, (world, job))
action a()
action b()
action c()
macro job:
    DO a THEN DO b THEN DO c
"""


def step_actions(log: list) -> Actions:
    actions = Actions("server")
    for name in ("a", "b", "c"):
        def make(name: str):
            def body(ctx):
                log.append((name, round(ctx.now, 6)))
                yield delay(0.3)                 # each step takes virtual time
            return body
        actions.primitive(name)(make(name))
    return actions


def _run(message: tuple, *, express: bool, at: float = 1.35, until: float = 1.99):
    log: list = []
    system = build_system(SEQUENCE, {"server": step_actions(log)})
    world = system.external("world")

    def driver():
        yield from world.request("server", "job")
        yield delay(at)                          # the job starts at tick 1: step b is 1.3 .. 1.6
        kind, *content = message
        if kind == "UNREQUEST":
            yield from world.unrequest("server", content[0], express=express)
        else:
            yield from world.inform("server", content[0], content[1], express=express)
    system.kernel.spawn(driver(), "world.driver")
    system.run(until=until)
    return system, log


def test_express_unrequest_stops_the_sequence_before_step_3_within_the_tick():
    system, log = _run(("UNREQUEST", "job"), express=True)
    assert [n for n, _ in log] == ["a", "b"]
    ended = list(system["server"].mind.commitments.ended)
    assert ended[-1].action == "job" and ended[-1].status == "dropped"
    assert ended[-1].why == "unrequested by world"
    drops = system.kernel.trace.of_kind("drop")
    assert drops and drops[-1]["t"] < 2.0        # tick 1: before the next tick at 2.0 s
    assert system["server"].ticks == 2


def test_ordinary_unrequest_waits_for_the_next_tick():
    system, log = _run(("UNREQUEST", "job"), express=False)
    assert [n for n, _ in log] == ["a", "b", "c"]   # step 3 ran: the message is still buffered
    assert system["server"].port.pending == 1
    assert not system.kernel.trace.of_kind("drop")
    system.run(until=2.5)                        # taken at tick 2
    assert system["server"].port.pending == 0
    assert system["server"].messages_received == 2


def test_ordinary_unrequest_takes_effect_at_the_next_tick_in_a_longer_sequence():
    source = SEQUENCE.replace("DO a THEN DO b THEN DO c", "DO a THEN DO b THEN DO c THEN DO a THEN DO b")
    log: list = []
    system = build_system(source, {"server": step_actions(log)})
    world = system.external("world")

    def driver():
        yield from world.request("server", "job")
        yield delay(1.35)
        yield from world.unrequest("server", "job")
    system.kernel.spawn(driver(), "world.driver")
    system.run(until=3.0)
    assert [n for n, _ in log] == ["a", "b", "c", "a"]   # dropped at tick 2 (2.0 s), stops before step 5
    drops = system.kernel.trace.of_kind("drop")
    assert drops and 2.0 <= drops[-1]["t"] < 2.2


def test_express_inform_mid_sequence_is_seen_by_the_next_steps_capability_check():
    system, log = _run(("INFORM", "c.allowed", False), express=True)
    assert [n for n, _ in log] == ["a", "b"]     # c no longer capable at the boundary after b
    mind = system["server"].mind
    assert mind.beliefs.get("c.allowed").value is False
    assert mind.beliefs.get("c.allowed").source == "world"
    stops = [e for e in system.kernel.trace.of_kind("expand") if e.get("what") == "sequence stopped"]
    assert stops and stops[-1]["detail"] == "step 3 not capable" and stops[-1]["t"] < 2.0


def test_ordinary_inform_mid_sequence_waits_for_the_tick():
    system, log = _run(("INFORM", "c.allowed", False), express=False)
    assert [n for n, _ in log] == ["a", "b", "c"]
    assert system["server"].mind.beliefs.get("c.allowed").value is True


def test_express_request_mid_sequence_fires_its_rule_at_the_boundary():
    log: list = []
    source = SEQUENCE.replace("rules:", "rules:\n    COMMIT(REQUEST(world, b), true, (world, b))")
    system = build_system(source, {"server": step_actions(log)})
    world = system.external("world")

    def driver():
        yield from world.request("server", "job")
        yield delay(1.35)
        yield from world.request("server", "b", express=True)
    system.kernel.spawn(driver(), "world.driver")
    system.run(until=1.99)
    commits = [e for e in system.kernel.trace.of_kind("commit") if e.get("action") == "b"]
    assert commits and 1.6 <= commits[0]["t"] < 2.0     # committed at the boundary after step b


def test_no_express_message_no_boundary_work():
    system, log = _run(("INFORM", "other", 1.0), express=False)
    assert system["server"].interp.express == 0
    assert not [e for e in system.kernel.trace.of_kind("comm") if e["chan"] == "server.ctl" and 1.0 < e["t"] < 2.0]
    assert [n for n, _ in log] == ["a", "b", "c"]
