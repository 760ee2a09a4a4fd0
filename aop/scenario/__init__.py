"""Scenarios: the TOML scenario file format with its strict validation, the bundled scenarios of the
paper, and the metrics of a run.

    from aop.scenario import load, bundled_names
    scenario = load("tank-test7").with_overrides({"seed": 3})

The wiring of a scenario into a running system lives beside this package (the runner); this package
depends on nothing but the standard library and numpy.
"""

from aop.scenario.bundled import bundled_dir, bundled_names, load, resolve
from aop.scenario.schema import (SONAR_CONFIGS, AgentSpec, CarriageParams, FaultSpec, GuidanceSection,
                                 MapperSection, NavigationSection, NetworkSection, PlantSection,
                                 ProcessorSpec, Scenario, SonarSection, SteerableBeam, TerrainSection,
                                 VehicleParams, bundled_agents_dir, load_scenario, parse_scenario)
from aop.scenario.validation import OVERRIDE_SOURCE, Problem, ScenarioError

__all__ = [
    "OVERRIDE_SOURCE", "SONAR_CONFIGS", "AgentSpec", "CarriageParams", "FaultSpec", "GuidanceSection",
    "MapperSection", "NavigationSection", "NetworkSection", "PlantSection", "Problem", "ProcessorSpec",
    "Scenario", "ScenarioError", "SonarSection", "SteerableBeam", "TerrainSection", "VehicleParams",
    "bundled_agents_dir", "bundled_dir", "bundled_names", "load", "load_scenario", "parse_scenario",
    "resolve",
]
