"""The interpreter's cycle: messages, rules, capabilities, execution, macros, ABCM/1 modes."""

from __future__ import annotations

import pytest

from aop.runtime.bindings import Actions
from aop.runtime.channels import delay
from aop.testing import build_system, expect_belief, expect_commitment, expect_sent


def recorder(agent: str, names: list[str], log: list) -> Actions:
    actions = Actions(agent)
    def make(name: str):
        def body(ctx):
            log.append((name, ctx.now))
            ctx.believe(("did", name), True)
        return body
    for name in names:
        actions.primitive(name)(make(name))
    return actions


MANEUVERS = """
agent pilot period 0.1 s
beliefs:
    B(a, unsafe)
    B(b, safe)
    B(c, safe)
commitments:
    OBL(pilot, pick)
capabilities:
    forall m: B(m, safe) -> CAN(m)
action a()
action b()
action c()
macro pick:
    DO a ELSE DO b ELSE DO c
"""


def test_else_takes_the_first_capable_alternative_in_written_order():
    log: list = []
    system = build_system(MANEUVERS, {"pilot": recorder("pilot", ["a", "b", "c"], log)})
    system.step()
    assert [name for name, _ in log] == ["b"]
    system.agents["pilot"].interp.believe("a", "safe", "self")
    system.step()
    assert [name for name, _ in log] == ["b", "a"]


CHOICE = MANEUVERS.replace("DO a ELSE DO b ELSE DO c", "DO a OR b OR c")


def test_or_is_the_first_capable_under_the_default_policy():
    log: list = []
    system = build_system(CHOICE, {"pilot": recorder("pilot", ["a", "b", "c"], log)})
    for _ in range(6):
        system.step()
    assert {name for name, _ in log} == {"b"}


def _random_choices(seed: int) -> list[str]:
    log: list = []
    system = build_system(CHOICE, {"pilot": recorder("pilot", ["a", "b", "c"], log)}, seed=seed,
                          choice="random")
    for _ in range(30):
        system.step()
    return [name for name, _ in log]


def test_or_random_policy_is_seeded_and_only_picks_capable_alternatives():
    first, again, other = _random_choices(1), _random_choices(1), _random_choices(2)
    assert first == again
    assert set(first) == {"b", "c"}            # never the unsafe "a"
    assert first != other


REQUESTS = """
agent server period 0.1 s
beliefs:
    B(ready, true)
capabilities:
    B(ready, true) -> CAN(work)
    CAN(report)
    CAN(note.down)
rules:
    OBL(world, REQUEST, work, world, work)
    COMMIT(REQUEST(world, report), true, (world, report))
    COMMIT(INFORM(world, level, ?v), ?v < 2, (server, note.down))
action work()
action report()
action note.down()
"""


def server_actions(log: list) -> Actions:
    actions = recorder("server", ["report", "note.down"], log)

    @actions.primitive("work")
    def work(ctx):
        yield delay(0.25)                       # a long job: spans ticks
        log.append(("work", ctx.now))
    return actions


def test_inform_updates_beliefs_with_the_sender_as_source():
    system = build_system(REQUESTS, {"server": server_actions([])})
    system.external("world").post_inform("server", "altitude", 3.5)
    expect_belief(system, "server", "altitude", 3.5, within=2)
    record = system.agents["server"].mind.beliefs.get("altitude")
    assert record.source == "world" and record.value == 3.5


def test_request_fires_the_matching_rule_and_the_action_runs():
    log: list = []
    system = build_system(REQUESTS, {"server": server_actions(log)})
    system.external("world").post("server", "REQUEST", "report")
    expect_commitment(system, "server", "report", "world", status="done", within=3)
    assert [n for n, _ in log] == ["report"]
    events = [e["kind"] for e in system.kernel.trace if e.get("agent") == "server"]
    assert "commit" in events and "action" in events and "done" in events


def test_request_for_an_action_not_capable_is_refused():
    system = build_system(REQUESTS, {"server": server_actions([])})
    system.agents["server"].interp.believe("ready", False, "self")
    system.external("world").post("server", "REQUEST", "work")
    expect_commitment(system, "server", "work", status="refused", within=3)
    assert not system.agents["server"].mind.committed("work")
    assert system.kernel.trace.of_kind("refuse")[0]["why"] == "not capable"


def test_unrequest_drops_the_commitment_and_stops_the_sequence():
    system = build_system(REQUESTS.replace("OBL(world, REQUEST, work, world, work)",
                                           "OBL(world, REQUEST, twice, world, twice)") + """
macro twice:
    DO work THEN DO work
""", {"server": server_actions(log := [])})
    world = system.external("world")
    world.post("server", "REQUEST", "twice")
    expect_commitment(system, "server", "twice", status="active", within=3)
    world.post("server", "UNREQUEST", "twice")
    expect_commitment(system, "server", "twice", status="dropped", within=3)
    for _ in range(8):
        system.step()
    assert len(log) == 1                       # the second work never started
    ended = list(system.agents["server"].mind.commitments.ended)
    assert ended[-1].why == "unrequested by world"


def test_refrain_makes_an_action_not_capable_until_unrequested():
    system = build_system(REQUESTS, {"server": server_actions([])})
    world = system.external("world")
    world.post("server", "REFRAIN", "report")
    system.step()
    system.step()
    server = system.agents["server"]
    assert not server.interp.capable("report")
    world.post("server", "REQUEST", "report")
    expect_commitment(system, "server", "report", status="refused", within=3)
    world.post("server", "UNREQUEST", ("REFRAIN", "report"))
    system.step()
    system.step()
    assert server.interp.capable("report")


def test_inform_rule_with_a_value_pattern_and_a_comparison():
    log: list = []
    system = build_system(REQUESTS, {"server": server_actions(log)})
    system.external("world").post_inform("server", "level", 1.0)
    expect_belief(system, "server", ("did", "note.down"), True, within=3)


CHAIN = """
extern agent mapper
agent pilot period 0.1 s
beliefs:
    B(follow.terrain, safe)
commitments:
    OBL(mapper, maneuver.near.terrain)
capabilities:
    forall maneuver: B(maneuver, safe) -> CAN(maneuver)
action follow.terrain()
action investigate.terrain()
macro maneuver.near.terrain:
    DO follow.terrain ELSE DO investigate.terrain
"""


def test_a_standing_commitment_not_capable_is_suspended_not_dropped():
    # docs/language.md: standing commitments run when capable and stay until an UNREQUEST drops them
    log: list = []
    system = build_system(CHAIN, {"pilot": recorder("pilot", ["follow.terrain", "investigate.terrain"], log)},
                          externals=["sonar"])
    system.step()
    pilot = system.agents["pilot"]
    assert pilot.mind.committed("maneuver.near.terrain", "mapper")
    assert "follow.terrain" in pilot.mind.capabilities
    system.external("sonar").post_inform("pilot", "follow.terrain", "unsafe")
    system.run_until(lambda: pilot.mind.believes("follow.terrain", "unsafe"), max_ticks=3)
    ran = len(log)
    for _ in range(3):
        system.step()
    assert "follow.terrain" not in pilot.mind.capabilities
    assert pilot.mind.committed("maneuver.near.terrain", "mapper")      # still held
    assert len(log) == ran                                               # but not run
    system.external("sonar").post_inform("pilot", "investigate.terrain", "safe")
    system.run_until(lambda: any(n == "investigate.terrain" for n, _ in log), max_ticks=3)
    assert log[-1][0] == "investigate.terrain"


TALK = """
agent asker period 0.1 s
beliefs:
    B(go, true)
capabilities:
    CAN(noop)
rules:
    COMMIT(true, B(go, true), (asker, consult))
action noop()
macro consult:
    DO stop THEN DO REQUEST(answerer, lookup) now timeout 0.15 s
macro stop:
    DO noop
agent answerer period 0.1 s
beliefs:
    B(awake, true)
capabilities:
    B(awake, true) -> CAN(lookup)
rules:
    OBL(asker, REQUEST, lookup, asker, lookup)
action lookup()
"""


def talk_bindings(delay_s: float) -> dict:
    asker = Actions("asker")

    @asker.primitive("noop")
    def noop(ctx):
        ctx.believe("go", False)
    answerer = Actions("answerer")

    @answerer.primitive("lookup", instructions=0)
    def lookup(ctx):
        yield delay(delay_s)
        ctx.believe("looked", True)
    return {"asker": asker, "answerer": answerer}


def test_a_now_type_request_that_times_out_is_believed_as_timeout():
    system = build_system(TALK, talk_bindings(0.3))
    expect_belief(system, "asker", ("timeout", "lookup"), True, within=3)


def test_a_now_type_request_answered_in_time_is_not_a_timeout():
    system = build_system(TALK, talk_bindings(0.0))
    expect_belief(system, "asker", ("timeout", "lookup"), False, within=3)
    assert system.agents["asker"].mind.believes(("done", "lookup"), True)
    assert system.agents["asker"].mind.beliefs.get(("done", "lookup")).source == "answerer"


def test_a_future_type_reply_is_believed_when_it_lands():
    source = TALK.replace("now timeout 0.15 s", "future as answer")
    system = build_system(source, talk_bindings(0.15))
    asker = system.agents["asker"].mind
    system.step()
    system.step()
    assert not asker.believes("answer")
    n = expect_belief(system, "asker", "answer", True, within=4)
    assert n >= 1
    assert asker.beliefs.get("answer").time >= 0.25


def test_sent_messages_are_seen_by_expect_sent():
    system = build_system(TALK, talk_bindings(0.0))
    expect_sent(system, "asker", "REQUEST", "answerer", "lookup", within=2)


def test_expect_helpers_fail_with_the_mind_dump():
    system = build_system(TALK, talk_bindings(0.0))
    with pytest.raises(AssertionError, match="mind of asker"):
        expect_belief(system, "asker", "never", within=2)


def test_deadline_misses_are_counted_when_work_overruns_the_period():
    busy = Actions("pilot")
    for name in ("a", "b", "c"):
        @busy.primitive(name, instructions=2e6)      # 0.2 s of CPU at 10 MIPS, period 0.1 s
        def slow(ctx):
            pass
    from aop.runtime import Kernel, Trace
    from aop.lang import parse_source
    from aop.runtime.system import AgentSpec, System
    kernel = Kernel(trace=Trace())
    kernel.add_processor("t0")
    system = System(kernel, [AgentSpec(parse_source(MANEUVERS).agents[0], busy, processor="t0")])
    system.run(until=1.0)
    pilot = system.agents["pilot"]
    assert pilot.deadline_misses >= 3
    assert system.counters()["pilot"]["deadline_misses"] == pilot.deadline_misses
    assert kernel.trace.of_kind("deadline_miss")
    fast = build_system(MANEUVERS, {"pilot": recorder("pilot", ["a", "b", "c"], [])})
    fast.run(until=1.0)
    assert fast.deadline_misses == 0


def test_mind_inspection_repr_html_and_snapshots():
    system = build_system(MANEUVERS, {"pilot": recorder("pilot", ["a", "b", "c"], [])}, snapshots=True)
    system.step()
    pilot = system.agents["pilot"]
    assert pilot.mind.believes("b", "safe") and not pilot.mind.believes("missing")
    assert "<table>" in pilot.mind._repr_html_() and "B(b, safe)" in repr(pilot)
    snap = system.kernel.trace.of_kind("mind")[0]
    assert snap["agent"] == "pilot" and any(b["fact"] == "b" for b in snap["beliefs"])
    quiet = build_system(MANEUVERS, {"pilot": recorder("pilot", ["a", "b", "c"], [])})
    quiet.step()
    assert not quiet.kernel.trace.of_kind("mind")
