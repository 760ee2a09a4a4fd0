"""The vehicle's physical limits: the sea surface holds it, and a state outside the model's envelope
stops it with VehicleDiverged instead of numbers that mean nothing (plants/vehicle.py)."""

import math

import numpy as np
import pytest

from aop.plants.autopilot import AutopilotGains, PitchAutopilot
from aop.plants.vehicle import (Z, Vehicle, VehicleDiverged, VehicleParams, VehicleState,
                                envelope_violation, limit_elevator, step_states)


def fly(vehicle: Vehicle, theta_ref: float, seconds: float) -> list[tuple[float, bool]]:
    """Hold `theta_ref` under eq. 19 for `seconds`; (z, at_surface) after each 0.1 s step."""
    pilot = PitchAutopilot(AutopilotGains().for_vehicle(vehicle.params))
    out = []
    for _ in range(int(round(seconds / 0.1))):
        s = vehicle.state
        vehicle.step(0.1, pilot.command(theta_ref, s.theta, s.q))
        out.append((vehicle.position[1], vehicle.at_surface))
    return out


def test_a_climbing_vehicle_floats_at_the_surface_then_leaves_it_nose_down():
    vehicle = Vehicle(VehicleParams(), VehicleState(z=3.0), surface=0.0)
    climb = fly(vehicle, math.radians(15), 20.0)
    depths = [z for z, _ in climb]
    assert min(depths) == 0.0                          # held exactly at the surface, never above
    first = next(i for i, (_, at) in enumerate(climb) if at)
    assert all(at and z == 0.0 for z, at in climb[first:])   # still pitched up: it stays there
    assert vehicle.depth_rate == 0.0                   # no vertical velocity at the surface
    assert vehicle.state.theta > math.radians(10)      # the attitude still follows the autopilot
    x_before = vehicle.position[0]
    dive = fly(vehicle, math.radians(-10), 10.0)
    assert vehicle.position[0] > x_before              # it slid along the surface, and on
    assert not dive[-1][1] and dive[-1][0] > 0.5       # nose down: it left the surface and dived
    assert vehicle.depth_rate > 0


def test_without_a_surface_the_same_climb_goes_above_zero():
    vehicle = Vehicle(VehicleParams(), VehicleState(z=3.0))
    assert min(z for z, _ in fly(vehicle, math.radians(15), 20.0)) < -3.0


def test_surface_step_is_bit_for_bit_the_array_function():
    params = VehicleParams()
    rng = np.random.default_rng(3)
    for _ in range(50):
        start = VehicleState(0.0, float(rng.uniform(0.0, 0.3)), float(rng.normal(0, 0.2)),
                             float(rng.normal(0, 0.1)), float(rng.normal(0, 0.1)))
        vehicle = Vehicle(params, start, surface=0.0)
        elevator, state = vehicle.elevator, start.as_array()
        for _ in range(10):
            command = float(rng.normal(0, 0.2))
            vehicle.step(0.1, command)
            elevator = float(limit_elevator(params, elevator, command, 0.1))
            state = step_states(params, state, elevator, 0.1, surface=0.0)[0]
            assert vehicle._state.tolist() == state.tolist()
            assert vehicle.at_surface == (state[Z] <= 0.0)
            assert state[Z] >= 0.0


def test_a_vehicle_cannot_start_above_the_surface():
    with pytest.raises(ValueError, match="above the sea surface"):
        Vehicle(VehicleParams(), VehicleState(z=-1.0), surface=0.0)


def test_the_issue_case_near_vertical_start_stops_with_a_clear_error():
    # pitch_deg = 89.9999 once made the linear model run away to pitch 129 398°
    vehicle = Vehicle(VehicleParams(), VehicleState(z=50.0, theta=math.radians(89.9999)), surface=0.0)
    with pytest.raises(VehicleDiverged) as caught:
        fly(vehicle, math.radians(30), 60.0)
    error = caught.value
    assert "envelope" in str(error) and ("angle of attack" in error.reason or "pitch" in error.reason)
    assert 0 < error.time < 10
    # the vehicle is left at its last state inside the envelope
    assert envelope_violation(vehicle.params, vehicle._state) is None
    assert abs(vehicle.pitch) <= math.radians(90)


@pytest.mark.parametrize("state, words", [
    ((0, 5, math.radians(91), 0, 0), "pitch 91.0°"),
    ((0, 5, 0.0, 1.0, 0), "angle of attack 33.7°"),      # w = 1 m/s at U = 1.5 m/s
    ((0, 5, 0.0, math.nan, 0), "not finite"),
])
def test_envelope_violations_are_named(state, words):
    assert words in envelope_violation(VehicleParams(), np.array(state, dtype=float))


def test_envelope_holds_normal_flight():
    assert envelope_violation(VehicleParams(), np.array([0, 5, math.radians(30), 0.2, 0.3])) is None
