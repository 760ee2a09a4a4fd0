"""The AOP pilot against the table-driven Fig. 7 automaton, on every bundled scenario.

The runner traces every pilot sample (kind "pilot": the input symbol derived and the maneuver state
run) and every state change (kind "state": the new state, the symbol and the previous state). Fed
the same input symbols, the reference automaton `FIG7` must pass through the same states as the
AOP pilot — whose transitions are beliefs about the safety of maneuvers plus macro priorities
(agents/pilot.aop), not a table. The default run uses short durations; the full ones are slow.
"""

from __future__ import annotations

from functools import lru_cache

import pytest

from aop.agents.automaton import FIG7, NO_INPUT, TERRAIN_FOLLOWING
from aop.scenario import bundled_names, load
from aop.scenario.runner import run_scenario

# Short runs, long enough for the first survey or avoidance: the tank's cooperative pilots leave q0
# at 25-67 s, sim-steep-cooperative at 17 s. sim-smooth-cooperative meets its first obstacle only
# after 245 s, so only its full (slow) run exercises a transition.
SHORT_S = {"vehicle": 60.0, "carriage": 100.0}
COOPERATIVE = [name for name in bundled_names() if load(name).guidance.mode == "cooperative"]
LATE_FIRST_TRANSITION = {"sim-smooth-cooperative"}


def short_duration(name: str) -> float:
    return SHORT_S[load(name).plant.kind]


@lru_cache(maxsize=None)
def pilot_run(name: str, duration: float | None):
    """(pilot events, state events, the pilot's own state log) of a run of `name` (cached)."""
    scenario = load(name)
    if duration is not None:
        scenario = scenario.with_overrides({"duration_s": duration})
    result = run_scenario(scenario, keep_trace=True)
    events = result.trace.events
    return ([e for e in events if e["kind"] == "pilot"], [e for e in events if e["kind"] == "state"],
            result.states)


def replay(pilot_events: list[dict]) -> list[str]:
    """The states FIG7 passes through over the recorded symbols, one per pilot sample."""
    return FIG7.run([e["symbol"] for e in pilot_events])[1:]


def check_equivalent(name: str, duration: float | None) -> list[dict]:
    samples, changes, log = pilot_run(name, duration)
    assert samples, f"{name}: no pilot samples traced"
    assert [e["state"] for e in samples] == replay(samples)
    # Each traced state change is one δ step of the table, from the state the pilot was in.
    for change in changes:
        assert FIG7.step(change["previous"], change["symbol"]) == change["state"]
    # The pilot's own log (used for state_time_s) is the same sequence of changes.
    assert [state for _, state in log] == [TERRAIN_FOLLOWING] + [c["state"] for c in changes]
    return samples


@pytest.mark.parametrize("name", bundled_names())
def test_aop_pilot_follows_fig7_on_a_short_run(name):
    samples = check_equivalent(name, short_duration(name))
    if load(name).guidance.mode != "cooperative":
        assert {e["state"] for e in samples} == {TERRAIN_FOLLOWING}
        assert {e["symbol"] for e in samples} == {NO_INPUT}


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_names())
def test_aop_pilot_follows_fig7_on_the_full_run(name):
    samples = check_equivalent(name, None)
    if name in COOPERATIVE:
        assert any(e["state"] != TERRAIN_FOLLOWING for e in samples)


@pytest.mark.parametrize("name", [n for n in COOPERATIVE if n not in LATE_FIRST_TRANSITION])
def test_the_comparison_is_not_vacuous(name):
    """The cooperative scenarios leave q0 within the short run, so the replay checks transitions."""
    samples, changes, _ = pilot_run(name, short_duration(name))
    assert changes, f"{name}: the pilot never left q0"
    assert any(e["symbol"] != NO_INPUT for e in samples)


def test_a_wrong_table_is_detected():
    """The check fails when the pilot's states disagree with the replay (a corrupted state)."""
    samples, _, _ = pilot_run("tank-test4", short_duration("tank-test4"))
    changed = next(i for i, e in enumerate(samples) if e["state"] != TERRAIN_FOLLOWING)
    corrupted = [dict(e) for e in samples]
    corrupted[changed]["state"] = TERRAIN_FOLLOWING
    assert [e["state"] for e in corrupted] != replay(corrupted)
