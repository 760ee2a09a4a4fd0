"""The scenario file format: sections, defaults, units, ranges and cross-checks, and the loaders.

A scenario is a TOML file that a person can read (MOOS-IvP's mission files are the model): a few
top-level keys (`name`, `description`, `seed`, `duration_s`) and one table per concern — `[plant]`,
`[terrain]`, `[sonar]`, `[navigation]`, `[guidance]`, `[mapper]`, `[agents.NAME]`, `[network]` and
`[[faults]]`. Every key, its unit and its default are documented in docs/scenarios.md; the values
come from the paper (de Barros, Maeda, Miyajima 1995) where it gives them, sections 4.3 and 7.

`load_scenario(path)` and `parse_scenario(text, path)` return a `Scenario`, a tree of frozen
dataclasses, or raise `ScenarioError` listing every problem of the file as `path:line: error: key:
message`. `Scenario.with_overrides({...})` returns a new, validated scenario with some keys replaced.
"""

from __future__ import annotations

import copy
import importlib.resources
import os
import re
import stat
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Literal

from aop.input_files import DEFAULT_INPUT_LIMIT_BYTES, read_input
from aop.scenario.toml_locate import KeyPath, line_deeper_than, locate_keys, toml_error_position
from aop.scenario.validation import (INVALID, OVERRIDE_SOURCE, Builder, Param, Problem, ScenarioError,
                                     internal, option, toml_type_name)

from aop.plants import terrain_kinds

PlantKind = Literal["vehicle", "carriage"]
CLASSIC_GENERATORS = ("smooth", "steep", "tank")
"""The generators of plants.terrain, called with the scenario's Generator; `tank` keeps its plates as
obstacle polygons. Every other name is a kind of the registry (plants.terrain_kinds)."""
# The generators a scenario may name: the classic three and every registered terrain kind (built at
# import from the registry, so a new kind needs no edit here).
TerrainGenerator = Literal[tuple(sorted({*CLASSIC_GENERATORS, *terrain_kinds.names()}))]  # type: ignore[valid-type]
SonarConfig = Literal["sim", "tank1", "tank2", "tank3"]
GuidanceMode = Literal["tf1", "pursuit", "cooperative"]
MapperMode = Literal["ideal", "consistent", "logodds", "evidence"]
CeilingKind = Literal["surface", "solid"]

COURSE = "course"
"""The `duration_s` that flies the terrain to its end (aop.scenario.build.course_of)."""

# Beam directions in degrees from the body z axis (down, 0°) toward the x axis (forward, 90°); 180° is
# up. "sim" is Fig. 3's four echo sounders. The tank configurations are section 7's: 1 = forward,
# downward and upward; 2 = forward, downward and one at 45° between them; 3 = the forward sounder on
# a motor (Photo 1) and the downward one, as in the sonar model (plants/sonar.py, `tank_array`).
SONAR_CONFIGS: Mapping[str, tuple[float, ...]] = MappingProxyType({
    "sim": (0.0, 30.0, 60.0, 90.0),
    "tank1": (0.0, 90.0, 180.0),
    "tank2": (0.0, 45.0, 90.0),
    "tank3": (0.0, 90.0),
})
STEERABLE_CONFIGS = frozenset({"tank3"})

# Physical ranges outside which a value is a mistake, not an experiment (docs/scenarios.md, "Limits"):
# they keep every model's arithmetic finite. No vehicle of this kind exceeds 20 m/s; no sea is deeper
# than 11 km; 1e6 m is a thousand kilometres of track. A period is at least a millisecond: one tick of
# the smallest agent program costs about 40 us of T800 time under the kernel's cost model (10 MIPS),
# so a shorter period only makes every tick a deadline miss while the simulation crawls.
MAX_SPEED_M_S = 20.0
MAX_DEPTH_M = 11_000.0
MAX_DISTANCE_M = 1e6
MIN_PERIOD_S = 1e-3
MAX_PERIOD_S = 3600.0

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_MODULE = r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*"
_NO_PARAMS: Mapping[str, Param] = MappingProxyType({})


def _params(doc: str):
    return option(default_factory=lambda: _NO_PARAMS, doc=doc)


# -- plant ---------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """`[plant.vehicle]`: the Pteroa-150 vertical-plane model (section 4)."""

    # at least 0.1 m/s: the linear heave/pitch model holds about a cruising speed, its control forces
    # scale with U² (none left near zero), and the navigation filter's motion model goes singular
    surge_speed_m_s: float = option(1.0, doc="Constant forward (surge) speed U of eq. 14", unit="m/s", ge=0.1,
                                    le=MAX_SPEED_M_S)
    autopilot_period_s: float = option(0.1, doc="Sampling interval of the discrete elevator law, eq. 19",
                                       unit="s", ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    params: Mapping[str, Param] = _params("Further model parameters (hydrodynamic coefficients, gains)")


@dataclass(frozen=True, kw_only=True)
class CarriageParams:
    """`[plant.carriage]`: the towing-carriage test bed (sections 6 and 7)."""

    forward_speed_m_s: float = option(0.2, doc="Constant forward speed of the main carriage", unit="m/s", gt=0,
                                      le=MAX_SPEED_M_S)
    transversal_limit_m_s: float = option(0.3, doc="Largest absolute transversal speed of the sub-carriage",
                                          unit="m/s", gt=0, le=MAX_SPEED_M_S)
    control_period_s: float = option(0.1, doc="Sampling interval of the proportional velocity control",
                                     unit="s", ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    params: Mapping[str, Param] = _params("Further carriage parameters (control gain, ...)")


@dataclass(frozen=True, kw_only=True)
class PlantSection:
    """`[plant]`: what moves, where it starts, and where its process runs."""

    kind: PlantKind = option(doc="The plant: the simulated AUV or the carriage test bed", what="plant kind")
    x_m: float = option(0.0, doc="Initial forward position", unit="m", ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    altitude_m: float = option(doc="Initial altitude above the sea bed below the start", unit="m", gt=0,
                               le=MAX_DEPTH_M)
    pitch_deg: float = option(0.0, doc="Initial pitch angle, nose up positive (0 for the carriage)",
                              unit="deg", gt=-90, lt=90)
    hull_radius_m: float = option(0.3, doc="Clearance at or below which the plant counts as collided",
                                  unit="m", ge=0, le=MAX_DEPTH_M)
    watchdog_s: float = option(2.0, doc="Seconds without a fresh command from the pilot after which the "
                                        "plant's watchdog takes over and surfaces (0: no watchdog)",
                               unit="s", ge=0, le=3600)
    transputer: str | None = option(None, doc="Processor that runs the plant and sensor process "
                                              "(none: outside the network)")
    vehicle: VehicleParams | None = option(None, doc="Vehicle parameters (kind = vehicle only)")
    carriage: CarriageParams | None = option(None, doc="Carriage parameters (kind = carriage only)")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        kind = values.get("kind")
        other = {"vehicle": "carriage", "carriage": "vehicle"}.get(str(kind))
        if other and values.get(other) is not None:
            yield (other,), f"applies to kind = {other!r}, but plant.kind is {kind!r}"
        if kind == "carriage" and values.get("pitch_deg", 0.0) != 0.0:
            yield ("pitch_deg",), "the carriage does not pitch (section 7): leave pitch_deg at 0"

    @property
    def params(self) -> VehicleParams | CarriageParams:
        """The parameter table of this plant's kind (its defaults when the table is absent)."""
        if self.kind == "vehicle":
            return self.vehicle or VehicleParams()
        return self.carriage or CarriageParams()


# -- terrain, sonar, navigation --------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class TerrainSection:
    """`[terrain]`: a generated sea bed (`generator`) or one read from a CSV file (`csv`)."""

    generator: TerrainGenerator | None = option(None, doc="Terrain generator", what="terrain generator")
    seed: int | None = option(None, doc="Generator seed (none: derived from the scenario seed)", ge=0)
    params: Mapping[str, Param] = _params("Generator parameters, by the generator's argument names (length, ...)")
    csv: Path | None = option(None, doc="Terrain CSV file `x,depth`, relative to the scenario file",
                              must_exist=True)
    ceiling: CeilingKind | None = option(None, doc="What lies above the water: the sea surface (the plant "
                                                   "floats there) or a solid wall (reaching it is a collision); "
                                                   "none: solid for the carriage (the tank's side), the surface "
                                                   "for the vehicle", what="ceiling")
    ceiling_depth_m: float = option(0.0, doc="Depth of the ceiling (the surface or the wall)", unit="m")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        generator, csv = values.get("generator"), values.get("csv")
        if generator is None and csv is None and "generator" in values and "csv" in values:
            yield (), "give terrain.generator or terrain.csv"
        if generator is not None and csv is not None:
            yield ("csv",), "give terrain.generator or terrain.csv, not both"
        if csv is not None:
            if values.get("params"):
                yield ("params",), "generator parameters do not apply to a terrain read from terrain.csv"
            if values.get("seed") is not None:
                yield ("seed",), "a seed does not apply to a terrain read from terrain.csv"
        if isinstance(generator, str) and generator not in CLASSIC_GENERATORS:
            yield from _kind_param_problems(generator, values.get("params") or {})


def kind_params(kind: str, params: Mapping[str, Param]) -> dict[str, object]:
    """A terrain kind's parameters as the registry takes them: a range given as the text `"MIN,MAX"`
    (TOML params hold scalars only; the form `aop terrain make --set` takes) becomes a pair, a
    number given for an integer or float parameter is kept. Raises TerrainKindError."""
    spec = terrain_kinds.get(kind)
    out: dict[str, object] = {}
    for name, value in params.items():
        param = spec.param(name)
        out[name] = terrain_kinds.parse_value(param, value) if isinstance(value, str) else value
    return out


def _kind_param_problems(kind: str, params: Mapping[str, Param]) -> Iterable[tuple[KeyPath, str]]:
    """The registry's checks of a kind's parameters: each parameter's type and bounds at its own key,
    then the checks across parameters (room for z0, vertex count) at `terrain.params`."""
    spec = terrain_kinds.get(kind)
    good: dict[str, object] = {}
    for name, value in params.items():
        try:
            value = kind_params(kind, {name: value})[name]
        except terrain_kinds.TerrainKindError as error:
            for problem in error.problems:
                yield ("params", name), problem
            continue
        _, problems = spec.param(name).check(kind, value)
        for problem in problems:
            yield ("params", name), problem
        if not problems:
            good[name] = value
    if len(good) == len(params):
        try:
            spec.resolve(good)
        except terrain_kinds.TerrainKindError as error:
            for problem in error.problems:
                yield ("params",), problem


@dataclass(frozen=True, kw_only=True)
class SteerableBeam:
    """`[sonar.steerable]`: one echo sounder turned by a motor (test 7)."""

    beam_deg: float = option(90.0, doc="Nominal direction of the steered beam (one of the beams)", unit="deg")
    rate_deg_s: float = option(20.0, doc="Motor rate limit", unit="deg/s", gt=0, le=1e6)
    min_deg: float = option(0.0, doc="Smallest direction the motor can reach", unit="deg", ge=-180, le=180)
    max_deg: float = option(180.0, doc="Largest direction the motor can reach", unit="deg", ge=-180, le=180)

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        low, high, beam = values.get("min_deg"), values.get("max_deg"), values.get("beam_deg")
        if low is not None and high is not None:
            if low >= high:
                yield ("max_deg",), f"must be greater than min_deg ({low:g})"
            elif beam is not None and not low <= beam <= high:
                yield ("beam_deg",), f"must lie between min_deg ({low:g}) and max_deg ({high:g})"


@dataclass(frozen=True, kw_only=True)
class SonarSection:
    """`[sonar]`: the echo sounders (Fig. 3, section 7)."""

    config: SonarConfig | None = option(None, doc="Named beam configuration (default: sim)",
                                        what="sonar configuration")
    angles_deg: tuple[float, ...] | None = option(None, doc="Explicit beam directions from the body z axis "
                                                  "toward x (instead of config)", unit="deg",
                                                  ge=-180, le=180, min_items=1)
    max_range_m: float = option(50.0, doc="Maximum measurable range (section 4.3)", unit="m", gt=0, le=MAX_DEPTH_M)
    half_width_deg: float = option(5.0, doc="Beam half width sigma_phi of eq. 20", unit="deg", gt=0, lt=90)
    noise_std_m: float = option(0.05, doc="Standard deviation of the range noise", unit="m", ge=0, le=MAX_DEPTH_M)
    dropout_prob: float = option(0.0, doc="Probability that an echo is missed regardless of geometry", ge=0, le=1)
    period_s: float = option(0.1, doc="Ping interval", unit="s", ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    steerable: SteerableBeam | None = option(None, doc="Steerable beam (default for tank3; else none)")
    params: Mapping[str, Param] = _params("Further sounder-model parameters")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        config, angles, steerable = values.get("config"), values.get("angles_deg"), values.get("steerable")
        if config is not None and angles is not None:
            yield ("angles_deg",), "give sonar.config or sonar.angles_deg, not both"
            return
        if steerable is not None and config is not None and config not in STEERABLE_CONFIGS:
            yield ("steerable",), f"configuration {config!r} has fixed beams (use 'tank3' or angles_deg)"
        beams = angles if angles is not None else SONAR_CONFIGS.get(config or "sim")
        if steerable is not None and beams is not None and steerable.beam_deg not in beams:
            yield ("steerable", "beam_deg"), f"must be one of the beams {', '.join(f'{b:g}' for b in beams)}"

    @property
    def beams_deg(self) -> tuple[float, ...]:
        """The beam directions in use: `angles_deg`, else those of `config` (sim by default)."""
        return self.angles_deg if self.angles_deg is not None else SONAR_CONFIGS[self.config or "sim"]

    @property
    def steering(self) -> SteerableBeam | None:
        """The steerable beam in use: `steerable`, else the default one for tank3, else None."""
        if self.steerable is not None:
            return self.steerable
        return SteerableBeam() if self.config in STEERABLE_CONFIGS else None


@dataclass(frozen=True, kw_only=True)
class NavigationSection:
    """`[navigation]`: the sensors the Kalman filter reads, and whether the pilot uses its estimate."""

    enabled: bool = option(True, doc="Pilot uses the Kalman estimate (false: the true state)")
    period_s: float = option(0.1, doc="Navigation sensor sampling interval", unit="s", ge=MIN_PERIOD_S,
                             le=MAX_PERIOD_S)
    depth_noise_std_m: float = option(0.05, doc="Depth sensor noise", unit="m", ge=0, le=MAX_DEPTH_M)
    pitch_noise_std_deg: float = option(0.2, doc="Pitch sensor noise", unit="deg", ge=0)
    pitch_rate_noise_std_deg_s: float = option(0.2, doc="Pitch-rate gyro noise", unit="deg/s", ge=0)
    speed_noise_std_m_s: float = option(0.02, doc="Speed sensor noise", unit="m/s", ge=0)
    params: Mapping[str, Param] = _params("Further filter parameters (process noise, ...)")


# -- guidance and mapper ---------------------------------------------------------------------------------

# guidance.params keys that became [guidance] keys with a unit in their names: (old, new, how to convert)
RENAMED_GUIDANCE_PARAMS = (("max_pitch_step", "max_pitch_step_deg", "degrees: 10 for 0.174533 rad"),)


@dataclass(frozen=True, kw_only=True)
class GuidanceSection:
    """`[guidance]`: the pilot's guidance law (sections 4.1–4.3) and its constants."""

    mode: GuidanceMode = option(doc="Guidance law: tf1 (eqs. 1-8), pursuit (eqs. 9-18) or cooperative (4.3)",
                                what="guidance mode")
    z0_m: float = option(3.0, doc="Reference altitude z0", unit="m", gt=0, le=MAX_DEPTH_M)
    lambda_m: float = option(10.0, doc="Preview distance lambda of eqs. 4 and 11", unit="m", gt=0, le=MAX_DEPTH_M)
    limit_survey_m: float = option(50.0, doc="Range limit of input 1 (Fig. 7): a forward echo nearer than this starts the survey", unit="m", gt=0)
    limit_collision_m: float = option(25.0, doc="Forward range limit of input 5 (Fig. 7) and of eq. 5",
                                      unit="m", gt=0)
    k: float = option(1.0, doc="Gain k >= 1 on b1 below z0 (eq. 7)", ge=1)
    kp: float = option(1.0, doc="Proportional gain K_P of eq. 17", ge=0)
    kd: float = option(0.5, doc="Lead gain K_D of eq. 17", ge=0)
    lim2_m: float | None = option(None, doc="Range limit lim2 of eq. 18 for the first intermediate beam "
                                  "(the 30-degree beam; the tank's 45-degree one); none: 1.5 z0 / cos a",
                                  unit="m", gt=0)
    lim3_m: float | None = option(None, doc="Range limit lim3 of eq. 18 for the second intermediate beam "
                                  "(the 60-degree beam); none: 1.5 z0 / cos a", unit="m", gt=0)
    max_pitch_step_deg: float | None = option(None, doc="Largest change of the pitch command from one "
                                              "guidance sample to the next (vehicle; none: unbounded)",
                                              unit="deg", gt=0, le=180)
    params: Mapping[str, Param] = _params("Further guidance constants")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        for old, new, scale in RENAMED_GUIDANCE_PARAMS:
            if old in (values.get("params") or {}):
                yield ("params", old), f"renamed: give guidance.{new} ({scale})"
        survey, collision = values.get("limit_survey_m"), values.get("limit_collision_m")
        if survey is not None and collision is not None and collision > survey:
            yield ("limit_collision_m",), f"must not exceed limit_survey_m ({survey:g} m): collision avoidance " \
                                          "starts nearer than the survey"


@dataclass(frozen=True, kw_only=True)
class MapperSection:
    """`[mapper]`: the occupancy grid and its search window (section 4.3, Fig. 6)."""

    cells: int = option(500, doc="Grid side length in cells (the grid is cells x cells)",
                        gt=0, le=10_000)
    cell_m: float = option(0.1, doc="Cell side", unit="m", gt=0, le=MAX_DEPTH_M)
    window_cells: int = option(50, doc="Search window side in cells", gt=0)
    mode: MapperMode = option("ideal", doc="Sensor model: ideal (eq. 20), consistent, logodds or evidence", what="mapper mode")
    params: Mapping[str, Param] = _params("Further grid parameters (log-odds increments, ...)")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        cells, window = values.get("cells"), values.get("window_cells")
        if cells is not None and window is not None and window > cells:
            yield ("window_cells",), f"must not exceed cells ({cells})"


# -- agents, network, faults -----------------------------------------------------------------------------

def bundled_agents_dir() -> Path:
    """The folder of the agent programs shipped with the package (the repository's agents/)."""
    return Path(str(importlib.resources.files("aop.agents")))


def _program(builder: Builder, value: object, path: KeyPath) -> object:
    """A bare name (`pilot` or `pilot.aop`) is a bundled program; anything with a slash is a file
    relative to the scenario, which must exist."""
    if not isinstance(value, str) or not value.strip():
        return builder.error(path, f"expected a program name or file, got {toml_type_name(value)}")
    if "/" not in value and "\\" not in value:
        return bundled_agents_dir() / (value if value.endswith(".aop") else value + ".aop")
    return builder.convert_path(value, {"must_exist": True}, path)


def _module(builder: Builder, value: object, path: KeyPath) -> object:
    if not isinstance(value, str) or not re.fullmatch(_MODULE, value):
        return builder.error(path, f"expected a dotted Python module name, got {value!r}")
    return value


@dataclass(frozen=True, kw_only=True)
class AgentSpec:
    """`[agents.NAME]`: one agent process — its program, its primitives, its tick and its processor."""

    program: Path = option(doc="The .aop program: a bare name is a bundled one, else a file relative to "
                               "the scenario", convert=_program)
    module: str | None = option(None, doc="Python module with the agent's primitive actions", convert=_module)
    period_s: float | None = option(None, doc="Tick period (none: the period the program declares)",
                                    unit="s", ge=MIN_PERIOD_S, le=MAX_PERIOD_S)
    transputer: str = option(doc="Processor the agent runs on (a name in network.processors)")
    cpu_budget_s: float | None = option(None, doc="Virtual CPU one primitive action may charge before it is "
                                                  "stopped as a runaway (none: 10 tick periods)", unit="s", gt=0)
    stale_s: float | None = option(None, doc="The pilot: seconds without a new ping, with a beam frozen or "
                                             "the downward beam failing, after which it believes its sonar "
                                             "data stale and emerges (none: 5 s; 0: never)", unit="s", ge=0, le=3600)


@dataclass(frozen=True, kw_only=True)
class ProcessorSpec:
    """`[network.processors.NAME]`: a transputer; each key overrides the kernel's cost table."""

    mips: float | None = option(None, doc="Integer speed (kernel default: T800, about 10)", unit="MIPS", ge=1e-3)
    mflops: float | None = option(None, doc="Floating-point speed (kernel default: about 1.5)", unit="MFLOPS", ge=1e-3)
    switch_us: float | None = option(None, doc="Process switch time (kernel default: about 1)", unit="us", ge=0, le=1e6)
    max_links: int | None = option(None, doc="Link limit of this processor (default: network.max_links)", ge=1)


def _links(builder: Builder, value: object, path: KeyPath) -> object:
    return builder.convert_array((tuple[str, str], ...), {}, value, path)


@dataclass(frozen=True, kw_only=True)
class NetworkSection:
    """`[network]`: the transputers and the links between them (section 6)."""

    processors: Mapping[str, ProcessorSpec] = option(doc="The transputers, by name", key_pattern=_NAME, min_items=1)
    links: tuple[tuple[str, str], ...] = option((), doc="Point-to-point links, as [a, b] pairs", convert=_links)
    bandwidth_mbit_s: float = option(20.0, doc="Link bandwidth", unit="Mbit/s", ge=1e-3)
    latency_us: float = option(5.0, doc="Per-message link latency", unit="us", ge=0, le=1e9)
    max_links: int = option(4, doc="Default link limit per processor (a T800 has 4)", ge=1)

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        processors, links = values.get("processors"), values.get("links") or ()
        if processors is None:
            return
        seen: set[frozenset[str]] = set()
        count = dict.fromkeys(processors, 0)
        for index, (a, b) in enumerate(links):
            for end, name in enumerate((a, b)):
                if name not in processors:
                    yield ("links", index, end), f"unknown processor {name!r}; declared: {', '.join(processors)}"
            if a == b:
                yield ("links", index), f"a link joins two different processors, not {a!r} to itself"
            elif frozenset((a, b)) in seen:
                yield ("links", index), f"duplicate link between {a!r} and {b!r}"
            seen.add(frozenset((a, b)))
            for name in {a, b} & count.keys():
                count[name] += 1
        default_limit = values.get("max_links", 4)
        for name, used in count.items():
            limit = processors[name].max_links or default_limit
            if used > limit:
                yield ("links",), f"processor {name!r} has {used} links, more than its {limit}"

    def neighbours(self) -> dict[str, set[str]]:
        """Each processor's directly linked processors."""
        adjacent: dict[str, set[str]] = {name: set() for name in self.processors}
        for a, b in self.links:
            adjacent[a].add(b)
            adjacent[b].add(a)
        return adjacent


@dataclass(frozen=True, kw_only=True)
class FaultSpec:
    """`[[faults]]`: a fault to inject, e.g. `kill:mapper@60` (interpreted by the runner)."""

    spec: str = option(doc="The fault, e.g. kill:mapper@60")
    description: str = option("", doc="Why this fault is injected")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        if values.get("spec") is not None and not values["spec"].strip():
            yield ("spec",), "must not be empty"


def _faults(builder: Builder, value: object, path: KeyPath) -> object:
    """`faults = ["kill:mapper@60"]`, `[[faults]]` tables with `spec`, or a mix of both."""
    if not isinstance(value, list):
        return builder.wrong_type(path, "an array of fault specs or [[faults]] tables", value)
    faults = []
    for index, item in enumerate(value):
        if isinstance(item, str):
            item = {"spec": item}
        faults.append(builder.build(FaultSpec, item, path + (index,)))
    return INVALID if any(f is INVALID for f in faults) else tuple(faults)


# -- limits --------------------------------------------------------------------------------------------

MAX_PROGRAM_BYTES = 64_000_000
"""The most `limits.program_bytes` may allow (a bundled program is about 10 kB)."""


@dataclass(frozen=True, kw_only=True)
class LimitsSection:
    """`[limits]`: how much one run may use, so that a bad value is an error (or a traced overflow)
    instead of memory or time without end. docs/scenarios.md and docs/running.md ("Limits")."""

    plant_steps: int = option(2_000_000, doc="Most plant periods one run integrates (duration_s / plant "
                                             "period; the trajectory keeps 32 bytes a step)", ge=1, le=100_000_000)
    terrain_points: int = option(1_000_000, doc="Most vertices a generated terrain may have (about length / "
                                                "spacing)", ge=2, le=50_000_000)
    mailbox_messages: int = option(1_000, doc="Most messages waiting in one agent's mail box; a message that "
                                              "finds it full is dropped and traced (mailbox_overflow)",
                                   ge=1, le=1_000_000)
    tick_work: int = option(10_000, doc="Most rule solutions one agent tick may consider; the rest of the "
                                         "tick's rule firing is skipped and traced (tick_work_exceeded)",
                            ge=1, le=100_000_000)
    program_bytes: int = option(DEFAULT_INPUT_LIMIT_BYTES, doc="Largest agent program (.aop file) a run reads, "
                                                              "in bytes; a larger one is an error, not read",
                                unit="bytes", ge=1_000, le=MAX_PROGRAM_BYTES)


def _terrain_points(terrain: TerrainSection) -> float:
    """About how many vertices the terrain generator makes (length / spacing, plus tank3's roughness)."""
    import inspect

    from aop.plants import terrain as models

    if terrain.generator not in CLASSIC_GENERATORS:   # a registry kind checks its own vertex count
        return 0.0
    generator = getattr(models, str(terrain.generator), None)
    if generator is None:
        return 0.0
    defaults = {name: p.default for name, p in inspect.signature(generator).parameters.items()}
    params = {**defaults, **dict(terrain.params)}
    length, spacing = params.get("length"), params.get("spacing", 0.1)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in (length, spacing)):
        return 0.0                                   # the generator reports a bad length or spacing
    points = length / spacing
    wavelength = params.get("roughness_wavelength")
    if isinstance(wavelength, int | float) and not isinstance(wavelength, bool) and wavelength > 0:
        points += 8 * length / wavelength
    return points


_SCALE_OF_PLANT = {"vehicle": "vehicle", "carriage": "tank"}


def terrain_scale(terrain: TerrainSection) -> str | None:
    """The scale a terrain is made for, "vehicle" or "tank", when it is known: a registry kind's
    (its room for z0 is that scale's) or a CSV file's of the bundled corpus (its `vehicle/` or
    `tank/` folder). None for the classic generators, whose params may scale them to either plant
    (`steep` with `length = 40`), and for any other CSV file."""
    if terrain.generator is not None:
        if terrain.generator in CLASSIC_GENERATORS:
            return None
        return terrain_kinds.get(str(terrain.generator)).scale
    if terrain.csv is None:
        return None
    from aop.scenario import corpus

    try:
        relative = Path(terrain.csv).resolve().relative_to(corpus.folder().resolve())
    except ValueError:
        return None
    return relative.parts[0] if len(relative.parts) == 2 and relative.parts[0] in corpus.SCALES else None


def _scale_problems(plant: object, terrain: object) -> Iterable[tuple[KeyPath, str]]:
    """A vehicle over a tank-scale terrain, or the carriage over a vehicle-scale one, is refused: the
    depths, lengths and slopes of one make no sense for the other's speed, z0 and sonar."""
    if not isinstance(plant, PlantSection) or not isinstance(terrain, TerrainSection):
        return
    scale, wanted = terrain_scale(terrain), _SCALE_OF_PLANT[plant.kind]
    if scale is not None and scale != wanted:
        what = (f"the generator {terrain.generator!r}" if terrain.generator is not None
                else f"the corpus profile {Path(terrain.csv).parent.name}/{Path(terrain.csv).stem}")
        key = ("terrain", "generator") if terrain.generator is not None else ("terrain", "csv")
        yield key, (f"{what} is a {scale}-scale terrain, but the plant is the {plant.kind}: give a "
                    f"{wanted}-scale terrain (aop terrain kinds; corpus:{wanted}/...)")


def _limit_problems(values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
    """The run's size against `[limits]`: plant steps, terrain vertices, program files."""
    limits = values.get("limits")
    if not isinstance(limits, LimitsSection):
        return
    agents = values.get("agents")
    for name, spec in (agents.items() if isinstance(agents, Mapping) else ()):
        program = getattr(spec, "program", None)
        if not isinstance(program, Path):
            continue
        try:
            info = os.stat(program)        # never opened here: a FIFO would block the open
        except OSError:
            continue                       # the path check reports a missing file
        if not stat.S_ISREG(info.st_mode):
            yield ("agents", name, "program"), f"{program} is not a regular file (a device, FIFO or socket)"
        elif info.st_size > limits.program_bytes:
            yield ("agents", name, "program"), (f"{program} is {info.st_size} bytes, more than "
                                                f"limits.program_bytes ({limits.program_bytes})")
    duration, plant = values.get("duration_s"), values.get("plant")
    if isinstance(duration, float) and isinstance(plant, PlantSection):
        params = plant.params
        period = getattr(params, "autopilot_period_s", None) or getattr(params, "control_period_s", None)
        if period and duration / period > limits.plant_steps:
            yield ("duration_s",), (f"{duration:g} s at a plant period of {period:g} s is {duration / period:.3g} "
                                    f"plant steps, more than limits.plant_steps ({limits.plant_steps})")
    terrain = values.get("terrain")
    if isinstance(terrain, TerrainSection) and terrain.generator is not None:
        points = _terrain_points(terrain)
        if points > limits.terrain_points:
            yield ("terrain", "params"), (f"the terrain would have about {points:.3g} points, more than "
                                          f"limits.terrain_points ({limits.terrain_points}): use a shorter "
                                          "length or a coarser spacing")


def _duration(builder: Builder, value: object, path: KeyPath) -> object:
    """A positive number of seconds, or "course"."""
    if value == COURSE:
        return COURSE
    if isinstance(value, str):
        return builder.error(path, f"expected a number, got string {value!r}; or \"{COURSE}\" to fly "
                                   "the terrain to its end")
    return builder.convert(float, {"gt": 0}, value, path)


# -- the scenario ----------------------------------------------------------------------------------------

# Setting one of these keys through an override removes the keys it excludes, so `--terrain CSV`
# replaces a generated terrain and `sonar.angles_deg` replaces a named configuration.
_OVERRIDE_REPLACES: Mapping[str, tuple[KeyPath, ...]] = MappingProxyType({
    "terrain.csv": (("terrain", "generator"), ("terrain", "seed"), ("terrain", "params")),
    "terrain.generator": (("terrain", "csv"),),
    "sonar.angles_deg": (("sonar", "config"),),
    "sonar.config": (("sonar", "angles_deg"),),
})


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario. Build one with `load_scenario`, `parse_scenario` or `with_overrides`."""

    name: str = option(doc="Scenario name (the summary's `scenario`)")
    description: str = option("", doc="What the scenario reproduces")
    seed: int = option(0, doc="Root seed of every random draw", ge=0)
    duration_s: float | str = option(doc="Simulated time to run, or \"course\": until the plant has passed the "
                                         "terrain's end less the sonar range (docs/scenarios.md)", unit="s",
                                     convert=_duration)
    plant: PlantSection = option(doc="The plant")
    terrain: TerrainSection = option(doc="The sea bed")
    sonar: SonarSection = option(default_factory=SonarSection, doc="The echo sounders")
    navigation: NavigationSection = option(default_factory=NavigationSection, doc="The navigation filter")
    guidance: GuidanceSection = option(doc="The guidance law")
    mapper: MapperSection = option(default_factory=MapperSection, doc="The occupancy grid")
    agents: Mapping[str, AgentSpec] = option(doc="The agents, by name", key_pattern=_NAME, min_items=1)
    network: NetworkSection = option(doc="The transputer network")
    faults: tuple[FaultSpec, ...] = option((), doc="Faults to inject", convert=_faults)
    limits: LimitsSection = option(default_factory=LimitsSection, doc="Bounds on what a run may use")

    source: str = internal("<string>")
    base_dir: Path = internal(Path("."))
    raw: Mapping[str, object] = internal(default_factory=lambda: MappingProxyType({}))
    lines: Mapping[KeyPath, int] = internal(default_factory=lambda: MappingProxyType({}))

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        if isinstance(values.get("name"), str) and not values["name"].strip():
            yield ("name",), "must not be empty"
        yield from _placement_problems(values.get("network"), values.get("agents"), values.get("plant"))
        yield from _limit_problems(values)
        yield from _scale_problems(values.get("plant"), values.get("terrain"))
        guidance, sonar, agents = values.get("guidance"), values.get("sonar"), values.get("agents")
        if guidance is not None and sonar is not None:
            for key in ("limit_survey_m", "limit_collision_m"):
                if getattr(guidance, key) > sonar.max_range_m:
                    yield ("guidance", key), f"{getattr(guidance, key):g} m is beyond the sonar's reach " \
                                             f"(sonar.max_range_m = {sonar.max_range_m:g} m)"
        if guidance is not None and agents is not None:
            if "pilot" not in agents:
                yield ("agents",), "the guidance law needs an agent named 'pilot'"
            if guidance.mode == "cooperative" and "mapper" not in agents:
                yield ("agents",), "cooperative guidance needs an agent named 'mapper' (section 4.3)"

    def with_overrides(self, overrides: Mapping[str, object]) -> Scenario:
        """A new scenario with the dotted keys of `overrides` set (e.g. `{"guidance.z0_m": 8.0,
        "seed": 3}`), validated again; a value of None removes the key (back to its default).

        Setting `terrain.csv` drops the terrain generator keys and vice versa; `sonar.angles_deg` and
        `sonar.config` likewise replace each other. Relative paths are read from the scenario's folder.
        Problems with override values are reported against `<override>`; raises `ScenarioError`.
        """
        raw = copy.deepcopy(dict(self.raw))
        problems: list[Problem] = []
        paths: list[KeyPath] = []
        for dotted, value in overrides.items():
            path = tuple(str(dotted).split("."))
            if not all(part.strip() for part in path):
                problems.append(Problem(OVERRIDE_SOURCE, 0, str(dotted), "not a dotted key path"))
                continue
            table = raw
            for depth, part in enumerate(path[:-1]):
                node = table.setdefault(part, {})
                if not isinstance(node, dict):
                    problems.append(Problem(OVERRIDE_SOURCE, 0, str(dotted),
                                            f"{'.'.join(path[:depth + 1])} is not a table"))
                    break
                table = node
            else:
                for excluded in _OVERRIDE_REPLACES.get(".".join(path), ()):
                    if ".".join(excluded) not in overrides:
                        _remove(raw, excluded)
                if value is None:
                    table.pop(path[-1], None)
                else:
                    table[path[-1]] = _plain(value)
                paths.append(path)
        if problems:
            raise ScenarioError(problems)
        return _validate(raw, self.source, self.base_dir, self.lines, paths)


def _placement_problems(network: object, agents: object, plant: object) -> Iterable[tuple[KeyPath, str]]:
    """Every placement names a declared processor; the processors in use are linked together."""
    if not isinstance(network, NetworkSection):
        return
    declared = ", ".join(network.processors)
    used: list[str] = []
    for name, agent in (agents or {}).items():
        if agent.transputer not in network.processors:
            yield ("agents", name, "transputer"), f"unknown processor {agent.transputer!r}; declared: {declared}"
        else:
            used.append(agent.transputer)
    if isinstance(plant, PlantSection) and plant.transputer is not None:
        if plant.transputer not in network.processors:
            yield ("plant", "transputer"), f"unknown processor {plant.transputer!r}; declared: {declared}"
        else:
            used.append(plant.transputer)
    yield from route_problems(network, used)


def route_problems(network: "NetworkSection", used: list[str]) -> Iterable[tuple[KeyPath, str]]:
    """The `network.links` problem when some transputer in `used` cannot be reached from the first
    over the links (a message between them could not be delivered)."""
    if not used:
        return
    adjacent = network.neighbours()
    reached, frontier = {used[0]}, [used[0]]
    while frontier:
        for neighbour in adjacent[frontier.pop()]:
            if neighbour not in reached:
                reached.add(neighbour)
                frontier.append(neighbour)
    cut_off = sorted(set(used) - reached)
    if cut_off:
        yield ("network", "links"), f"no route from {used[0]!r} to {', '.join(map(repr, cut_off))}: " \
                                    "messages could not be delivered"


def _remove(raw: dict, path: KeyPath) -> None:
    table = raw
    for part in path[:-1]:
        table = table.get(part)
        if not isinstance(table, dict):
            return
    table.pop(path[-1], None)


def _plain(value: object) -> object:
    """An override value as the TOML parser would give it (Path → str, tuple → list, numpy → Python)."""
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if type(value).__module__ == "numpy" and hasattr(value, "item"):
        return value.item()
    return value


def _validate(raw: dict, source: str, base_dir: Path, lines: Mapping[KeyPath, int],
              override_paths: Iterable[KeyPath] = ()) -> Scenario:
    builder = Builder(lines, source, base_dir, override_paths)
    scenario = builder.build(Scenario, raw, ())
    if builder.problems or scenario is INVALID:
        raise ScenarioError(builder.problems)
    return replace(scenario, source=source, base_dir=base_dir, raw=MappingProxyType(copy.deepcopy(raw)),
                   lines=MappingProxyType(dict(lines)))


def parse_scenario(text: str, path: str | Path = "<string>") -> Scenario:
    """Validate the TOML `text` of a scenario; `path` names it in messages and anchors relative paths
    (its folder; the working directory for "<string>"). Raises `ScenarioError` with every problem."""
    source = str(path)
    base_dir = Path(path).absolute().parent
    text = text.removeprefix("\ufeff")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        line, message = toml_error_position(error, text)
        raise ScenarioError([Problem(source, line, "", f"invalid TOML: {message}")]) from None
    except RecursionError:
        raise ScenarioError([Problem(source, line_deeper_than(text, MAX_TOML_DEPTH), "", TOO_DEEP)]) from None
    if _nesting(raw) > MAX_TOML_DEPTH:
        raise ScenarioError([Problem(source, line_deeper_than(text, MAX_TOML_DEPTH), "", TOO_DEEP)])
    return _validate(raw, source, base_dir, locate_keys(text))


MAX_TOML_DEPTH = 16
"""Tables and arrays nest at most this deep in a scenario (the format itself needs 5)."""
TOO_DEEP = f"invalid TOML: tables or arrays nested more than {MAX_TOML_DEPTH} deep"


def _nesting(value: object, depth: int = 0) -> int:
    """How deep tables and arrays nest in a parsed value, counting no further than MAX_TOML_DEPTH + 1."""
    if depth > MAX_TOML_DEPTH or not isinstance(value, dict | list):
        return depth
    items = value.values() if isinstance(value, dict) else value
    return max((_nesting(item, depth + 1) for item in items), default=depth + 1)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate the scenario file at `path` (UTF-8 TOML). Raises `ScenarioError`."""
    source = str(path)
    try:
        data = read_input(path, DEFAULT_INPUT_LIMIT_BYTES)
    except OSError as error:
        raise ScenarioError([Problem(source, 0, "", f"cannot read the scenario: {error.strerror or error}")]) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line_start = data.rfind(b"\n", 0, error.start) + 1
        line = data.count(b"\n", 0, error.start) + 1
        byte = data[error.start]
        raise ScenarioError([Problem(source, line, "", f"invalid UTF-8: byte 0x{byte:02x} at column "
                                                       f"{error.start - line_start + 1}")]) from None
    return parse_scenario(text, path)


__all__ = [
    "AgentSpec", "CarriageParams", "FaultSpec", "GuidanceSection", "MapperSection", "NavigationSection",
    "COURSE", "LimitsSection", "NetworkSection", "PlantSection", "ProcessorSpec", "SONAR_CONFIGS", "Scenario",
    "ScenarioError",
    "SonarSection", "SteerableBeam", "TerrainSection", "VehicleParams", "bundled_agents_dir",
    "load_scenario", "parse_scenario",
]
