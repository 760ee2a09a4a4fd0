"""The plant's command watchdog (plants/watchdog.py, issue 18 finding 9a): silent while commands
are fresh, fires once after `plant.watchdog_s` without one, latches, surfaces the plant, traced."""

from __future__ import annotations

import math

import pytest

from aop.plants.watchdog import CommandWatchdog
from aop.scenario import ScenarioError, load
from aop.scenario.runner import run_scenario


def watchdog_events(result):
    return [e for e in result.trace.events if e["kind"] == "watchdog"]


def test_it_stays_silent_while_fed_and_fires_once_after_the_timeout():
    events = []
    dog = CommandWatchdog("vehicle", 2.0, trim_rad=0.01, emit=lambda kind, **f: events.append((kind, f)))
    for step in range(40):                      # a command every 0.4 s for 16 s
        t = step * 0.4
        assert dog.feed(t)
        assert dog.override(t + 0.1, depth=50.0) is None
    assert dog.override(15.6 + 2.0, depth=50.0) is None          # exactly the timeout: not yet
    command = dog.override(15.6 + 2.1, depth=50.0)
    assert command == pytest.approx(0.01 + math.radians(30.0))
    assert [kind for kind, _ in events] == ["watchdog"]
    assert events[0][1]["effect"] == "fired" and events[0][1]["silent_s"] == pytest.approx(2.1)
    assert not dog.feed(18.0) and dog.refused == 1                  # latched: the pilot is refused
    assert dog.override(18.1, depth=50.0) == pytest.approx(command)
    assert len(events) == 1


def test_the_safe_command_eases_to_level_at_the_safe_line():
    vehicle = CommandWatchdog("vehicle", 1.0, trim_rad=0.0)
    assert vehicle.safe_command(1.0) == pytest.approx(math.radians(15.0))     # half way in the 2 m band
    assert vehicle.safe_command(0.0) == 0.0 and vehicle.safe_command(-0.5) == 0.0
    carriage = CommandWatchdog("carriage", 1.0, retreat_speed=0.3, safe_z=1.0)
    assert carriage.safe_command(7.0) == pytest.approx(-0.3)                   # away from the bed (−z)
    assert carriage.safe_command(2.0) == pytest.approx(-0.15)
    assert carriage.safe_command(1.0) == 0.0 and math.copysign(1.0, carriage.safe_command(0.5)) == 1.0


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="platform"):
        CommandWatchdog("boat", 1.0)
    with pytest.raises(ValueError, match="timeout_s"):
        CommandWatchdog("vehicle", math.inf)


@pytest.mark.parametrize("name", ["sim-steep-cooperative", "tank-test4"])
def test_a_fault_free_run_never_fires_it(name):
    result = run_scenario(load(name).with_overrides({"duration_s": 20.0}), keep_trace=True)
    assert not watchdog_events(result)
    assert result.built.world.watchdog is not None and result.built.world.watchdog.fired is None


def test_a_dead_pilot_makes_the_vehicle_climb():
    result = run_scenario(load("sim-steep-cooperative").with_overrides({"duration_s": 12.0}),
                          faults=["kill:pilot@2"], keep_trace=True)
    (event,) = watchdog_events(result)
    assert event["effect"] == "fired" and event["platform"] == "vehicle"
    assert 3.6 <= event["plant_t"] <= 4.1 and event["silent_s"] > 2.0      # last command before 2 s + 2 s
    z = result.trajectory["z"]
    t = result.trajectory["t"]
    assert z[-1] < z[t.searchsorted(event["plant_t"])] - 2.0          # it climbed (depth decreased)
    assert math.degrees(result.trajectory["pitch"][-1]) > 20.0


def test_a_dead_pilot_makes_the_carriage_back_away_from_the_bed_and_stop_short_of_the_wall():
    result = run_scenario(load("tank-test4").with_overrides({"duration_s": 60.0}),
                          faults=["kill:pilot@2"], keep_trace=True)
    (event,) = watchdog_events(result)
    assert event["platform"] == "carriage" and event["command"] == pytest.approx(-0.3)
    assert not result.summary["collided"]
    z = result.trajectory["z"]
    assert z.min() > 0.9 and z[-1] == pytest.approx(1.0, abs=0.1)     # WALL_STANDOFF_M from z = 0


def test_watchdog_s_zero_turns_it_off_and_a_negative_one_is_bad_input():
    scenario = load("tank-test4").with_overrides({"duration_s": 8.0, "plant.watchdog_s": 0.0})
    result = run_scenario(scenario, faults=["kill:pilot@2"], keep_trace=True)
    assert not watchdog_events(result) and result.built.world.watchdog is None
    with pytest.raises(ScenarioError, match="watchdog_s"):
        load("tank-test4").with_overrides({"plant.watchdog_s": -1.0})
