"""A lost or late first ping (issue 18, finding 8): before it, the sonar operator INFORMs the bare
fact `data` (the value true); the pilot and the mapper must wait for a real ping instead of reading
`True.x` and failing the run."""

from __future__ import annotations

import pytest

from aop.agents.sonar import believed_data
from aop.scenario import load
from aop.scenario.build import SonarData
from aop.scenario.runner import run_scenario


class _Ctx:
    def __init__(self, value):
        self.value = value

    def belief(self, fact, default=None):
        assert fact == "data"
        return self.value


def test_believed_data_is_none_for_the_bare_fact_and_the_ping_otherwise():
    data = SonarData(0.0, (1.0,), (True,), (0.0,), (20.0,), 0.0, 3.0, 0.0, 0.0, 0.0)
    assert believed_data(_Ctx(True)) is None
    assert believed_data(_Ctx(None)) is None
    assert believed_data(_Ctx(data)) is data


@pytest.mark.parametrize("scenario", ["sim-steep-cooperative", "tank-test4"])
def test_a_late_first_ping_does_not_kill_the_run(scenario):
    # delay:plant->sonar:0.01 made the pilot (then the mapper) raise AttributeError at t = 0.01 s
    result = run_scenario(load(scenario).with_overrides({"duration_s": 3.0}),
                          faults=["delay:plant->sonar:0.01"], keep_trace=True)
    assert result.summary["sim_time_s"] == pytest.approx(3.0)
    commands = [e for e in result.trace.events if e["kind"] == "pilot"]
    assert commands, "the pilot never guided once the delayed pings came in"


def test_no_ping_at_all_leaves_the_pilot_without_a_sample_but_the_run_goes_on():
    result = run_scenario(load("tank-test4").with_overrides({"duration_s": 2.0}),
                          faults=["drop:plant->sonar:1"], keep_trace=True)
    assert result.summary["sim_time_s"] == pytest.approx(2.0)
    assert result.built.pilot.samples == 0
    assert not [e for e in result.trace.events if e["kind"] == "pilot"]
