"""The AOP pilot against the reference pilot, sample by sample: an independent check.

The AOP pilot's decisions are belief rules and macro priorities in agents/pilot.aop; the reference
pilot (agents/cooperative.py) is a plain state machine over the Fig. 7 table (agents/automaton.py)
with its own input derivation and reference-point bookkeeping, and shares no decision code with it.
Each AOP run records, per guidance sample, the percept the pilot sensed and the mapper's answer it
received (`PilotEnvironment.samples_log`). The reference pilot is stepped over the same percepts,
its `ask_mapper` answered with the AOP pilot's answer of that sample (a reference pilot that asks
when the AOP pilot did not is a difference), and the maneuver state chosen by the AOP pilot must
equal the reference pilot's next state at every sample. A differing sample is reported with its
inputs; the test fails unless the difference is one docs/guidance.md explains ("Where the AOP pilot
and the reference pilot differ": emerging, cruising, and the degraded mode without the mapper).
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from pathlib import Path

import pytest

from aop.agents.cooperative import CooperativePilot
from aop.scenario import bundled_names, corpus, load
from aop.scenario.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
SHORT_S = {"vehicle": 60.0, "carriage": 100.0}
COOPERATIVE = [name for name in bundled_names() if load(name).guidance.mode == "cooperative"]
LATE_FIRST_TRANSITION = {"sim-smooth-cooperative"}
CORPUS = [("sim-steep-cooperative", "corpus:vehicle/canyon-1"), ("sim-steep-cooperative", "corpus:vehicle/escarpment-2"),
          ("tank-test6", "corpus:tank/tank_hills-1")]
#: The states only the AOP pilot has (docs/guidance.md): the reference pilot never leaves q0..q3.
AOP_ONLY_STATES = {"emerge", "cruise"}


@lru_cache(maxsize=None)
def aop_run(name: str, duration: float | None, terrain: str | None = None, faults: tuple = ()):
    overrides: dict = {}
    if duration is not None:
        overrides["duration_s"] = duration
    if terrain is not None:
        overrides["terrain.csv"] = str(corpus.resolve(terrain))
    scenario = load(name).with_overrides(overrides) if overrides else load(name)
    return run_scenario(scenario, keep_trace=True, faults=list(faults))


class _Asked(LookupError):
    pass


def compare(result) -> tuple[list[dict], list[dict]]:
    """(samples, differences): each difference with the sample's inputs and both states."""
    env = result.built.pilot
    laws = env.laws
    samples = env.samples_log
    if not env.cooperative:
        reference_states = ["q0"] * len(samples)
        differences = [dict(i=i, t=s["t"], aop=s["state"], reference="q0", symbol=s["symbol"])
                       for i, s in enumerate(samples) if s["state"] != "q0"]
        return samples, differences
    current: dict = {}

    def ask_mapper(origin):
        if current["answer"] is None:
            raise _Asked(f"the reference pilot asks the mapper at {origin}; the AOP pilot's query "
                         "went unanswered" if current["asked"] else
                         f"the reference pilot asks the mapper at {origin}; the AOP pilot did not ask")
        return current["answer"]

    reference = CooperativePilot(laws.params, laws.layout, ask_mapper, law=laws.law, platform=laws.platform,
                                 speed=laws.speed)
    differences = []
    for i, s in enumerate(samples):
        current["answer"], current["asked"] = s["answer"], s["asked"]
        before = reference.state
        try:
            out = reference.step(s["percept"])
            expected, symbol, why = out.next_state, out.symbol, ""
        except _Asked as error:
            expected, symbol, why = "?", None, str(error)
        if expected != s["state"]:
            p = s["percept"]
            differences.append(dict(
                i=i, t=round(s["t"], 3), aop=s["state"], aop_symbol=s["symbol"], reference=expected,
                reference_symbol=symbol, previous=before, safe=s["safe"], why=why,
                x=round(float(p.x), 2), z=round(float(p.z), 2), ranges=[round(float(r), 2) for r in p.ranges],
                echo=[bool(e) for e in p.echo], mapper=None if s["answer"] is None else
                (s["answer"].found, s["answer"].free_over)))
            # follow the AOP pilot (its state and reference point) to compare the next samples
            reference.state = s["state"] if s["state"] in ("q0", "q1", "q2", "q3") else "q0"
            reference.reference = s["reference"] if reference.state != "q0" else None
    return samples, differences


def explained(difference: dict, result) -> bool:
    """A difference docs/guidance.md explains: a state only the AOP pilot has, a sample whose query
    the mapper left unanswered, or a sample while the AOP pilot believed the mapper unavailable (the
    degraded mode)."""
    if difference["aop"] in AOP_ONLY_STATES or difference["why"].endswith("went unanswered"):
        return True
    env = result.built.pilot
    t = difference["t"]
    spans = list(env.degraded) + ([] if env.mapper_available else [(env.unavailable_since, math.inf)])
    return any(a - 1e-9 <= t <= b + 1.2 for a, b in spans)


def check(result, label: str) -> list[dict]:
    samples, differences = compare(result)
    assert samples, f"{label}: no pilot samples"
    unexplained = [d for d in differences if not explained(d, result)]
    assert not unexplained, f"{label}: {len(unexplained)} samples differ, first: " + \
        "\n".join(str(d) for d in unexplained[:5])
    return samples


def test_docs_explain_the_differences():
    text = (ROOT / "docs" / "guidance.md").read_text(encoding="utf-8")
    section = re.search(r"## Where the AOP pilot and the reference pilot differ\n(.*?)(\n## |\Z)", text, re.S)
    assert section, "docs/guidance.md has no section explaining the differences"
    for word in ("emerge", "cruise.at.constant.depth", "unavailable", "unanswered"):
        assert word in section.group(1)


@pytest.mark.parametrize("name", bundled_names())
def test_aop_pilot_equals_the_reference_pilot_on_a_short_run(name):
    result = aop_run(name, SHORT_S[load(name).plant.kind])
    samples = check(result, name)
    if name not in COOPERATIVE:
        assert {s["state"] for s in samples} == {"q0"}


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_names())
def test_aop_pilot_equals_the_reference_pilot_on_the_full_run(name):
    samples = check(aop_run(name, None), name)
    if name in COOPERATIVE:
        assert any(s["state"] != "q0" for s in samples)


@pytest.mark.slow
@pytest.mark.parametrize("name, terrain", CORPUS)
def test_aop_pilot_equals_the_reference_pilot_on_corpus_terrains(name, terrain):
    check(aop_run(name, 150.0, terrain), f"{name} on {terrain}")


def test_aop_pilot_equals_the_reference_pilot_on_a_corpus_terrain():
    check(aop_run("sim-steep-cooperative", 60.0, "corpus:vehicle/canyon-1"), "canyon-1")


@pytest.mark.parametrize("name", [n for n in COOPERATIVE if n not in LATE_FIRST_TRANSITION])
def test_the_comparison_is_not_vacuous(name):
    """The cooperative runs leave q0 within the short run, so the comparison checks transitions."""
    samples = aop_run(name, SHORT_S[load(name).plant.kind]).built.pilot.samples_log
    assert any(s["state"] != "q0" for s in samples), f"{name}: the pilot never left q0"
    assert any(s["symbol"] != 0 for s in samples)


def test_the_priorities_choose_among_several_safe_maneuvers():
    """The chosen maneuver is the first safe one in maneuver.near.terrain's ELSE order, and the
    trace shows samples with two or more maneuvers believed safe."""
    result = aop_run("sim-steep-cooperative", 60.0)
    order = ["follow.terrain", "careful.terrain.following", "investigate.terrain",
             "collision.avoidance.near.terrain"]
    events = [e for e in result.trace.events if e["kind"] == "pilot"]
    several = [e for e in events if len(e["safe"]) >= 2]
    assert len(several) >= 10
    for e in events:
        near = [m for m in order if m in e["safe"]]
        assert e["maneuver"] == near[0]
    assert any(e["maneuver"] != "collision.avoidance.near.terrain"
               and "collision.avoidance.near.terrain" in e["safe"] for e in several)


def test_a_wrong_decision_is_detected():
    """The check fails when the AOP pilot's state at one sample is corrupted."""
    result = aop_run("tank-test4", SHORT_S["carriage"])
    samples = result.built.pilot.samples_log
    changed = next(i for i, s in enumerate(samples) if s["state"] != "q0")
    saved = samples[changed]["state"]
    samples[changed]["state"] = "q0"
    try:
        _, differences = compare(result)
    finally:
        samples[changed]["state"] = saved
    assert [d["i"] for d in differences][:1] == [changed]
    assert differences[0]["reference"] == saved and "ranges" in differences[0]


@pytest.mark.parametrize("name, faults", [("sim-steep-cooperative", ("kill:mapper@10",)),
                                          ("sim-steep-cooperative", ("sonar:30:stuck@30",))])
def test_faulty_runs_differ_only_where_docs_explain(name, faults):
    """With the mapper dead the AOP pilot degrades, with a frozen beam it emerges: the samples that
    differ from the reference pilot are those, and every other sample agrees."""
    result = aop_run(name, 60.0, None, faults)
    _, differences = compare(result)
    assert differences, "the fault changed nothing: the check is vacuous"
    assert all(explained(d, result) for d in differences)
