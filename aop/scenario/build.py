"""Wire a validated Scenario into a runnable system on the transputer kernel.

One place knows how the pieces of a run fit together (docs/running.md has the picture):

- the **seeds**: `numpy.random.SeedSequence(scenario.seed).spawn(...)` gives one child per consumer,
  in the fixed order of `SEED_STREAMS`, so every random draw of the run follows from the one seed;
- the **terrain**: a generator (with the terrain's own seed, or the derived one) or a CSV file;
- the **world** (`World`): the plant — the vehicle flown by the eq. 19 autopilot, or the carriage
  under its 0.1 s velocity control —, the echo sounders (and tank3's motor), the navigation filter
  and the true-trajectory recorder; it is advanced lazily in the kernel's virtual time, one plant
  period at a time, by whichever process needs it now;
- the **network** (`network_of`): the scenario's processors, links and placement;
- the **processes**: the world clock (unplaced: the sea runs on no transputer), the echo-sounder
  driver that INFORMs the sonar operator at every ping and the actuator driver that applies the
  pilot's commands — both on the plant's transputer (`plant.transputer`), so the pilot's commands
  cross the link from its transputer to the plant's —, and the agents (their `.aop` programs and
  Python modules) through the interpreter's system builder.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from aop.plants import terrain as terrain_models
from aop.plants import terrain_kinds
from aop.plants.autopilot import AutopilotGains, PitchAutopilot
from aop.plants.carriage import Carriage, CarriageParams, EncoderNoise, WheelEncoders
from aop.plants.errors import InputError
from aop.plants.navigation import (CarriageNavigator, NoisySensors, SensorNoise, VehicleNavigator)
from aop.plants.sonar import SonarArray, SpecularMissModel, Transducer, TransducerMotor
from aop.plants.terrain import Terrain
from aop.plants.vehicle import Vehicle, VehicleParams, VehicleState
from aop.runtime.bindings import registry_of
from aop.runtime.errors import RuntimeModelError
from aop.runtime.topology import Network
from aop.scenario import trust
from aop.scenario.schema import CLASSIC_GENERATORS, Scenario, kind_params

SEED_STREAMS = ("terrain", "sonar", "navigation", "agents", "schedule", "faults")
"""The consumers of the scenario seed, in the order `SeedSequence(seed).spawn` hands out children.
New consumers are appended, so existing streams keep their draws."""

# Float fields of trace events are rounded to this many decimals: short lines, same bytes every run.
TRACE_DECIMALS = 6

_PERIOD_TOLERANCE = 1e-9


class RunInputError(ValueError):
    """A scenario that validates but cannot be run as given: items of (path, line, message).

    `str(error)` is one `path:line: error: message` line per item (no `:line` when it is 0).
    """

    def __init__(self, items: Sequence[tuple[str, int, str]]) -> None:
        self.items = list(items)
        super().__init__("\n".join(_render(*item) for item in self.items))


def _render(path: str, line: int, message: str) -> str:
    where = f"{path}:{line}" if line > 0 else path
    return f"{where}: error: {message}"


def _problem(scenario: Scenario, key: tuple[str, ...], message: str) -> RunInputError:
    """A RunInputError located at `key`'s line in the scenario file (or its table's line)."""
    line = 0
    for depth in range(len(key), 0, -1):
        line = scenario.lines.get(key[:depth], 0)
        if line:
            break
    return RunInputError([(scenario.source, line, f"{'.'.join(key)}: {message}")])


# -------------------------------------------------------------------------------------------- seeds

def derive_seeds(seed: int) -> dict[str, np.random.SeedSequence]:
    """One SeedSequence per consumer of `SEED_STREAMS`, spawned from `SeedSequence(seed)` in order."""
    children = np.random.SeedSequence(seed).spawn(len(SEED_STREAMS))
    return dict(zip(SEED_STREAMS, children))


# ------------------------------------------------------------------------------------------ terrain

def ceiling_of(scenario: Scenario) -> tuple[str, float]:
    """(`"surface"` or `"solid"`, depth m): `terrain.ceiling`, by default solid for the carriage (the
    tank's side) and the sea surface for the vehicle, at `terrain.ceiling_depth_m`."""
    section = scenario.terrain
    kind = section.ceiling or ("solid" if scenario.plant.kind == "carriage" else "surface")
    return kind, float(section.ceiling_depth_m)


def make_terrain(scenario: Scenario, seed: np.random.SeedSequence) -> Terrain:
    """The scenario's sea bed: `terrain.csv` read (InputError on a bad file) or a generator called
    with its params by name and a Generator from `terrain.seed` (when given) or `seed`; under the
    ceiling of `ceiling_of`, whatever the source."""
    section = scenario.terrain
    kind, depth = ceiling_of(scenario)
    if section.csv is not None:
        return Terrain.from_csv(section.csv).with_ceiling(depth, solid=kind == "solid")
    if section.generator not in CLASSIC_GENERATORS:
        # A registry kind draws from an integer seed (`aop terrain make KIND --seed N` gives the same
        # bed): terrain.seed, or one drawn from the scenario's terrain stream.
        terrain_seed = section.seed if section.seed is not None else int(seed.generate_state(1)[0])
        try:
            generated = terrain_kinds.make(str(section.generator), terrain_seed,
                                           **kind_params(str(section.generator), section.params))
        except terrain_kinds.TerrainKindError as error:
            raise _problem(scenario, ("terrain", "params"), "; ".join(error.problems)) from None
        return generated.with_ceiling(depth, solid=kind == "solid")
    generator = getattr(terrain_models, str(section.generator))
    rng = np.random.default_rng(section.seed if section.seed is not None else seed)
    try:
        generated = generator(rng, **dict(section.params))
    except TypeError as error:
        raise _problem(scenario, ("terrain", "params"),
                       f"not a parameter of the {section.generator!r} generator ({error})") from None
    except ValueError as error:
        raise _problem(scenario, ("terrain", "params"), str(error)) from None
    return generated.with_ceiling(depth, solid=kind == "solid")


# ------------------------------------------------------------------------------------------- course

COURSE_END_FRACTION = 0.05
"""The course ends at most this fraction of the terrain's length before its last x."""
COURSE_CAP_FACTOR = 2.0
"""The hard cap of a course run: this many times the time the course takes at the forward speed."""


def course_end_of(scenario: Scenario, terrain: Terrain) -> float:
    """The x the plant must pass for `duration_s = "course"`: the terrain's last x less the sonar's
    maximum range, the range capped at COURSE_END_FRACTION of the terrain's length."""
    first, last = terrain.x_range
    return last - min(scenario.sonar.max_range_m, COURSE_END_FRACTION * (last - first))


def resolve_duration(scenario: Scenario, terrain: Terrain, speed: float) -> tuple[float, float | None]:
    """(duration s, course end x or None): `duration_s`, or for "course" its hard cap
    COURSE_CAP_FACTOR × (course end − start x) / `speed` and the course end. A start at or beyond
    the course end is a located RunInputError."""
    from aop.scenario.schema import COURSE

    if scenario.duration_s != COURSE:
        return float(scenario.duration_s), None
    end = course_end_of(scenario, terrain)
    start = scenario.plant.x_m
    if not start < end:
        raise _problem(scenario, ("duration_s",), f"the course ends at x = {end:g} m (the terrain's end less "
                                                  f"the sonar range), but the plant starts at x = {start:g} m")
    return COURSE_CAP_FACTOR * (end - start) / speed, end


# ------------------------------------------------------------------------------------------ network

def network_of(scenario: Scenario) -> Network:
    """The kernel's Network: the scenario's processors (cost overrides), links and placement (each
    agent on its transputer, and `plant` on the plant's transputer when it has one)."""
    net = scenario.network
    processors = {}
    for name, spec in net.processors.items():
        fields: dict[str, float] = {}
        if spec.mips is not None:
            fields["instructions_per_s"] = spec.mips * 1e6
        if spec.mflops is not None:
            fields["flops_per_s"] = spec.mflops * 1e6
        if spec.switch_us is not None:
            fields["switch_s"] = spec.switch_us * 1e-6
        if spec.max_links is not None:
            fields["max_links"] = spec.max_links
        processors[name] = fields
    placement = {name: agent.transputer for name, agent in scenario.agents.items()}
    if scenario.plant.transputer is not None:
        placement["plant"] = scenario.plant.transputer
    return Network.from_dict({
        "defaults": {"max_links": net.max_links, "bandwidth_bps": net.bandwidth_mbit_s * 1e6,
                     "latency_s": net.latency_us * 1e-6},
        "processors": processors,
        "links": [list(link) for link in net.links],
        "placement": placement,
    })


# ---------------------------------------------------------------------------- what crosses the links

@dataclass(frozen=True)
class PlantCommand:
    """What the pilot sends the plant: the pitch reference θref (rad, vehicle; eq. 3) or the
    transversal speed demand (m/s, carriage), and for a steerable sounder the commanded body angle
    of its beam (degrees; NaN = leave it)."""

    value: float
    beam_deg: float = math.nan

    def to_trace(self) -> dict:
        return {"value": _r(self.value), "beam_deg": _r(self.beam_deg)}


@dataclass(frozen=True)
class SonarData:
    """One ping as the echo-sounder driver INFORMs it to the sonar operator.

    `time` of the ping (s); per beam, in the scenario's beam order: `ranges` (m; the maximum range
    without echo), `echo`, `mount_deg` (body angle, the motor's actual angle for a steerable beam),
    `max_range`; and the navigation estimate at the ping (`x`, `z` m, `theta` rad, `q` rad/s,
    `z_rate` m/s) — the estimate, never the truth: the agents see what the vehicle's sensors see.
    `gated`: set by the sonar operator (agents/sonar.py, reject.echoes), never by the driver.
    `valid`: per beam, whether the transducer gave a reading at all (its built-in test: a drop-out
    shows as "no valid reading", not as "no echo within range"); empty when every beam is valid.
    """

    time: float
    ranges: tuple[float, ...]
    echo: tuple[bool, ...]
    mount_deg: tuple[float, ...]
    max_range: tuple[float, ...]
    x: float
    z: float
    theta: float
    q: float
    z_rate: float
    # per beam, the echo range the sonar operator's gate took out (NaN where it took none; empty
    # when it took none): kept so that a transducer stuck on a gated echo is still seen as stuck
    gated: tuple[float, ...] = ()
    # per beam, the transducer's status besides its echo flag (plants/sonar.py): False where the
    # reading was lost; empty (every beam valid) unless a fault made one invalid
    valid: tuple[bool, ...] = ()

    def beam_valid(self, i: int) -> bool:
        """Whether beam `i` gave a valid reading (a range, or a valid "no echo within range")."""
        return not self.valid or bool(self.valid[i])

    def to_trace(self) -> dict:
        """The ping as the trace shows it (computed once: a ping is traced several times)."""
        cached = self.__dict__.get("_trace")
        if cached is None:
            cached = {"time": _r(self.time), "ranges": [_r(v) for v in self.ranges], "echo": list(self.echo),
                      "mount_deg": [_r(v) for v in self.mount_deg], "x": _r(self.x), "z": _r(self.z),
                      "theta": _r(self.theta), "q": _r(self.q), "z_rate": _r(self.z_rate)}
            if self.valid:
                cached["valid"] = list(self.valid)
            object.__setattr__(self, "_trace", cached)
        return cached

    @property
    def payload_bytes(self) -> int:
        """Wire size: one REAL64 per number, one status byte per beam (links.payload_bytes' rules):
        echo, no echo within range, or no valid reading — the validity rides in the echo flag's byte."""
        beams = len(self.ranges)
        return 8 * 6 + beams * (8 + 1 + 8 + 8) + 4 * 4 + 8 * len(self.gated)


def _r(value: float) -> float:
    """A float rounded for the trace (NaN and infinities pass through)."""
    return round(float(value), TRACE_DECIMALS) if math.isfinite(value) else float(value)


# -------------------------------------------------------------------------------------------- world

def _split_params(scenario: Scenario, key: tuple[str, ...], params: dict[str, Any],
                  *targets: type) -> list[dict[str, Any]]:
    """Distribute a free-form params table over the fields of `targets` (dataclasses), first match
    wins; a key that is no field of any target is a located RunInputError."""
    out: list[dict[str, Any]] = [{} for _ in targets]
    names = [{f.name for f in dataclasses.fields(t)} for t in targets]
    for name, value in params.items():
        for index, allowed in enumerate(names):
            if name in allowed:
                out[index][name] = value
                break
        else:
            known = sorted(set().union(*names))
            raise _problem(scenario, key + (name,), f"unknown parameter; known: {', '.join(known)}")
    return out


class World:
    """The plant, its sensors and its navigation filter, advanced in steps of the plant period.

    `advance_to(t)` integrates every plant period that ends at or before `t` (vehicle: one eq. 19
    autopilot sample then the exact-ZOH vehicle step; carriage: its velocity-control step), runs the
    navigation filter at its own period, turns tank3's motor, records the true trajectory and checks
    for a collision. `ping()` fires the echo sounders at the current plant time; `command(cmd)` holds
    the pilot's latest command until the next plant sample. Periods of the navigation filter and the
    echo sounders must be whole multiples of the plant period.
    """

    def __init__(self, scenario: Scenario, terrain: Terrain, seeds: dict[str, np.random.SeedSequence]):
        self.scenario = scenario
        self.terrain = terrain
        plant = scenario.plant
        self.kind = plant.kind
        self.hull_radius = plant.hull_radius_m
        x0 = plant.x_m
        low, high = terrain.x_range
        if not low <= x0 <= high:
            raise _problem(scenario, ("plant", "x_m"), f"{x0:g} m is off the terrain, which spans "
                                                       f"x = {low:g} to {high:g} m")
        z0 = float(terrain.top_depth(x0)) - plant.altitude_m
        if terrain.ceiling is not None and not z0 > terrain.ceiling:
            raise _problem(scenario, ("plant", "altitude_m"),
                           f"{plant.altitude_m:g} m above the bed puts the start at z = {z0:g} m, not below "
                           f"the {'wall' if terrain.ceiling_solid else 'sea surface'} at "
                           f"z = {terrain.ceiling:g} m (terrain.ceiling_depth_m)")
        theta0 = math.radians(plant.pitch_deg)
        nav = scenario.navigation
        nav_params = dict(nav.params)
        if self.kind == "vehicle":
            section = plant.params
            vehicle_kw, gains_kw = _split_params(scenario, ("plant", "vehicle", "params"), dict(section.params),
                                                 VehicleParams, AutopilotGains)
            try:
                params = VehicleParams(surge_speed=section.surge_speed_m_s, **vehicle_kw)
                gains = AutopilotGains(period=section.autopilot_period_s, **gains_kw).for_vehicle(params)
            except (InputError, TypeError, ValueError) as error:
                raise _problem(scenario, ("plant", "vehicle"), getattr(error, "message", str(error))) from None
            self.period = section.autopilot_period_s
            state = VehicleState(x=x0, z=z0, theta=theta0)
            self.vehicle: Vehicle | None = Vehicle(params, state, surface=terrain.surface)
            self.autopilot: PitchAutopilot | None = PitchAutopilot(gains)
            self.carriage: Carriage | None = None
            self.speed = params.surge_speed
            noise = SensorNoise(nav.depth_noise_std_m, math.radians(nav.pitch_noise_std_deg),
                                math.radians(nav.pitch_rate_noise_std_deg_s))
            self._sensors = NoisySensors(noise, np.random.default_rng(seeds["navigation"]))
            nav_kw = _split_params(scenario, ("navigation", "params"), nav_params, _VehicleFilterParams)[0]
            self.navigator = VehicleNavigator(params, nav.period_s, state, noise, **nav_kw)
            self.command_value = theta0                       # θref held until the next sample
            self._measured = self._sensors.measure(state)
        else:
            section = plant.params
            carriage_kw = _split_params(scenario, ("plant", "carriage", "params"), dict(section.params),
                                        _CarriageExtraParams)[0]
            try:
                params_c = CarriageParams(section.forward_speed_m_s, section.transversal_limit_m_s,
                                          section.control_period_s, **carriage_kw)
            except (InputError, TypeError) as error:
                raise _problem(scenario, ("plant", "carriage"), getattr(error, "message", str(error))) from None
            self.period = section.control_period_s
            self.vehicle, self.autopilot = None, None
            self.carriage = Carriage(params_c, x0, z0, surface=terrain.surface)
            self.speed = section.forward_speed_m_s
            encoder = EncoderNoise(position_std=nav.depth_noise_std_m, velocity_std=nav.speed_noise_std_m_s)
            self._encoders = WheelEncoders(encoder, np.random.default_rng(seeds["navigation"]))
            nav_kw = _split_params(scenario, ("navigation", "params"), nav_params, _CarriageFilterParams)[0]
            # A noiseless encoder would make R singular: floor its standard deviations at 0.1 mm.
            stds = (max(nav.depth_noise_std_m, 1e-4), max(nav.speed_noise_std_m_s, 1e-4))
            self.navigator = CarriageNavigator(params_c, nav.period_s, self.carriage.state,
                                               encoder_std=stds, **nav_kw)
            self.command_value = 0.0
        self.nav_enabled = nav.enabled
        self.nav_every = self._multiple(nav.period_s, ("navigation", "period_s"))
        self.ping_every = self._multiple(scenario.sonar.period_s, ("sonar", "period_s"))
        self.sonar, self.steered_index, self.motor = _make_sonar(scenario)
        self._sonar_rng = np.random.default_rng(seeds["sonar"])
        self._dropout = scenario.sonar.dropout_prob
        self._mounts = self.sonar.mount_angles_deg.copy()
        self._max_ranges = tuple(t.max_range for t in self.sonar.transducers)
        self.steps = 0
        self.duration_s, self.course_end = resolve_duration(scenario, terrain, self.speed)
        self.trace = None           # the run's Trace, for the `surface` events (build sets it)
        self.at_surface = False
        capacity = int(math.ceil(self.duration_s / self.period)) + 2
        self._rec = np.empty((capacity, 4))
        self._record()
        self.collided = False
        self.ping_filter = None     # (time, ranges, echo, valid, max ranges) -> (ranges, echo, valid): beam faults
        self.watchdog = None        # plants.watchdog.CommandWatchdog: the safe command when the pilot goes silent
        self._budget = 0.0          # path length that may be flown before the next collision check
        self._check_collision(0.0)

    # -------------------------------------------------------------------------------- time keeping

    def _multiple(self, period: float, key: tuple[str, ...]) -> int:
        ratio = period / self.period
        n = int(round(ratio))
        if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
            raise _problem(self.scenario, key, f"{period:g} s must be a whole multiple of the plant's "
                                               f"period ({self.period:g} s)")
        return n

    @property
    def time(self) -> float:
        """Virtual time of the plant's state (s): a whole number of plant periods."""
        return self.steps * self.period

    def advance_to(self, t: float) -> None:
        """Integrate every plant period ending at or before `t` (no-op once collided)."""
        while not self.collided and (self.steps + 1) * self.period <= t + _PERIOD_TOLERANCE:
            self._step()

    def _step(self) -> None:
        dt = self.period
        x_before, z_before = self.position
        if self.watchdog is not None:
            safe = self.watchdog.override(self.time, z_before)
            if safe is not None:
                self.command_value = safe
        if self.vehicle is not None:
            # The autopilot reads the attitude sensors directly (pitch gauge, rate gyro), as an inner
            # loop does; the filter's estimate serves the guidance. Without navigation: the truth.
            theta, q = (self._measured[1], self._measured[2]) if self.nav_enabled else \
                (self.vehicle.pitch, self.vehicle.state.q)
            elevator = self.autopilot.command(self.command_value, theta, q)
            self.vehicle.step(dt, elevator)
            self._measured = self._sensors.measure(self.vehicle.state)
        else:
            self.carriage.command(self.command_value)
            self.carriage.step(dt)
        if self.motor is not None:
            self.motor.advance(dt)
        self.steps += 1
        if self.steps % self.nav_every == 0:
            self._navigate()
        self._record()
        x, z = self.position
        plant = self.vehicle or self.carriage
        if plant.at_surface != self.at_surface:
            self.at_surface = plant.at_surface
            if self.trace is not None:
                self.trace.emit("surface", time=_r(self.time), x=_r(x),
                                change="reached" if self.at_surface else "left")
        self._check_collision(math.hypot(x - x_before, z - z_before))

    @property
    def course_passed(self) -> bool:
        """Whether a course run is over: the plant's x has passed `course_end` (False without one)."""
        return self.course_end is not None and self.position[0] >= self.course_end

    def _navigate(self) -> None:
        if self.vehicle is not None:
            self.navigator.predict(self.autopilot.elevator)
            self.navigator.update(self._measured)
        else:
            self.navigator.predict(self.carriage.state.vz_reference)
            self.navigator.update(self._encoders.measure(self.carriage.state))

    def _record(self) -> None:
        if self.steps >= self._rec.shape[0]:
            self._rec = np.concatenate((self._rec, np.empty_like(self._rec)))
        x, z = self.position
        self._rec[self.steps] = (self.time, x, z, self.pitch)

    def _check_collision(self, moved: float) -> None:
        """Check the clearance only when the path flown since the last check could have used up the
        margin then measured (the terrain does not move), so most steps cost no terrain query."""
        self._budget -= moved
        if self._budget > 0:
            return
        x, z = self.position
        distance = float(self.terrain.distance(x, z))
        altitude = float(self.terrain.altitude(x, z))
        margin = min(distance - self.hull_radius, altitude)
        if margin <= 0:
            self.collided = True
        self._budget = distance - self.hull_radius

    # ---------------------------------------------------------------------------------- reading it

    @property
    def position(self) -> tuple[float, float]:
        """True (x, z) (m)."""
        return (self.vehicle or self.carriage).position

    @property
    def pitch(self) -> float:
        """True pitch (rad, nose up; 0 for the carriage)."""
        return (self.vehicle or self.carriage).pitch

    def estimate(self):
        """The navigation estimate (NavigationEstimate), or the truth in that form when disabled."""
        if self.nav_enabled:
            return self.navigator.estimate
        from aop.plants.navigation import NavigationEstimate
        if self.vehicle is not None:
            s = self.vehicle.state
            return NavigationEstimate(s.x, s.z, s.theta, s.q, self.vehicle.depth_rate)
        s = self.carriage.state
        return NavigationEstimate(s.x, s.z, 0.0, 0.0, s.vz)

    def trajectory(self) -> dict[str, np.ndarray]:
        """The recorded true trajectory: arrays `t`, `x`, `z`, `pitch` (one sample per plant step)."""
        rec = self._rec[: self.steps + 1]
        return {"t": rec[:, 0].copy(), "x": rec[:, 1].copy(), "z": rec[:, 2].copy(), "pitch": rec[:, 3].copy()}

    # ------------------------------------------------------------------------------ sensors, actuators

    def ping(self) -> SonarData:
        """Fire the echo sounders at the plant's current state; the reading with the estimate."""
        mounts = self._mounts
        if self.motor is not None:
            mounts = mounts.copy()
            mounts[self.steered_index] = self.motor.angle_deg
        reading = self.sonar.ping(self.terrain, self.position, self.pitch, self._sonar_rng, mounts)
        ranges, echo, valid = reading.ranges, reading.echo, reading.valid
        drop = self._sonar_rng.random(ranges.shape[0]) < self._dropout   # one draw per beam, always
        if self._dropout > 0 and drop.any():
            ranges = np.where(drop, self._max_ranges, ranges)
            echo = echo & ~drop
        if self.ping_filter is not None:       # injected beam faults (aop.scenario.faults)
            ranges, echo, valid = self.ping_filter(self.time, np.asarray(ranges), np.asarray(echo),
                                                   np.asarray(valid), self._max_ranges)
        e = self.estimate()
        status = () if np.all(valid) else tuple(bool(v) for v in valid)
        return SonarData(self.time, tuple(ranges.tolist()), tuple(bool(v) for v in echo),
                         tuple(float(v) for v in mounts), self._max_ranges, e.x, e.z, e.theta, e.q, e.z_rate,
                         valid=status)

    def command(self, cmd: PlantCommand) -> None:
        """Hold the pilot's command: θref (vehicle) or transversal speed (carriage) from the next
        sample on; a steerable beam's target angle at once (the motor turns at its rate limit).
        Refused once the watchdog has fired (it commands the plant from then on)."""
        if self.watchdog is not None and not self.watchdog.feed(self.time):
            return
        if math.isfinite(cmd.value):
            self.command_value = float(cmd.value)
        if self.motor is not None and math.isfinite(cmd.beam_deg):
            self.motor.command(cmd.beam_deg)


@dataclass(frozen=True)
class _VehicleFilterParams:
    """The `[navigation] params` the vehicle's filter reads (process noise densities)."""

    heave_accel_std: float = 0.05
    pitch_accel_std: float = 0.02


@dataclass(frozen=True)
class _CarriageFilterParams:
    """The `[navigation] params` the carriage's filter reads."""

    accel_std: float = 0.02


@dataclass(frozen=True)
class _CarriageExtraParams:
    """The `[plant.carriage] params` beyond the schema's keys."""

    velocity_lag: float = 0.3


@dataclass(frozen=True)
class _SonarModelParams:
    """The `[sonar] params`: rays per beam and the specular miss model (plants/sonar.py)."""

    rays_per_beam: int = 7
    half_loss_incidence_deg: float = 70.0
    width_deg: float = 4.0
    floor: float = 0.0


def _grid_model(scenario: Scenario):
    """The `[mapper] params` as the grid's log-odds model (plants/grid.py `LogOddsModel` or
    `EvidenceModel`), or None (the mode's defaults)."""
    from aop.plants.grid import EvidenceModel, LogOddsModel

    m = scenario.mapper
    params = dict(m.params)
    model = {"logodds": LogOddsModel, "evidence": EvidenceModel}.get(m.mode)
    if model is None:
        if params:
            raise _problem(scenario, ("mapper", "params"), "the ideal sensor of eq. 20 takes no parameters")
        return None
    return model(**_split_params(scenario, ("mapper", "params"), params, model)[0])


def _make_sonar(scenario: Scenario) -> tuple[SonarArray, int, TransducerMotor | None]:
    """The echo sounders in the scenario's beam order, the index of the steerable one (−1) and its motor."""
    section = scenario.sonar
    extra = _split_params(scenario, ("sonar", "params"), dict(section.params), _SonarModelParams)[0]
    model = _SonarModelParams(**extra)
    steering = section.steering
    steered = section.beams_deg.index(steering.beam_deg) if steering is not None else -1
    transducers = tuple(Transducer(f"b{index}", float(angle), section.half_width_deg, section.max_range_m,
                                   section.noise_std_m, steerable=index == steered)
                        for index, angle in enumerate(section.beams_deg))
    try:
        miss = SpecularMissModel(model.half_loss_incidence_deg, model.width_deg, model.floor)
        array = SonarArray(transducers, int(model.rays_per_beam), miss)
    except ValueError as error:
        raise _problem(scenario, ("sonar", "params"), str(error)) from None
    motor = None
    if steering is not None:
        motor = TransducerMotor(steering.beam_deg, steering.rate_deg_s, steering.min_deg, steering.max_deg)
    return array, steered, motor


# ------------------------------------------------------------------------------------------- agents

# Agents consuming the sonar data tick a little after its producer, so that each guidance sample
# works on the ping of its own instant rather than the one before (s after t = 0).
START_PHASE_S = {"sonar": 0.005, "pilot": 0.01}


def load_programs(scenario: Scenario) -> dict[str, tuple[Any, list[str]]]:
    """Parse and check every agent program together; {agent name: (ast.Agent, source lines)}.

    Raises aop.lang's DiagnosticError with every error of every file (warnings are ignored here).
    """
    from aop.lang import check_files
    from aop.lang.diagnostics import DiagnosticError

    paths = list(dict.fromkeys(str(agent.program) for agent in scenario.agents.values()))
    programs, diagnostics = check_files(paths, scenario.limits.program_bytes)
    errors = [d for d in diagnostics if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    by_name = {}
    for program in programs:
        for agent in program.agents:
            by_name[agent.name] = agent
    out = {}
    for name, spec in scenario.agents.items():
        agent = by_name.get(name)
        if agent is None:
            declared = [a.name for p in programs for a in p.agents if a.span.file == str(spec.program)]
            if len(declared) != 1:
                raise _problem(scenario, ("agents", name, "program"),
                               f"{spec.program} defines no agent named {name!r}")
            agent = by_name[declared[0]]
        lines = Path(agent.span.file).read_text(encoding="utf-8").splitlines()
        out[name] = (agent, lines)
    return out


def _check_send_targets(scenario: Scenario, programs: dict[str, tuple[Any, list[str]]], known: set[str]) -> None:
    """Every agent a program sends to by name is one the scenario runs: else a DiagnosticError at the
    send (the runtime would refuse the system only when wiring it)."""
    from aop.lang import ast
    from aop.lang.diagnostics import DiagnosticError, diagnostic

    errors = []
    for name, (agent, lines) in programs.items():
        stack: list = [m.body for m in agent.macros] + [o.action for o in agent.commitments]
        stack += [o.action for r in agent.rules for o in r.commitments]
        while stack:
            node = stack.pop()
            if isinstance(node, ast.Send):
                if isinstance(node.to, ast.Symbol) and node.to.name not in known:
                    errors.append(diagnostic(
                        "error", f"agent {name!r} sends to {node.to.name!r}, which the scenario "
                                 f"{scenario.name!r} does not run (agents: {', '.join(scenario.agents)})",
                        node.to.span, lines))
                if node.kind != "INFORM":
                    stack.append(node.content)
            elif isinstance(node, ast.Refrain):
                stack.append(node.action)
            elif isinstance(node, (ast.Choice, ast.Else)):
                stack.extend(node.alternatives)
            elif isinstance(node, ast.Seq):
                stack.extend(node.steps)
    if errors:
        raise DiagnosticError(errors)


def guidance_params(scenario: Scenario, layout: Any, speed: float, trim_pitch: float):
    """The laws' GuidanceParams from `[guidance]` (agents/guidance.py). Eq. 18's lim2 and lim3
    belong to the intermediate beams in increasing angle (Fig. 3's 30° and 60°; the tank's 45° beam
    has lim2 alone); a beam without one gets lim = 1.5·z0/cos a. A limit for a beam the sonar does
    not have is an error, not silently dropped."""
    from aop.agents.guidance import GuidanceParams

    g = scenario.guidance
    extra = {k: v for k, v in g.params.items() if k != "law"}
    middle = [layout.nominal_deg[i] for i in layout.middle]
    values: dict[str, Any] = dict(z0=g.z0_m, preview=g.lambda_m, k_below=g.k, kp=g.kp, kd=g.kd,
                                  survey_range=g.limit_survey_m, collision_range=g.limit_collision_m,
                                  trim_pitch=trim_pitch)
    given = (g.lim2_m, g.lim3_m)
    for i, lim in enumerate(given):
        if lim is not None and i >= len(middle):
            beams = ", ".join(f"{a:g}°" for a in middle) or "none"
            raise _problem(scenario, ("guidance", f"lim{i + 2}_m"),
                           f"the sonar has {len(middle)} intermediate beam(s) ({beams}): lim{i + 2} of eq. 18 "
                           "has no beam to apply to; remove it")
    if any(lim is not None for lim in given):
        values["lims"] = given[:len(middle)]
    if g.max_pitch_step_deg is not None:
        values["max_pitch_step"] = math.radians(g.max_pitch_step_deg)
    if scenario.plant.kind == "carriage":
        limit = scenario.plant.params.transversal_limit_m_s
        values.update(max_speed=limit, pitch_limit=math.atan(limit / speed))
    values.update(extra)
    try:
        return GuidanceParams(**values)
    except (TypeError, ValueError) as error:
        raise _problem(scenario, ("guidance", "params"), str(error)) from None


def _import_module(scenario: Scenario, name: str) -> Any:
    module = scenario.agents[name].module
    if module is None:
        return None
    refusal = trust.module_refusal(module)   # a scenario file never makes us import what it likes
    if refusal is not None:
        raise _problem(scenario, ("agents", name, "module"), refusal)
    try:
        loaded = importlib.import_module(module)
    except (ImportError, SyntaxError) as error:
        raise _problem(scenario, ("agents", name, "module"), f"cannot import {module!r}: {error}") from None
    try:
        registry_of(loaded, name)
    except ValueError as error:
        raise _problem(scenario, ("agents", name, "module"), str(error)) from None
    return loaded


@dataclass
class BuiltSystem:
    """A scenario wired on a kernel, ready for `kernel.run`: the parts a runner or a notebook reads."""

    scenario: Scenario
    kernel: Any
    system: Any
    world: World
    terrain: Terrain
    environments: dict[str, Any]
    sample_every: int
    faults: Any = None          # the FaultInjector (aop.scenario.faults): its summary() is the run's faults

    @property
    def duration_s(self) -> float:
        """How long the run may last (s): `duration_s`, or a course run's hard cap."""
        return self.world.duration_s

    @property
    def pilot(self) -> Any:
        """The pilot's environment (its state log and working memory), or None."""
        return self.environments.get("pilot")


def build(scenario: Scenario, trace: Any = None, faults: Sequence[str] = (), schedule: Any = None) -> BuiltSystem:
    """Wire `scenario` on a new kernel (with `trace`, a Trace or None) and return it, not yet run.

    `faults`: fault specs to inject besides the scenario's [[faults]] (the command line's --fault;
    aop.scenario.faults has the grammar); the injector is `BuiltSystem.faults`. `schedule`: an
    aop.verify.control.Controller taking every READY, OR and drop decision (docs/verification.md).
    Raises InputError (terrain CSV), aop.lang DiagnosticError (.aop programs), RunInputError
    (a scenario value the models reject), FaultSpecError (a bad fault spec) — all bad input, each located.
    """
    from aop.agents.cooperative import BeamLayout, TerrainFollowingPilot
    from aop.agents.mapper import MapperEnvironment
    from aop.agents.pilot import PilotEnvironment
    from aop.agents.sonar import SonarEnvironment
    from aop.plants.grid import OccupancyGrid
    from aop.plants.vehicle import trim_condition
    from aop.runtime import HIGH, Kernel, after, halt
    from aop.runtime.system import AgentSpec as RuntimeAgentSpec, System

    from aop.scenario.faults import FaultInjector, check_faults

    fault_list = check_faults(scenario, faults)
    if "sonar" not in scenario.agents:          # the world clock INFORMs it of every ping
        raise _problem(scenario, ("agents",), "the echo sounders need an agent named 'sonar' to read them")
    if unread := trust.data_file_problems(scenario):   # files that are not what they claim stay unread
        raise RunInputError(unread)
    programs = load_programs(scenario)
    # the sonar operator's program always INFORMs the mapper: a scenario without one gets a port
    _check_send_targets(scenario, programs, set(scenario.agents) | {"plant", "mapper"})
    modules = {name: _import_module(scenario, name) for name in scenario.agents}
    seeds = derive_seeds(scenario.seed)
    terrain = make_terrain(scenario, seeds["terrain"])
    world = World(scenario, terrain, seeds)
    kernel = Kernel(network_of(scenario), trace=trace, **({} if schedule is None else {"schedule": schedule}))
    plant_node = "plant" if scenario.plant.transputer is not None else None

    environments: dict[str, Any] = {}
    command_channel = None
    # the sonar operator gates the echoes of the known ceiling (agents/sonar.py)
    nav = scenario.navigation
    environments["sonar"] = SonarEnvironment(
        "solid" if terrain.ceiling_solid else "surface", terrain.ceiling,
        np.radians([t.half_width_deg for t in world.sonar.transducers]), nav.depth_noise_std_m,
        math.radians(nav.pitch_noise_std_deg), scenario.sonar.noise_std_m)
    if "pilot" in scenario.agents:
        try:
            layout = BeamLayout.from_angles(scenario.sonar.beams_deg)
        except ValueError as error:
            raise _problem(scenario, ("sonar",), str(error)) from None
        trim = trim_condition(world.vehicle.params).theta if world.vehicle is not None else 0.0
        params = guidance_params(scenario, layout, world.speed, trim)
        mode = scenario.guidance.mode
        law = mode if mode != "cooperative" else str(
            scenario.guidance.params.get("law", "pursuit" if world.kind == "vehicle" else "tf1"))
        if law not in ("tf1", "pursuit"):
            raise _problem(scenario, ("guidance", "params", "law"), f"unknown law {law!r}; use 'tf1' or 'pursuit'")
        laws = TerrainFollowingPilot(params, layout, law=law, platform=world.kind, speed=world.speed)
        command_channel = kernel.channel("pilot->plant.command", src="pilot" if plant_node else None,
                                         dst=plant_node)
        steering = scenario.sonar.steering
        environments["pilot"] = PilotEnvironment(
            laws, mode == "cooperative", command_channel, PlantCommand,
            steerable=steering is not None and world.steered_index == layout.forward,
            beam_limits_deg=(steering.min_deg, steering.max_deg) if steering is not None else (0.0, 180.0),
            **({"stale_s": scenario.agents["pilot"].stale_s} if scenario.agents["pilot"].stale_s is not None else {}))
    if "mapper" in scenario.agents:
        m = scenario.mapper
        grid = OccupancyGrid(m.cells, m.cell_m, mode=m.mode, log_odds=_grid_model(scenario))
        side = m.cells * m.cell_m
        x, z = world.position
        grid.scroll_to((x - 0.3 * side, z - 0.35 * side))
        half_widths = np.radians([t.half_width_deg for t in world.sonar.transducers])
        environments["mapper"] = MapperEnvironment(grid, m.window_cells, half_widths)

    specs = []
    for name, spec in scenario.agents.items():
        agent, lines = programs[name]
        specs.append(RuntimeAgentSpec(agent, modules[name], processor=name, environment=environments.get(name),
                                      name=name, period=spec.period_s, start=START_PHASE_S.get(name, 0.0),
                                      lines=lines))
    # The sonar operator's program always INFORMs the mapper (section 5); a scenario without one
    # (tf1, pursuit) gets a passive port of that name that takes the messages and reads none.
    externals = ["plant"] + [name for name in ("mapper",) if name not in scenario.agents]
    try:
        system = System(kernel, specs, externals=externals, seed=seeds["agents"],
                        **({} if schedule is None else {"choice": schedule}))
    except RuntimeModelError as error:          # a wiring the checks above did not foresee: still bad input
        raise _problem(scenario, ("agents",), str(error)) from None
    port = system.external("plant")
    pilot_period = scenario.agents["pilot"].period_s or programs["pilot"][0].period.value \
        if "pilot" in scenario.agents else world.period * world.ping_every
    sample_every = max(1, int(round(float(pilot_period) / world.period)))
    pilot_env = environments.get("pilot")

    world.trace = kernel.trace

    def world_clock():
        """The sea: advance the plant every period, ping at the sonar period, sample, stop at a
        collision or at the end of a course."""
        k = 0
        while True:
            world.advance_to(kernel.now)
            if world.collided:
                x, z = world.position
                if kernel.trace is not None:
                    kernel.trace.emit("collision", x=_r(x), z=_r(z))
                yield halt("collision")
                return
            if world.course_passed:
                yield halt("course")
                return
            if k % world.ping_every == 0:
                yield from port.inform("sonar", "ping", world.ping())
            if k % sample_every == 0 and kernel.trace is not None:
                x, z = world.position
                kernel.trace.emit("sample", x=_r(x), z=_r(z), pitch_deg=_r(math.degrees(world.pitch)),
                                  altitude=_r(float(terrain.altitude(x, z))), command=_r(world.command_value),
                                  state=pilot_env.state if pilot_env is not None else None)
            k += 1
            yield after(k * world.period)

    def actuator_driver():
        """On the plant's transputer: apply each command from the pilot as it arrives."""
        while True:
            cmd = yield command_channel.read()
            world.advance_to(kernel.now)
            world.command(cmd)

    if scenario.plant.watchdog_s > 0 and command_channel is not None:
        world.watchdog = _make_watchdog(scenario, world, kernel.trace)
    kernel.spawn(world_clock(), "world")
    if command_channel is not None:
        kernel.spawn(actuator_driver(), "plant.actuators", processor=plant_node, priority=HIGH, daemon=True)
    _set_cpu_budgets(scenario, system)
    built = BuiltSystem(scenario, kernel, system, world, terrain, environments, sample_every)
    built.faults = FaultInjector(built, fault_list, seeds["faults"], schedule)
    built.faults.install()
    return built


def _make_watchdog(scenario: Scenario, world: World, trace: Any) -> Any:
    """The plant's command watchdog (plants/watchdog.py) with the scenario's `plant.watchdog_s`:
    the vehicle climbs from its trim pitch, the carriage retreats at its transversal limit."""
    from aop.plants.vehicle import trim_condition
    from aop.plants.watchdog import WALL_STANDOFF_M, CommandWatchdog

    terrain = world.terrain
    # the sea surface (z = 0), or short of a solid ceiling (the tank's far wall)
    safe_z = terrain.ceiling + WALL_STANDOFF_M if terrain.ceiling_solid and terrain.ceiling is not None else 0.0
    emit = trace.emit if trace is not None else None
    if world.vehicle is not None:
        return CommandWatchdog("vehicle", scenario.plant.watchdog_s, safe_z=safe_z, emit=emit,
                               trim_rad=trim_condition(world.vehicle.params).theta)
    return CommandWatchdog("carriage", scenario.plant.watchdog_s, safe_z=safe_z, emit=emit,
                           retreat_speed=world.carriage.params.max_transversal_speed)


DEFAULT_CPU_BUDGET_PERIODS = 10.0
"""An agent's default runaway budget: one primitive action may charge this many of the agent's
tick periods of virtual CPU (docs/faults.md)."""


def _set_cpu_budgets(scenario: Scenario, system: Any) -> None:
    """Each agent's runaway budget: `[agents.NAME] cpu_budget_s`, else DEFAULT_CPU_BUDGET_PERIODS periods;
    and its mail box and tick-work bounds from `[limits]`."""
    for name, agent in system.agents.items():
        agent.port.capacity = scenario.limits.mailbox_messages
        agent.interp.work_limit = scenario.limits.tick_work
        spec = scenario.agents.get(name)
        budget = getattr(spec, "cpu_budget_s", None) if spec is not None else None
        agent.cpu_budget_s = budget if budget is not None else DEFAULT_CPU_BUDGET_PERIODS * agent.period
