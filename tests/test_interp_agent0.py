"""AGENT0's constructs at run time: timed commitments and time, message conjunctions, IF, questions
(REQUEST of INFORM), BELIEVE / FORGET, REFRAIN; and the soundness of commitments (capability checked
when a commitment runs, failures, drops, standing commitments fulfilled once a tick)."""

from __future__ import annotations

import pytest

from aop.lang import DiagnosticError
from aop.runtime.bindings import Actions
from aop.runtime.channels import delay
from aop.runtime.mental import show_value
from aop.testing import build_system, expect_belief, expect_commitment


def recorder(agent: str, names: list[str], log: list, params: dict | None = None) -> Actions:
    """Bindings that log (name, time, *args); `params` gives the declared parameter names."""
    actions = Actions(agent)

    def make(name: str, names: tuple):
        scope: dict = {"log": log, "name": name}
        params_ = "".join(f", {p}" for p in names)
        values = "".join(f" + ({p},)" for p in names)
        exec(f"def body(ctx{params_}):\n    log.append((name, round(ctx.now, 6)){values})", scope)
        return scope["body"]
    for name in names:
        actions.primitive(name)(make(name, tuple((params or {}).get(name, ()))))
    return actions


def events(system, kind: str, agent: str | None = None) -> list[dict]:
    return [e for e in system.kernel.trace.of_kind(kind) if agent is None or e["agent"] == agent]


# ------------------------------------------------------------------------- timed commitments

TIMED = """
agent clerk period 1 s
beliefs:
    B(open, true)
capabilities:
    B(open, true) -> CAN(ring)
    CAN(chat)
rules:
    COMMIT(REQUEST(world, ring), true, (world, ring at now + 5 s))
    COMMIT(REQUEST(world, chat), true, (world, chat))
action ring()
action chat()
"""


def clerk(log):
    return {"clerk": recorder("clerk", ["ring", "chat"], log)}


def test_a_timed_commitment_waits_pending_and_runs_at_its_due_tick():
    log: list = []
    system = build_system(TIMED, clerk(log))
    system.external("world").post("clerk", "REQUEST", "ring")
    system.run(until=2.5)                        # taken at the tick of 1 s: due at 6 s
    mind = system.agents["clerk"].mind
    (pending,) = mind.pending()
    assert pending.timed and pending.due == pytest.approx(6.0) and pending.status == "pending"
    (made,) = events(system, "commit", "clerk")
    assert made["due"] == pytest.approx(6.0) and made["action"] == "ring"
    system.run(until=5.9)
    assert log == []
    system.run(until=7.0)
    assert log == [("ring", 6.0)]
    (done,) = events(system, "done", "clerk")
    assert done["id"] == made["id"] and done["due"] == pytest.approx(6.0)


def test_waiting_for_a_due_time_does_not_block_other_commitments():
    log: list = []
    system = build_system(TIMED, clerk(log))
    world = system.external("world")
    world.post("clerk", "REQUEST", "ring")
    system.run(until=2.5)
    world.post("clerk", "REQUEST", "chat")
    system.run(until=7.0)
    assert [name for name, *_ in log] == ["chat", "ring"]
    assert log[0][1] == 3.0 and log[1][1] == 6.0


def test_a_sleeping_agent_wakes_at_the_due_tick():
    # nothing else happens: the clerk sleeps (no tick events) and still rings at 6 s
    log: list = []
    system = build_system(TIMED, clerk(log))
    system.external("world").post("clerk", "REQUEST", "ring")
    system.run(until=100.0)
    assert log == [("ring", 6.0)]
    assert len(events(system, "tick", "clerk")) < 10


def test_a_timed_commitment_is_dropped_when_a_belief_makes_it_incapable():
    log: list = []
    system = build_system(TIMED, clerk(log))
    world = system.external("world")
    world.post("clerk", "REQUEST", "ring")
    system.run(until=2.5)
    world.post_inform("clerk", "open", False)
    system.run(until=10.0)
    assert log == []
    (drop,) = events(system, "drop", "clerk")
    assert drop["why"] == "no longer capable" and drop["due"] == pytest.approx(6.0)
    assert drop["t"] == pytest.approx(3.0, abs=1e-3)


def test_an_unrequest_withdraws_a_timed_commitment_before_it_is_due():
    log: list = []
    system = build_system(TIMED, clerk(log))
    world = system.external("world")
    world.post("clerk", "REQUEST", "ring")
    system.run(until=2.5)
    world.post("clerk", "UNREQUEST", "ring")
    system.run(until=10.0)
    assert log == []
    (drop,) = events(system, "drop", "clerk")
    assert drop["why"] == "unrequested by world"
    assert system.agents["clerk"].interp.next_due == float("inf")


NOW_CAPABLE = """
agent clerk period 1 s
capabilities:
    now < 6 s -> CAN(ring)
rules:
    COMMIT(REQUEST(world, ring), true, (world, ring at now + 5 s))
action ring()
"""


def test_a_timed_commitment_is_checked_for_capability_at_its_time_and_refused_if_incapable():
    log: list = []
    system = build_system(NOW_CAPABLE, {"clerk": recorder("clerk", ["ring"], log)})
    system.external("world").post("clerk", "REQUEST", "ring")
    system.run(until=10.0)
    assert log == []
    (refused,) = events(system, "refuse", "clerk")
    assert refused["why"] == "not capable when due" and refused["t"] == pytest.approx(6.0, abs=1e-3)


INITIAL_TIMED = """
agent early period 1 min
beliefs:
    B(meeting, 9:30)
commitments:
    OBL(early, ring at 8:00)
    OBL(early, chat at meeting - 15 min)
capabilities:
    CAN(ring)
    CAN(chat)
action ring()
action chat()
"""


def test_initial_commitments_with_clock_times_and_belief_arithmetic_run_once_at_their_time():
    log: list = []
    system = build_system(INITIAL_TIMED, {"early": recorder("early", ["ring", "chat"], log)})
    system.run(until=12 * 3600.0)
    assert log == [("ring", 8 * 3600.0), ("chat", 9 * 3600.0 + 15 * 60.0)]
    assert all(not e["standing"] and "due" in e for e in events(system, "commit", "early"))


TIMES = """
agent watch period 1 s
beliefs:
    B(100, price(gold), 5)
capabilities:
    CAN(note)
rules:
    COMMIT(true, B(price(gold), ?p) since ?t and now - ?t >= 3 s and not B(noted), (watch, note))
action note()
"""


def test_beliefs_about_a_time_and_beliefs_since_a_time_are_different_and_queryable():
    log: list = []
    actions = Actions("watch")

    @actions.primitive("note")
    def note(ctx):
        log.append(ctx.now)
        ctx.believe("noted", True)
    system = build_system(TIMES, {"watch": actions})
    world = system.external("world")
    system.run(until=1.5)
    world.post_inform("watch", ("price", "gold"), 6)
    system.run(until=10.0)
    mind = system.agents["watch"].mind
    since = mind.believed_since(("price", "gold"))
    assert since == pytest.approx(2.0, abs=1e-3)           # believed since the tick it came
    assert log and log[0] == pytest.approx(5.0, abs=1e-3)  # noted 3 s after, by `since` and `now`
    assert mind.belief_about(("price", "gold"), 100) == 5  # the belief about time 100 is kept
    assert mind.belief(("price", "gold")) == 6


ABOUT = """
agent timer period 1 s
beliefs:
    B(10, opens(shop), true)
    B(opens(bank), true)
capabilities:
    CAN(note(?x, ?t))
rules:
    COMMIT(true, B(?t, opens(?x), true) and not B(noted(?x)), (timer, note(?x, ?t)))
action note(x, t)
macro never:
    DO note(a, 1)
"""


def test_a_pattern_about_a_time_matches_only_beliefs_about_a_time():
    log: list = []
    actions = Actions("timer")

    @actions.primitive("note")
    def note(ctx, x, t):
        log.append((x, t))
        ctx.believe(("noted", x), True)
    system = build_system(ABOUT, {"timer": actions})
    system.run(until=3.0)
    assert log == [("shop", 10.0)]


# ------------------------------------------------------------------------ the missing constructs

CONJ = """
agent desk period 1 s
capabilities:
    CAN(serve(?c, ?item))
rules:
    COMMIT(REQUEST(?c, order(?item)) and INFORM(?c, paid(?item)), true, (?c, serve(?c, ?item)))
action serve(c, item)
"""


def test_a_conjunction_of_message_conditions_needs_both_messages_in_one_tick():
    log: list = []
    system = build_system(CONJ, {"desk": recorder("desk", ["serve"], log, {"serve": ("c", "item")})}, externals=["ann", "ben"])
    ann, ben = system.external("ann"), system.external("ben")
    ann.post("desk", "REQUEST", ("order", "tea"))
    system.run(until=1.5)
    assert log == []                                       # one message alone: nothing
    ben.post("desk", "REQUEST", ("order", "cake"))
    ann.post_inform("desk", ("paid", "cake"), True)        # the bindings must agree: ann != ben
    system.run(until=2.5)
    assert log == []
    ann.post("desk", "REQUEST", ("order", "tea"))
    ann.post_inform("desk", ("paid", "tea"), True)
    system.run(until=3.5)
    assert log == [("serve", 3.0, "ann", "tea")]


IFS = """
agent cook period 1 s
beliefs:
    B(eggs, 2)
capabilities:
    CAN(fry(?n))
    CAN(shop)
commitments:
    OBL(cook, breakfast at 1 s)
action fry(n: number)
action shop()
macro breakfast:
    IF B(eggs, ?n) and ?n > 0 DO fry(?n)
    THEN IF B(eggs, ?n) and ?n > 5 DO fry(?n)
    THEN BELIEVE(eggs, 0)
    THEN IF B(eggs, 0) DO shop
    THEN FORGET(eggs)
"""


def test_if_runs_its_action_with_the_conditions_bindings_or_does_nothing_and_goes_on():
    log: list = []
    system = build_system(IFS, {"cook": recorder("cook", ["fry", "shop"], log, {"fry": ("n",)})})
    system.run(until=3.0)
    assert log == [("fry", 1.0, 2.0), ("shop", 1.0)]       # the false IF skipped, the sequence went on
    mind = system.agents["cook"].mind
    assert "eggs" not in mind.beliefs                      # FORGET at once
    assert [e["kind"] for e in events(system, "done", "cook")] == ["done"]
    beliefs = [(e["fact"], e["value"], e["source"]) for e in events(system, "belief", "cook")]
    assert ("eggs", 0, "self") in beliefs and events(system, "forget", "cook")


QUESTION = """
agent asker period 1 s
commitments:
    OBL(asker, ask at 1 s)
macro ask:
    DO REQUEST(oracle, INFORM(asker, weather(today))) now timeout 2 s
agent oracle period 1 s
beliefs:
    B(weather(today), sunny)
rules:
    COMMIT(REQUEST(?c, INFORM(?c, weather(?d))), B(weather(?d), ?w), (?c, INFORM(?c, weather(?d))))
"""


def test_a_request_of_an_inform_is_a_question_answered_by_the_informing_agents_rule():
    system = build_system(QUESTION)
    expect_belief(system, "asker", ("weather", "today"), "sunny", within=4)
    asker = system.agents["asker"].mind
    assert asker.beliefs.get(("weather", "today")).source == "oracle"
    assert asker.belief(("timeout", "INFORM")) is False
    (done,) = events(system, "done", "oracle")
    assert done["action"] == ["INFORM", "asker", ["weather", "today"]]


REFRAINS = """
agent shop period 1 s
beliefs:
    B(open, true)
capabilities:
    CAN(sell)
    CAN(close.up)
rules:
    COMMIT(REQUEST(?c, sell), true, (?c, sell at now + 3 s))
    COMMIT(INFORM(boss, strike), true, (boss, REFRAIN(sell)))
    COMMIT(REQUEST(boss, close), true, (boss, close.up))
action sell()
action close.up()
macro never.used:
    DO REFRAIN(close.up)
"""


def test_refrain_at_run_time_refuses_new_commitments_and_drops_pending_ones_until_unrequested():
    log: list = []
    system = build_system(REFRAINS, {"shop": recorder("shop", ["sell", "close.up"], log)},
                          externals=["ann", "boss"])
    ann, boss = system.external("ann"), system.external("boss")
    ann.post("shop", "REQUEST", "sell")
    system.run(until=1.5)
    boss.post_inform("shop", "strike", True)               # a rule commits the shop to REFRAIN(sell)
    system.run(until=2.5)
    shop = system.agents["shop"]
    (drop,) = events(system, "drop", "shop")
    assert drop["action"] == "sell" and drop["why"] == "no longer capable"
    assert not shop.mind.capable_of("sell")
    ann.post("shop", "REQUEST", "sell")
    system.run(until=3.5)
    assert events(system, "refuse", "shop")[-1]["action"] == "sell"
    boss.post("shop", "UNREQUEST", ("REFRAIN", "sell"))
    system.run(until=4.5)
    assert shop.mind.capable_of("sell")
    ann.post("shop", "REQUEST", "sell")
    system.run(until=10.0)
    assert [n for n, *_ in log] == ["sell"]


# ------------------------------------------------------------------------------ sound semantics

STOCK = """
agent shop period 1 s
beliefs:
    B(stock, 1)
capabilities:
    stock > 0 -> CAN(sell)
rules:
    COMMIT(REQUEST(?c, sell), true, (?c, sell))
action sell()
"""


def stock_actions() -> Actions:
    actions = Actions("shop")

    @actions.primitive("sell")
    def sell(ctx):
        ctx.believe("stock", ctx.belief("stock") - 1)
    return actions


@pytest.mark.parametrize("slow", [False, True])
def test_capability_is_rechecked_when_a_commitment_runs(slow):
    # two REQUESTs in one tick with stock 1: both are committed (each capable when made), one is
    # done, the other refused when its turn comes; the stock never goes below 0. `slow`: the
    # action takes time, so both run in the actions process rather than the control module.
    actions = stock_actions()
    if slow:
        actions = Actions("shop")

        @actions.primitive("sell")
        def sell(ctx):
            yield delay(0.2)
            ctx.believe("stock", ctx.belief("stock") - 1)
    system = build_system(STOCK, {"shop": actions}, externals=["ann", "ben"])
    system.external("ann").post("shop", "REQUEST", "sell")
    system.external("ben").post("shop", "REQUEST", "sell")
    system.run(until=5.0)
    assert len(events(system, "commit", "shop")) == 2
    assert len(events(system, "done", "shop")) == 1
    (refused,) = events(system, "refuse", "shop")
    assert refused["why"] == "not capable when due"
    assert system.agents["shop"].mind.belief("stock") == 0
    assert min(e["value"] for e in events(system, "belief", "shop") if e["fact"] == "stock") == 0


SEQ = """
agent worker period 1 s
capabilities:
    CAN(first)
    B(tools) -> CAN(second)
rules:
    COMMIT(REQUEST(?c, job), true, (?c, job))
action first()
action second()
macro job:
    DO first THEN DO second
agent boss period 1 s
commitments:
    OBL(boss, ask at 1 s)
macro ask:
    DO REQUEST(worker, job) future as answer
"""


def test_a_sequence_that_stops_at_a_step_it_cannot_do_fails_and_the_asker_is_told():
    log: list = []
    system = build_system(SEQ, {"worker": recorder("worker", ["first", "second"], log)})
    system.run(until=5.0)
    assert [n for n, *_ in log] == ["first"]
    (failed,) = events(system, "failed", "worker")
    assert failed["action"] == "job" and "step 2 not capable" in failed["why"]
    assert not events(system, "done", "worker")
    boss = system.agents["boss"].mind
    assert boss.believes(("failed", "job"))
    assert not boss.believes(("done", "job"))
    assert boss.belief("answer") == failed["why"]


GREET = """
agent host period 1 s
capabilities:
    CAN(greet(?who))
action greet(who)
macro unused:
    DO greet(x)
"""


def test_mind_capable_of_agrees_with_the_interpreter_for_a_rule_with_a_variable():
    system = build_system(GREET, {"host": recorder("host", ["greet"], [], {"greet": ("who",)})})
    system.step()
    host = system.agents["host"]
    assert host.interp.capable(("greet", "bob"))
    assert host.mind.capable_of(("greet", "bob"))
    assert not host.mind.capable_of(("wave", "bob"))
    assert host.mind.capabilities == [("greet", "?who")]   # the unbound variable as "?who"
    assert show_value(host.mind.capabilities[0]) == "greet(?who)"


def test_build_system_runs_the_checker_like_load_programs():
    with pytest.raises(DiagnosticError) as exc:
        build_system(GREET.replace("DO greet(x)", "DO gret(x)"))
    assert "did you mean 'greet'" in str(exc.value)


STANDING = """
agent pilot period 1 s
commitments:
    OBL(pilot, steer)
capabilities:
    CAN(steer)
    CAN(look)
rules:
    COMMIT(INFORM(world, data), true, (pilot, look&steer))
action steer()
action look()
macro look&steer:
    DO look THEN DO steer
"""


def test_commitments_made_run_first_and_a_standing_one_fulfilled_in_the_tick_is_not_run_again():
    log: list = []
    system = build_system(STANDING, {"pilot": recorder("pilot", ["steer", "look"], log)})
    system.run(until=0.5)
    assert [n for n, *_ in log] == ["steer"]               # tick 0: the standing commitment
    system.external("world").post_inform("pilot", "data", True)
    system.run(until=1.5)
    assert [n for n, *_ in log] == ["steer", "look", "steer"]   # tick 1: look&steer, once
    system.run(until=2.5)
    assert [n for n, *_ in log] == ["steer", "look", "steer", "steer"]   # tick 2: standing again


def test_a_due_time_not_later_than_now_is_now():
    log: list = []
    system = build_system(TIMED.replace("ring at now + 5 s", "ring at now - 1 min"), clerk(log))
    system.external("world").post("clerk", "REQUEST", "ring")
    system.run(until=1.5)
    assert log == [("ring", 1.0)]
    (made,) = events(system, "commit", "clerk")
    assert "due" not in made


WAIT = """
agent asker period 1 s
commitments:
    OBL(asker, ask at 1 s)
macro ask:
    DO REQUEST(sleeper, nap) now timeout 0.5 s THEN DO INFORM(sleeper, woke)
agent sleeper period 1 s
capabilities:
    CAN(nap)
rules:
    COMMIT(REQUEST(?c, nap), true, (?c, nap))
action nap()
"""


def test_a_now_type_timeout_is_an_event_not_a_failure():
    sleeper = Actions("sleeper")

    @sleeper.primitive("nap", instructions=0)
    def nap(ctx):
        yield delay(2.0)
    system = build_system(WAIT, {"sleeper": sleeper})
    system.run(until=4.0)
    asker = system.agents["asker"].mind
    assert asker.believes(("timeout", "nap"))
    (done,) = events(system, "done", "asker")              # the sequence went on after the timeout
    assert done["action"] == "ask" and not events(system, "failed", "asker")
    assert system.agents["sleeper"].mind.believes("woke")


def test_commitments_are_a_set():
    log: list = []
    system = build_system(TIMED, clerk(log))
    world = system.external("world")
    world.post("clerk", "REQUEST", "ring")
    world.post("clerk", "REQUEST", "ring")
    system.run(until=10.0)
    assert len(events(system, "commit", "clerk")) == 1 and log == [("ring", 6.0)]


STANDING_FAIL = """
agent loop period 1 s
commitments:
    OBL(loop, both)
capabilities:
    CAN(first)
    B(ready) -> CAN(second)
action first()
action second()
macro both:
    DO first THEN DO second
"""


def test_a_standing_commitment_that_stops_at_a_step_is_traced_failed_and_stays_held():
    log: list = []
    system = build_system(STANDING_FAIL, {"loop": recorder("loop", ["first", "second"], log)})
    system.run(until=1.5)
    failed = events(system, "failed", "loop")
    assert len(failed) == 2 and all(e["standing"] and e["action"] == "both" for e in failed)
    assert system.agents["loop"].mind.committed("both")
    assert [n for n, *_ in log] == ["first", "first"]


CONJ_ASK = CONJ + """
agent ann period 1 s
commitments:
    OBL(ann, ask at 1 s)
macro ask:
    DO REQUEST(desk, order(soup)) future as answer
"""


def test_a_now_or_future_request_no_rule_takes_is_refused_even_with_conjunction_rules():
    system = build_system(CONJ_ASK, {"desk": recorder("desk", ["serve"], [], {"serve": ("c", "item")})})
    system.run(until=4.0)
    ann = system.agents["ann"].mind
    assert ann.believes(("refused", ("order", "soup")))
    assert ann.belief("answer") == "no rule"


def test_a_due_time_that_cannot_be_evaluated_refuses_the_commitment():
    log: list = []
    system = build_system(TIMED.replace("ring at now + 5 s", "ring at opening + 5 s"), clerk(log))
    system.external("world").post("clerk", "REQUEST", "ring")
    system.run(until=10.0)
    assert log == [] and not events(system, "commit", "clerk")
    (refused,) = events(system, "refuse", "clerk")
    assert refused["why"] == "due time unknown: opening"


REFRAIN_MACRO = """
agent worker period 1 s
capabilities:
    CAN(strike)
    CAN(work)
rules:
    COMMIT(REQUEST(?c, stop), true, (?c, stop))
    COMMIT(REQUEST(?c, work), true, (?c, work))
action strike()
action work()
macro stop:
    DO strike THEN DO REFRAIN(work)
"""


def test_refrain_in_a_macro_is_held_to_the_agent_the_commitment_is_to():
    log: list = []
    system = build_system(REFRAIN_MACRO, {"worker": recorder("worker", ["strike", "work"], log)},
                          externals=["boss", "ann"])
    system.external("boss").post("worker", "REQUEST", "stop")
    system.run(until=1.5)
    (held,) = [c for c in system.agents["worker"].mind.commitments.held if c.kind == "refrain"]
    assert held.to == "boss" and held.action == "work"
    system.external("ann").post("worker", "REQUEST", "work")
    system.run(until=2.5)
    assert events(system, "refuse", "worker")[-1]["action"] == "work"
    assert [n for n, *_ in log] == ["strike"]


def test_believe_with_a_time_makes_a_belief_about_that_time():
    source = """
agent diary period 1 s
commitments:
    OBL(diary, write at 2 s)
macro write:
    DO BELIEVE(10:00, meeting(ann), room1) THEN DO BELIEVE(11:00, meeting(ann), room2)
"""
    system = build_system(source)
    system.run(until=3.0)
    mind = system.agents["diary"].mind
    assert mind.belief_about(("meeting", "ann"), 10 * 3600.0) == "room1"
    assert mind.belief_about(("meeting", "ann"), 11 * 3600.0) == "room2"
    assert mind.believed_since(("meeting", "ann")) == pytest.approx(2.0, abs=1e-3)
    assert mind.beliefs.get(("meeting", "ann")).source == "self"
