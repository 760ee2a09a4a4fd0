"""Belief rules (derived beliefs): their tree, the checker's located errors, and the runtime:
re-derived whenever a belief they read changes, first rule in written order, forgotten when none
holds, several facts true at once, `now` re-read every tick, refused from Python."""

from __future__ import annotations

from pathlib import Path

import pytest

from aop.lang import ast, check_files, parse_source
from aop.runtime.bindings import Actions
from aop.runtime.errors import RuntimeModelError
from aop.testing.agents import build_system


def check(tmp_path: Path, text: str):
    path = tmp_path / "d.aop"
    path.write_text(text, encoding="utf-8")
    return [d for d in check_files([path])[1] if d.severity == "error"]


HEAD = "agent a period 1 s\nbeliefs:\n    B(x, 3)\n"


def test_a_belief_rule_is_a_condition_and_a_belief():
    agent = parse_source(HEAD + "derived:\n    B(x, ?v) and ?v > 2 → B(big, ?v * 2)\n", "t.aop").agents[0]
    (rule,) = agent.derived
    assert isinstance(rule.condition, ast.And) and rule.belief.fact == ast.Symbol("big", None)
    assert isinstance(rule.belief.value, ast.BinOp) and rule.span.line == 5


def test_rules_that_can_give_one_fact_two_values_at_once_are_an_error(tmp_path):
    errs = check(tmp_path, HEAD + "derived:\n    B(x, 3) -> B(size, small)\n    x > 2 -> B(size, large)\n")
    assert len(errs) == 1 and errs[0].span.line == 6 and "different values for 'size'" in errs[0].message


@pytest.mark.parametrize("first, second", [
    ("x > 2", "x <= 2"), ("B(x, 3)", "B(x, 4)"), ("B(y)", "not B(y)"), ("B(y) and x < 1", "x >= 1")])
def test_exclusive_conditions_may_give_different_values(tmp_path, first, second):
    assert check(tmp_path, HEAD + f"derived:\n    {first} -> B(size, small)\n    {second} -> B(size, large)\n") == []


def test_a_cycle_an_unbound_variable_and_a_believe_of_a_derived_fact_are_errors(tmp_path):
    errs = check(tmp_path, HEAD + "derived:\n    B(q) -> B(p)\n    B(p) -> B(q)\n    B(x) -> B(r, ?w)\n"
                 "capabilities:\n    CAN(m)\ncommitments:\n    OBL(a, m)\n"
                 "macro m:\n    DO BELIEVE(p)\n")
    messages = [e.message for e in errs]
    assert any("depends on itself" in m for m in messages)
    assert any("unbound variable ?w" in m for m in messages)
    assert any("BELIEVE cannot change it" in m for m in messages)


SYSTEM = """
extern agent world
agent a period 1 s
beliefs:
    B(level, 1)
derived:
    level > 5 → B(alarm, high)
    level <= 5 and level > 2 → B(alarm, low)
    B(alarm) → B(watch)
    level > 0 → B(positive)
    now >= 3 s → B(late)
rules:
    OBL(world, INFORM, level, a, noop)
capabilities:
    CAN(noop)
    CAN(poke)
action noop()
action poke()
"""


def make(tmp_bindings=None):
    actions = Actions("a")

    @actions.primitive("noop")
    def noop(ctx):
        return True

    @actions.primitive("poke")
    def poke(ctx):
        ctx.believe("alarm", "high")
    return build_system(SYSTEM, {"a": actions}, externals=("world",))


def test_derived_beliefs_follow_the_beliefs_they_read():
    system = make()
    mind = system.agents["a"].mind
    system.step()
    assert mind.believes("positive", True) and not mind.believes("alarm")
    assert mind.beliefs.get("positive").source == "derived"
    for level, alarm in ((3.0, "low"), (9.0, "high"), (1.0, None)):
        system.external("world").post_inform("a", "level", level)
        system.run_until(lambda: mind.believes("level", level), max_ticks=5)
        system.step()
        assert mind.beliefs.value("alarm") == alarm
        assert mind.believes("watch") == (alarm is not None)      # a rule reading a derived belief


def test_a_rule_reading_now_is_re_derived_every_tick():
    system = make()
    mind = system.agents["a"].mind
    system.run_until(lambda: mind.believes("late"), max_ticks=10)
    assert system.kernel.now >= 3.0


def test_a_primitive_cannot_believe_a_derived_fact():
    system = make()
    interp = system.agents["a"].interp if hasattr(system.agents["a"], "interp") else None
    from aop.runtime.bindings import ActionContext
    agent = system.agents["a"]
    ctx = ActionContext.__new__(ActionContext)
    ctx._interp = getattr(agent, "interp", None) or getattr(agent, "_interp", None) or interp
    ctx.agent = "a"
    with pytest.raises(RuntimeModelError, match="derived belief"):
        ctx.believe("alarm", "high")
