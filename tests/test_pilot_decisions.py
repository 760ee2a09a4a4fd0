"""The pilot's decisions are in pilot.aop: no Python sets a maneuver-safety belief, no Python outside
the reference pilot and the automaton's tests steps the Fig. 7 table, pilot.py imports no decision
code, the derived beliefs cannot be set from Python, and the new maneuvers are reachable."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from aop.agents.pilot import DEFAULT_STALE_S, MANEUVERS
from aop.lang import load_programs
from aop.runtime.errors import RuntimeModelError
from aop.scenario import load
from aop.scenario.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
AGENTS = sorted((ROOT / "agents").glob("*.py"))


def test_no_python_sets_a_maneuver_safety_belief():
    names = "|".join(re.escape(m) for m in MANEUVERS)
    setter = re.compile(rf"believe\(\s*(\"(?:{names})\"|maneuver|safe|m\b)")
    for path in AGENTS:
        text = path.read_text(encoding="utf-8")
        assert not setter.search(text), f"{path.name} believes a maneuver's safety"
        assert not re.search(r"believe\([^)]*[\"'](un)?safe[\"']", text), f"{path.name} believes a value safe"


def test_fig7_step_only_in_the_reference_pilot():
    for path in AGENTS:
        if path.name in ("cooperative.py", "automaton.py", "reference_loop.py"):
            continue
        assert "FIG7" not in path.read_text(encoding="utf-8"), path.name
    pilot = (ROOT / "agents" / "pilot.py").read_text(encoding="utf-8")
    assert not re.search(r"from \.(automaton|cooperative) import|import aop\.agents\.(automaton|cooperative)", pilot)


def test_the_safety_beliefs_are_derived_in_pilot_aop():
    agent = next(a for p in load_programs([ROOT / "agents" / "pilot.aop"]) for a in p.agents)
    derived = {r.belief.fact.name for r in agent.derived if hasattr(r.belief.fact, "name")}
    assert set(MANEUVERS) <= derived
    assert "input" in derived and "threat" in derived


def test_a_primitive_cannot_set_a_derived_belief():
    from aop.runtime.bindings import ActionContext
    scenario = load("tank-test4").with_overrides({"duration_s": 1.0})
    result = run_scenario(scenario)
    interp = result.built.system.agents["pilot"].interp if hasattr(result.built.system, "agents") else None
    if interp is None:
        pytest.skip("no handle on the pilot's interpreter")
    ctx = ActionContext.__new__(ActionContext)
    ctx._interp = interp
    ctx.agent = "pilot"
    with pytest.raises(RuntimeModelError, match="derived belief"):
        ctx.believe("follow.terrain", "safe")


def _maneuvers(result):
    return [e["maneuver"] for e in result.trace.events if e["kind"] == "pilot"]


def test_a_stuck_beam_makes_the_pilot_emerge():
    scenario = load("sim-steep-cooperative").with_overrides({"duration_s": 5.0 + DEFAULT_STALE_S + 3.0})
    result = run_scenario(scenario, keep_trace=True, faults=["sonar:30:stuck@5"])
    events = [e for e in result.trace.events if e["kind"] == "pilot"]
    before = {e["maneuver"] for e in events if e["t"] < 5.0}
    after = [e for e in events if e["t"] > 5.0 + DEFAULT_STALE_S + 0.8]
    assert result.built.pilot.stale_log[0][1] == "beam 30 stuck"
    assert "emerge" not in before
    assert after and {e["maneuver"] for e in after} == {"emerge"}
    assert all("emerge" in e["safe"] for e in after)


def test_no_bottom_within_range_makes_the_pilot_cruise_at_constant_depth():
    scenario = load("sim-steep-cooperative").with_overrides({"duration_s": 8.0})
    faults = [f"sonar:{b}:miss:1" for b in (0, 30, 60)]
    result = run_scenario(scenario, keep_trace=True, faults=faults)
    maneuvers = _maneuvers(result)
    assert maneuvers and set(maneuvers) == {"cruise.at.constant.depth"}
    commands = {e["command"] for e in result.trace.events if e["kind"] == "pilot"}
    assert len(commands) == 1                                  # a level, constant command


def test_a_silent_downward_beam_under_a_bed_the_forward_beam_sees_makes_the_pilot_emerge():
    """The tank's configurations 1 and 3 have no intermediate beam: with the downward echo missed
    from the start (the reading still valid), only the forward beam's echo below the carriage
    (nearer than the downward beam reaches) says the bed is within range, so a silence longer than
    stale_s is the beam's: emerge, not cruise (which flew the carriage into the hill). Without that
    evidence (the cruise test above) it cruises: so it does between the hills, and again once it has
    backed away from them, where the forward beam passes over the hills and no beam sees the bed."""
    from aop.agents.pilot import DEFAULT_STALE_S

    scenario = load("tank-test1").with_overrides({"duration_s": 30.0})
    result = run_scenario(scenario, keep_trace=True, faults=["sonar:0:miss:1"])
    events = [e for e in result.trace.events if e["kind"] == "pilot"]
    t_stale, why = result.built.pilot.stale_log[0]
    assert why == "beam 0 missing echoes" and t_stale > DEFAULT_STALE_S      # silent that long
    # it emerges as soon as the forward beam puts the bed within range again, not cruising on
    in_range = [e["t"] for e in result.trace.events if e["kind"] == "belief" and e.get("agent") == "pilot"
                and e.get("fact") == "bottom.in.range" and e["value"] is True and e["t"] > DEFAULT_STALE_S]
    assert in_range and t_stale - in_range[0] < 0.9
    assert {e["maneuver"] for e in events if t_stale < e["t"] < t_stale + 2.0} == {"emerge"}
    depth = {round(e["t"], 1): e["z"] for e in result.trace.events if e["kind"] == "sample"}
    cruising = [e["t"] for e in events if e["maneuver"] == "cruise.at.constant.depth" and e["t"] > t_stale]
    start = depth[round(t_stale, 1)]     # it backed away from the hills before it cruised again
    assert cruising and all(depth[round(t, 1)] < start - 2.0 for t in cruising if round(t, 1) in depth)
    assert not result.summary["collided"]


def test_docs_quote_the_rules_of_pilot_aop_that_make_each_transition():
    """Every row of docs/guidance.md's side-by-side table quotes pilot.aop: each backquoted
    fragment occurs in the program (its continuation lines joined), and no row cites a line number,
    which would rot with the next edit (so the table cannot drift from the program)."""
    program = " ".join((ROOT / "agents" / "pilot.aop").read_text(encoding="utf-8").split())
    doc = (ROOT / "docs" / "guidance.md").read_text(encoding="utf-8")
    table = doc[doc.index("| Fig. 7 | pilot.aop (rule or macro) |"):].split("\n\n")[0].splitlines()[2:]
    assert len(table) >= 10
    for row in table:
        cell = row.split("|")[2]
        fragments = re.findall(r"`([^`]+)`", cell)
        assert fragments, row
        for fragment in fragments:
            assert " ".join(fragment.split()) in program, f"{fragment!r} is not in pilot.aop"
        assert not re.search(r"\(\d+(?:[–-]\d+)?(?:, \d+)*\)", cell), f"a line number in: {cell}"


def test_the_mapper_scrolls_when_mapper_aop_says_the_vehicle_drifted():
    """mapper.aop decides: `map.drift > scroll.drift → B(map, drifted)`, and scroll.map recentres
    only then; the sensed drift after a recentre is back near zero."""
    result = run_scenario(load("sim-steep-cooperative").with_overrides({"duration_s": 40.0}), keep_trace=True)
    events = [e for e in result.trace.events if e.get("agent") == "mapper"]
    drift = None
    recentres = 0
    for e in events:
        if e["kind"] == "belief" and e["fact"] == "map.drift":
            drift = e["value"]
        elif e["kind"] == "action" and e["action"] == "recentre.map":
            recentres += 1
            assert drift is not None and drift > 0.1
    assert recentres >= 1
    drifts = [e["value"] for e in events if e["kind"] == "belief" and e["fact"] == "map.drift"]
    assert max(drifts) <= 0.1 + 0.02          # one ping's travel past the limit at most


def test_the_survey_climbs_a_face_it_cannot_pass_later():
    """escarpment-1: a 28 m scarp at x = 150 m, first seen at 49 m at the vehicle's own level. The
    survey follows the face up as the climbing beam sweeps it (a forward echo steeper than the
    reference becomes the reference) and flies the LOS as a line; before, the vehicle met the top
    at 154 s in the hull's radius (seed 1: 0.24 m of clearance, collided)."""
    from aop.scenario import corpus

    scenario = load("sim-steep-cooperative").with_overrides(
        {"duration_s": 175.0, "terrain.csv": str(corpus.resolve("corpus:vehicle/escarpment-1"))})
    result = run_scenario(scenario, keep_trace=True)
    events = [e for e in result.trace.events if e["kind"] == "pilot" and e["target"] is not None]
    assert not result.summary["collided"] and result.summary["min_clearance_m"] > 1.0
    # the LOS target climbed with the face: from z0 over the first echo to z0 over the top (42.3 m)
    targets = [e["target"][1] for e in events if e["t"] < 155.0]
    assert max(targets) > 45.0 and min(targets) < 42.3 - 10.0 + 1.0
