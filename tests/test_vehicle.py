"""The vehicle: exact step response against an independent reference, signs, limits, batching."""

import math

import numpy as np
import pytest

from aop.plants.errors import InputError
from aop.plants.vehicle import (THETA, W, Z, Vehicle, VehicleParams, VehicleState, depth_rate,
                                limit_elevator, linear_model, matrix_exponential, step_states,
                                trim_condition, zoh_discretise)


def rk4_reference(params, elevator, duration, dt=1e-3):
    """Fine-step RK4 of the full model (linear dynamics + nonlinear kinematics), state (x, z, θ, w, q)."""
    a, b, d = linear_model(params).dynamics
    u = params.surge_speed

    def f(s):
        x, z, theta, w, q = s
        dyn = a @ np.array([w, q, theta]) + b * elevator + d
        return np.array([u * math.cos(theta) + w * math.sin(theta),
                         -u * math.sin(theta) + w * math.cos(theta), dyn[2], dyn[0], dyn[1]])

    s = np.zeros(5)
    for _ in range(int(round(duration / dt))):
        k1 = f(s); k2 = f(s + dt / 2 * k1); k3 = f(s + dt / 2 * k2); k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def test_matrix_exponential_matches_rotation_and_series():
    angle = 7.4
    gen = np.array([[0.0, -angle], [angle, 0.0]])
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    assert np.allclose(matrix_exponential(gen), rot, atol=1e-13)
    small = np.array([[0.1, 0.2, 0.0], [-0.3, 0.05, 0.1], [0.0, 0.2, -0.1]])
    series = sum(np.linalg.matrix_power(small, k) / math.factorial(k) for k in range(25))
    assert np.allclose(matrix_exponential(small), series, atol=1e-15)


def test_zoh_of_integrator_is_exact():
    phi, gamma = zoh_discretise(np.array([[0.0]]), np.array([1.0]), 0.3)
    assert phi[0, 0] == pytest.approx(1.0) and gamma[0] == pytest.approx(0.3)


def test_elevator_step_matches_fine_rk4_reference():
    params = VehicleParams()
    vehicle = Vehicle(params)
    elevator = math.radians(2.0)
    vehicle.elevator = elevator          # a step already at its value: no servo transient
    for _ in range(60):
        vehicle.step(0.05, elevator)
    reference = rk4_reference(params, elevator, 3.0)
    assert np.allclose(vehicle.state.as_array(), reference, rtol=1e-8, atol=1e-9)


def test_linear_part_is_exact_zoh_whatever_the_step():
    params = VehicleParams()
    a, b, d = linear_model(params).dynamics
    start = np.array([0.0, 3.0, 0.05, 0.1, -0.02])
    coarse = step_states(params, start, 0.1, 1.0)[0]
    fine = start[None, :]
    for _ in range(100):
        fine = step_states(params, fine, 0.1, 0.01)
    assert np.allclose(coarse[[W, 4, THETA]], fine[0, [W, 4, THETA]], atol=1e-12)
    expected = matrix_exponential(a * 1.0) @ start[[W, 4, THETA]] + np.linalg.solve(
        a, (matrix_exponential(a) - np.eye(3)) @ (b * 0.1 + d))
    assert np.allclose(coarse[[W, 4, THETA]], expected, atol=1e-12)


def test_model_uses_prestero_coefficients_and_nose_up_elevator():
    model = linear_model(VehicleParams())
    # Nose-up elevator: positive pitch acceleration (and a downward tail force, i.e. +w).
    assert model.b[1] > 0 and model.b[0] > 0
    # Hydrostatic restoring: a nose-up pitch gives a nose-down moment.
    assert model.a[1, 2] < 0
    assert model.a[3, 0] == 1.0 and model.a[3, 2] == -1.5


def test_nose_up_pitch_reduces_depth_and_nose_down_increases_it():
    params = VehicleParams()
    up = step_states(params, np.array([0, 10.0, math.radians(10), 0, 0]), 0.0, 0.1)[0]
    down = step_states(params, np.array([0, 10.0, math.radians(-10), 0, 0]), 0.0, 0.1)[0]
    assert up[Z] < 10.0 < down[Z]
    assert depth_rate(params, np.array([0, 0, 0.1, 0, 0]))[0] == pytest.approx(-1.5 * math.sin(0.1))
    # Positive heave (towards the belly) at level pitch moves the vehicle down.
    assert step_states(params, np.array([0, 0, 0, 0.2, 0]), 0.0, 0.01)[0][Z] > 0


def test_elevator_saturates_and_is_rate_limited():
    params = VehicleParams()
    vehicle = Vehicle(params)
    vehicle.step(0.1, math.radians(80))
    assert vehicle.elevator == pytest.approx(params.elevator_rate_limit * 0.1)
    for _ in range(6):    # 60°/s reaches 25° in 5 steps; longer, the open-loop pitch leaves the envelope
        vehicle.step(0.1, math.radians(80))
        assert abs(vehicle.elevator) <= params.elevator_limit + 1e-15
    assert vehicle.elevator == pytest.approx(params.elevator_limit)
    moved = limit_elevator(params, np.array([0.0, 0.1]), np.array([-1.0, 0.1]), 0.05)
    assert np.allclose(moved, [-params.elevator_rate_limit * 0.05, 0.1])


def test_batched_step_equals_single_steps():
    params = VehicleParams()
    rng = np.random.default_rng(7)
    states = rng.normal(0, 0.1, size=(8, 5))
    elevators = rng.uniform(-0.2, 0.2, size=8)
    batch = step_states(params, states, elevators, 0.05)
    for i in range(8):
        assert np.array_equal(batch[i], step_states(params, states[i], elevators[i], 0.05)[0])


def test_trim_is_zero_for_neutral_buoyancy_and_holds_depth_otherwise():
    assert trim_condition(VehicleParams()).theta == 0.0
    params = VehicleParams(buoyancy_excess=3.0)
    trim = trim_condition(params)
    assert trim.theta < 0 < trim.elevator     # positively buoyant: fly slightly nose down
    state = np.array([0.0, 5.0, trim.theta, trim.w, 0.0])
    after = step_states(params, state, trim.elevator, 1.0)[0]
    assert np.allclose(after[[THETA, W, 4]], state[[THETA, W, 4]], atol=1e-12)


def test_bad_parameters_raise_input_error():
    with pytest.raises(InputError):
        VehicleParams(surge_speed=0.0)
    with pytest.raises(InputError):
        trim_condition(VehicleParams(buoyancy_excess=500.0))


def test_vehicle_exposes_pitch_and_position():
    vehicle = Vehicle(state=VehicleState(x=1.0, z=4.0, theta=0.1))
    assert vehicle.pitch == 0.1 and vehicle.position == (1.0, 4.0)


def test_vehicle_step_is_bit_for_bit_the_array_functions():
    # Vehicle.step takes a one-vehicle fast path; its numbers must be those of
    # limit_elevator + step_states exactly (saturation, signed zeros, several dt).
    # random states reach any attitude: open the envelope so that only the arithmetic is compared
    params = VehicleParams(max_pitch=1e9, max_attack_angle=math.pi / 2)
    rng = np.random.default_rng(7)
    for k in range(200):
        start = VehicleState(*(rng.normal(size=5) * [100, 20, 0.5, 0.5, 0.2]))
        vehicle = Vehicle(params, start, float(rng.normal() * 0.3))
        elevator, state = vehicle.elevator, start.as_array()
        dt = (0.1, 0.05, 0.01, 1.0)[k % 4]
        for j in range(12):
            command = float(rng.normal() * 0.5) if j % 3 else (0.0, -0.0, 1e9, -1e9)[j % 4]
            out = vehicle.step(dt, command)
            elevator = float(limit_elevator(params, elevator, command, dt))
            state = step_states(params, state, elevator, dt)[0]
            assert vehicle._state.tolist() == state.tolist()
            assert math.copysign(1.0, vehicle.elevator) == math.copysign(1.0, elevator)
            assert vehicle.elevator == elevator and out == VehicleState.from_array(state)
