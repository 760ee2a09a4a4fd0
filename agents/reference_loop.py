"""A plain-Python closed loop, no kernel: terrain + echo sounders + vehicle-with-autopilot or carriage
+ occupancy grid + one of the reference pilots, stepped at the paper's sampling periods.

Timing. Vehicle: the autopilot (eq. 19) and the plant step every 0.1 s; the sonar pings, the grid
is updated and the guidance decides every `guidance_period` (default 0.4 s, the pilot's interval of
§7, also the bundled simulations'). Carriage: guidance every 0.4 s, carriage control every 0.1 s (§7).
The pilot sees the **true** state (no navigation filter): this loop is the yardstick of the laws, so
that differences with the full system come from the agents and the network, not from estimation.
The grid scrolls to keep the vehicle 30 % from its rear edge and 35 % from its top.
A run stops at the first plant step whose clearance (signed distance to bed or obstacle) is at
most `hull_radius` (0.3 m, the scenarios' default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from aop.plants.autopilot import AutopilotGains, PitchAutopilot
from aop.plants.carriage import Carriage, CarriageParams
from aop.plants.grid import OccupancyGrid
from aop.plants.sonar import SonarArray, TransducerMotor, auv_array, tank_array
from aop.plants.terrain import Terrain
from aop.plants.vehicle import Vehicle, VehicleParams, VehicleState
from aop.scenario import metrics

from . import guidance
from .cooperative import BeamLayout, CooperativePilot, Percept, TerrainFollowingPilot

Mode = Literal["tf1", "pursuit", "cooperative"]
PlantKind = Literal["vehicle", "carriage"]


@dataclass(frozen=True)
class Trajectory:
    """A recorded run, one row per plant step (0.1 s), guidance outputs held between samples.

    t, x, z (m), theta (rad), q (rad/s); command: θref (rad) for the vehicle, transversal speed
    (m/s) for the carriage; state (str) and symbol (int, at guidance samples, 0 elsewhere); asked
    (the mapper was asked at this step); ranges (N, B) of the last ping; beam_deg: the steerable
    beam's actual angle (NaN without one); collided / collision_time from the stop test.
    """

    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    theta: np.ndarray
    q: np.ndarray
    command: np.ndarray
    state: np.ndarray
    symbol: np.ndarray
    asked: np.ndarray
    ranges: np.ndarray
    beam_deg: np.ndarray
    collided: bool
    collision_time: float | None
    plant: str
    mode: str

    def state_log(self) -> tuple[list[str], np.ndarray]:
        """(states, entry times) of each maneuver-state change, for `metrics.state_time`."""
        change = np.concatenate(([True], self.state[1:] != self.state[:-1]))
        return list(self.state[change]), self.t[change]

    def summary(self, terrain: Terrain, z0: float, hull_radius: float = 0.3) -> dict[str, object]:
        """aop.scenario.metrics.summarize over this run (truth)."""
        states, times = self.state_log()
        return metrics.summarize(self.t, self.x, self.z, self.theta, altitude=terrain.altitude,
                                 distance=terrain.distance, reference_altitude_m=z0, states=states,
                                 state_times=times, hull_radius_m=hull_radius)


def default_params(plant: PlantKind) -> guidance.GuidanceParams:
    """The simulation's parameters for the vehicle, the tank's (survey 5 m, collision 3 m) else."""
    return guidance.simulation() if plant == "vehicle" else guidance.tank()


def run_reference(terrain: Terrain, mode: Mode, plant: PlantKind = "vehicle",
                  sonar: SonarArray | None = None, duration: float = 120.0, seed: int = 0,
                  params: guidance.GuidanceParams | None = None, law: str | None = None,
                  vehicle_params: VehicleParams | None = None, gains: AutopilotGains | None = None,
                  carriage_params: CarriageParams | None = None, start_x: float = 0.0,
                  start_altitude: float | None = None, guidance_period: float = 0.4,
                  grid_cells: int = 500, grid_cell: float | None = None, window_cells: int = 50,
                  hull_radius: float = 0.3, motor: TransducerMotor | None = None) -> Trajectory:
    """Fly `mode` over `terrain` for `duration` s and return the trajectory.

    mode: "tf1" (§4.1), "pursuit" (§4.2) or "cooperative" (§4.3, whose terrain-following law is
    `law`: default pursuit for the vehicle, tf1 for the carriage — the tank experiments used the first
    version). plant: "vehicle" (default sonar `auv_array()`, U = 1 m/s) or "carriage" (default
    `tank_array(2)`). params: default `default_params(plant)`. The start is `start_altitude`
    (default z0) above the shallowest solid surface at `start_x`, level. Every random draw (sonar
    noise and echo losses) comes from `numpy.random.default_rng(seed)`. A steerable forward
    transducer is driven by `motor` (default a TransducerMotor at 90°, 20°/s, travel 90°–160°).
    """
    if mode not in ("tf1", "pursuit", "cooperative") or plant not in ("vehicle", "carriage"):
        raise ValueError("mode must be tf1, pursuit or cooperative; plant vehicle or carriage")
    params = params or default_params(plant)
    sonar = sonar or (auv_array() if plant == "vehicle" else tank_array(2))
    rng = np.random.default_rng(seed)
    layout = BeamLayout.from_angles(sonar.mount_angles_deg)
    steerable = sonar.transducers[layout.forward].steerable
    if steerable and motor is None:
        motor = TransducerMotor(angle_deg=90.0, rate_limit_deg_s=20.0, min_angle_deg=90.0, max_angle_deg=160.0)
    dt = 0.1
    per_guidance = int(round(guidance_period / dt))
    if per_guidance < 1 or abs(per_guidance * dt - guidance_period) > 1e-9:
        raise ValueError("guidance_period must be a whole multiple of 0.1 s")

    altitude = params.z0 if start_altitude is None else start_altitude
    z_start = float(terrain.top_depth(np.array([start_x]))[0]) - altitude
    if plant == "vehicle":
        vehicle_params = vehicle_params or VehicleParams(surge_speed=1.0)
        body = Vehicle(vehicle_params, VehicleState(x=start_x, z=z_start))
        autopilot = PitchAutopilot((gains or AutopilotGains()).for_vehicle(vehicle_params))
        speed = vehicle_params.surge_speed
    else:
        body = Carriage(carriage_params, x=start_x, z=z_start)
        autopilot = None
        speed = body.params.forward_speed
    law = law or ("pursuit" if plant == "vehicle" else "tf1")
    cell = grid_cell or (0.2 if plant == "vehicle" else 0.1)
    grid = OccupancyGrid(grid_cells, cell)
    side = grid_cells * cell

    def keep_on_grid(x: float, z: float) -> None:
        x0, z0 = grid.origin
        if abs(x - (x0 + 0.3 * side)) > 0.1 * side or abs(z - (z0 + 0.35 * side)) > 0.1 * side:
            grid.scroll_to((x - 0.3 * side, z - 0.35 * side))

    keep_on_grid(start_x, z_start)
    if mode == "cooperative":
        pilot = CooperativePilot(params, layout, lambda origin: grid.window_search(origin, size=window_cells),
                                 law=law, platform=plant, speed=speed, steerable=steerable,
                                 beam_limits_deg=(motor.min_angle_deg, motor.max_angle_deg) if motor else (90.0, 160.0))
    else:
        pilot = TerrainFollowingPilot(params, layout, law=mode, platform=plant, speed=speed)

    steps = int(round(duration / dt))
    rows = []
    command = 0.0
    state, symbol, asked = pilot.state, 0, False
    ranges = np.full(len(sonar.transducers), np.nan)
    collided, when = False, None
    for k in range(steps + 1):
        x, z = body.position
        theta = body.pitch
        pitch_rate = body.state.q if plant == "vehicle" else 0.0
        sampled = k % per_guidance == 0
        symbol, asked = 0, False
        if sampled:
            mounts = sonar.mount_angles_deg.copy()
            if motor is not None:
                mounts[layout.forward] = motor.angle_deg
            reading = sonar.ping(terrain, (x, z), theta, rng, mounts)
            keep_on_grid(x, z)
            grid.update_reading((x, z), reading, sonar)
            ranges = reading.ranges
            out = pilot.step(Percept(x, z, theta, body.depth_rate, reading.ranges, reading.echo, mounts))
            state, symbol, asked = out.state, out.symbol, out.asked_mapper
            # The same bound on θref's change per sample as the AOP pilot's (guidance.limit_pitch_step).
            command = (guidance.limit_pitch_step(None if k == 0 else command, out.angle, params.max_pitch_step)
                       if plant == "vehicle" else out.speed)
            if motor is not None and out.beam_command_deg is not None:
                motor.command(out.beam_command_deg)
        beam = motor.angle_deg if motor is not None else math.nan
        rows.append((k * dt, x, z, theta, pitch_rate, command, symbol, asked, beam, state, ranges))
        if float(terrain.clearance(x, z)) <= hull_radius:
            collided, when = True, k * dt
            break
        if k == steps:
            break
        if plant == "vehicle":
            body.step(dt, autopilot.command(command, theta, pitch_rate))
        else:
            body.command(command)
            body.step(dt)
        if motor is not None:
            motor.advance(dt)

    numeric = np.array([r[:9] for r in rows], dtype=float)
    return Trajectory(t=numeric[:, 0], x=numeric[:, 1], z=numeric[:, 2], theta=numeric[:, 3],
                      q=numeric[:, 4], command=numeric[:, 5], symbol=numeric[:, 6].astype(int),
                      asked=numeric[:, 7].astype(bool), beam_deg=numeric[:, 8],
                      state=np.array([r[9] for r in rows]), ranges=np.array([r[10] for r in rows]),
                      collided=collided, collision_time=when, plant=plant, mode=mode)


# ------------------------------------------------------------------------- terrains of our own

def flat(depth: float = 60.0, length: float = 2000.0) -> Terrain:
    """A flat bed at `depth` (m)."""
    return Terrain(np.array([0.0, length]), np.array([depth, depth]), ceiling=0.0, name="flat")


def step(at: float = 100.0, depth: float = 60.0, height: float = 15.0, run: float = 2.0,
         length: float = 2000.0) -> Terrain:
    """A flat bed with one rising step of `height` (m) over a horizontal `run` (m) at x = `at`."""
    x = np.array([0.0, at, at + run, length])
    return Terrain(x, np.array([depth, depth, depth - height, depth - height]), ceiling=0.0, name="step")


def ramp(start: float = 80.0, depth: float = 60.0, slope_deg: float = 20.0, height: float = 25.0,
         length: float = 2000.0) -> Terrain:
    """A flat bed, then a ramp rising `height` (m) at `slope_deg`, then flat again."""
    end = start + height / math.tan(math.radians(slope_deg))
    x = np.array([0.0, start, end, length])
    return Terrain(x, np.array([depth, depth, depth - height, depth - height]), ceiling=0.0, name="ramp")


def sinusoid(depth: float = 60.0, amplitude: float = 5.0, wavelength: float = 150.0,
             length: float = 2000.0, spacing: float = 2.0) -> Terrain:
    """A sinusoidal bed of `amplitude` (m) and `wavelength` (m) about `depth`."""
    x = np.arange(0.0, length + spacing, spacing)
    return Terrain(x, depth + amplitude * np.sin(2 * np.pi * x / wavelength), ceiling=0.0, name="sinusoid")
