"""The bundled agents are the paper's section-5 programs, and they (and the examples) check clean."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from aop.lang import ast, check_files, parse_source

REPO = Path(__file__).resolve().parent.parent
AGENT_DIR = resources.files("aop.agents")


def load(name: str) -> ast.Agent:
    path = AGENT_DIR.joinpath(f"{name}.aop")
    [agent] = parse_source(path.read_text(encoding="utf-8"), str(path)).agents
    return agent


def call(name: str) -> ast.Call:
    return ast.Call(name, (), None)


def obl(agent: str, action) -> ast.Commitment:
    return ast.Commitment(ast.Symbol(agent, None), action, None)


def paper_rule(sender, kind, content, beneficiary, action) -> ast.CommitRule:
    content = call(content) if kind != "INFORM" else ast.Symbol(content, None)
    return ast.CommitRule((ast.MessageCondition(kind, ast.Symbol(sender, None), content, None, None),),
                          None, (obl(beneficiary, call(action)),), "paper", None)


def test_bundled_agents_check_clean_together_and_alone():
    paths = [str(AGENT_DIR.joinpath(f"{n}.aop")) for n in ("pilot", "mapper", "sonar")]
    assert check_files(paths)[1] == []
    for path in paths:
        assert check_files([path])[1] == []


def test_examples_check_clean():
    paths = sorted((REPO / "examples").rglob("*.aop"))
    assert paths
    assert check_files(paths)[1] == []


def test_pilot_commitments_capability_and_rule_are_the_papers():
    pilot = load("pilot")
    # the paper's two, in order, after the safety layer's sonar check (docs/faults.md)
    assert pilot.commitments == (obl("pilot", call("check.sonar")), obl("pilot", call("keep.maneuvering")),
                                 obl("mapper", call("maneuver.near.terrain")))
    assert pilot.capabilities[0] == ast.CapabilityRule(
        ("maneuver",), ast.Belief(ast.Var("maneuver", None), ast.Symbol("safe", None), None, None),
        ast.Var("maneuver", None), None)
    assert pilot.rules[0] == paper_rule("sonar", "INFORM", "data", "pilot", "check.data&go")
    assert pilot.period.value == pytest.approx(0.4)


# The macros exactly as section 5 of the paper prints them, spaces after the dots included.
PAPER_MACROS = """
agent pilot period 0.4 s
macro keep. maneuvering :
DO emerge OR (cruise. at. constant. depth OR maneuver. near. terrain)
macro maneuver. near. terrain :
DO follow. terrain
ELSE
DO careful. terrain. following ELSE DO investigate. terrain
ELSE
DO collision. avoidance. near. terrain
"""


def test_pilot_macros_are_the_paper_text_verbatim():
    paper = parse_source(PAPER_MACROS, "paper.aop").agents[0]
    pilot = load("pilot")
    for macro in paper.macros:
        assert pilot.macro(macro.name) == macro
    chain = pilot.macro("maneuver.near.terrain").body
    assert [a.name for a in chain.alternatives] == [
        "follow.terrain", "careful.terrain.following", "investigate.terrain",
        "collision.avoidance.near.terrain"]


def test_check_data_and_go_updates_beliefs_then_maneuvers():
    body = load("pilot").macro("check.data&go").body
    assert body == ast.Seq((call("assess.maneuvers"), call("keep.maneuvering")), None)


def test_mapper_rules_are_the_papers():
    mapper = load("mapper")
    assert mapper.rules == (
        paper_rule("sonar", "INFORM", "data", "mapper", "represent&update"),
        paper_rule("pilot", "REQUEST", "check.reference.coordinates", "pilot",
                   "search.free.spaces&inform"))


def test_sonar_informs_pilot_and_mapper_of_the_range_data():
    sonar = load("sonar")
    [standing] = sonar.commitments
    body = sonar.macro(standing.action.name).body
    sends = [s for s in body.steps if isinstance(s, ast.Send)]
    assert [(s.kind, s.to.name, s.content.name) for s in sends] == [
        ("INFORM", "pilot", "data"), ("INFORM", "mapper", "data")]


def test_pilot_consults_the_mapper_with_a_bounded_wait():
    body = load("pilot").macro("consult.mapper").body
    request = next(s for s in body.steps if isinstance(s, ast.Send))
    assert (request.kind, request.mode, request.timeout.value) == ("REQUEST", "now", 0.2)
    assert request.content == call("check.reference.coordinates")
