"""Navigation filters: error below the raw sensor noise, shrinking covariance, seeded determinism."""

import math

import numpy as np

from aop.plants.autopilot import PitchAutopilot
from aop.plants.carriage import Carriage, CarriageParams, CarriageState, EncoderNoise, WheelEncoders
from aop.plants.navigation import CarriageNavigator, NoisySensors, SensorNoise, VehicleNavigator
from aop.plants.vehicle import Vehicle, VehicleParams, VehicleState


def fly(seed, steps=400):
    """The vehicle under the autopilot (fed by the filter) tracking a slow pitch sinusoid."""
    params = VehicleParams()
    vehicle = Vehicle(params, VehicleState(z=20.0))
    nav = VehicleNavigator(params, 0.1, initial=VehicleState(z=19.5))
    sensors = NoisySensors(SensorNoise(), np.random.default_rng(seed))
    pilot = PitchAutopilot()
    p0 = nav.covariance
    errors, raw, estimates = [], [], []
    for k in range(steps):
        est = nav.estimate
        command = pilot.command(math.radians(8) * math.sin(0.05 * k), est.theta, est.q)
        for _ in range(5):
            vehicle.step(0.02, command)
        nav.predict(vehicle.elevator)
        reading = sensors.measure(vehicle.state)
        nav.update(reading)
        truth, est = vehicle.state, nav.estimate
        estimates.append((est.x, est.z, est.theta, est.q, est.z_rate))
        if k >= 50:
            errors.append((est.z - truth.z, est.theta - truth.theta, est.q - truth.q,
                           est.z_rate - vehicle.depth_rate))
            raw.append(reading - (truth.z, truth.theta, truth.q))
    return np.array(errors), np.array(raw), p0, nav, np.array(estimates), vehicle


def test_vehicle_filter_error_is_below_raw_sensor_noise():
    errors, raw, p0, nav, _, vehicle = fly(seed=11)
    rms = np.sqrt(np.mean(errors ** 2, axis=0))
    raw_rms = np.sqrt(np.mean(raw ** 2, axis=0))
    assert rms[0] < 0.3 * raw_rms[0]           # depth
    assert rms[1] < 0.5 * raw_rms[1]           # pitch
    assert rms[2] < raw_rms[2]                 # pitch rate
    assert rms[3] < 0.05                       # depth rate, not measured at all
    assert np.all(np.diag(nav.covariance) < np.diag(p0))
    assert abs(nav.estimate.x - vehicle.position[0]) < 0.1   # dead reckoning over 40 s


def test_vehicle_filter_is_seeded_deterministic():
    a, b, c = fly(5, 60)[4], fly(5, 60)[4], fly(6, 60)[4]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_carriage_filter_error_is_below_encoder_noise():
    params = CarriageParams()
    carriage = Carriage(params, z=2.0)
    std = 0.01
    encoders = WheelEncoders(EncoderNoise(position_std=std, velocity_std=std), np.random.default_rng(2))
    nav = CarriageNavigator(params, 0.1, initial=CarriageState(x=0.3, z=1.5, vx=0.2),
                            encoder_std=(std, std))
    p0 = nav.covariance
    errors = []
    for k in range(300):
        carriage.command(0.25 * math.sin(0.03 * k))
        state = carriage.step(0.1)
        nav.predict(state.vz_reference)
        nav.update(encoders.measure(state))
        if k >= 30:
            est = nav.estimate
            errors.append((est.x - state.x, est.z - state.z, est.z_rate - state.vz))
    rms = np.sqrt(np.mean(np.array(errors) ** 2, axis=0))
    assert np.all(rms < std)
    assert np.all(np.diag(nav.covariance) < np.diag(p0))
    assert nav.estimate.theta == 0.0

