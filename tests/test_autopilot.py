"""Eq. 19: tracking, the k2 switch, limits, closed-loop poles."""

import math

import numpy as np
import pytest

from aop.plants.autopilot import (AutopilotGains, PitchAutopilot, closed_loop, damping_ratios,
                                  simulate_pitch_loop, static_pitch_gain)
from aop.plants.errors import InputError
from aop.plants.vehicle import VehicleParams


@pytest.mark.parametrize("step_deg", [5.0, 10.0, -5.0, -10.0, 20.0])
def test_tracks_a_pitch_step_with_small_steady_error_and_no_large_overshoot(step_deg):
    ref = math.radians(step_deg)
    response = simulate_pitch_loop(ref, 20.0)
    final = response.theta[-20:]
    expected = static_pitch_gain(VehicleParams(), AutopilotGains()) * ref
    assert np.all(np.abs(final - ref) <= 0.07 * abs(ref))          # steady error below 7 %
    assert np.allclose(final, expected, rtol=0.02)                  # as the linear loop predicts
    assert np.max(np.sign(ref) * (response.theta - ref)) <= 0.1 * abs(ref)


def test_k2_switch_engages_exactly_on_fast_negative_pitch_rates():
    gains = AutopilotGains()
    pilot = PitchAutopilot(gains)
    limit = gains.fast_rate_limit
    assert pilot.damping_gain(-limit) == gains.k2                   # at the limit: not beyond it
    assert pilot.damping_gain(-limit * (1 + 1e-9)) == gains.k2_fast
    assert pilot.damping_gain(+10 * limit) == gains.k2              # fast but nose-up: unchanged
    assert pilot.damping_gain(-0.5 * limit) == gains.k2
    pilot.command(0.0, 0.0, -2 * limit)
    assert pilot.fast_damping
    pilot.command(0.0, 0.0, 2 * limit)
    assert not pilot.fast_damping


def test_eq19_arithmetic_within_limits():
    gains = AutopilotGains(k1=1.0, k2=0.5, k3=0.5, k2_fast=2.0, elevator_rate_limit=100.0)
    pilot = PitchAutopilot(gains, initial_elevator=0.02)
    out = pilot.command(0.10, 0.05, 0.01)
    assert out == pytest.approx(1.0 * 0.05 - 0.5 * 0.01 + 0.5 * 0.02)
    out2 = pilot.command(0.10, 0.05, -0.1)                          # fast nose-down: k2_fast
    assert out2 == pytest.approx(1.0 * 0.05 + 2.0 * 0.1 + 0.5 * out)


def test_output_saturates_and_is_rate_limited_per_period():
    gains = AutopilotGains()
    pilot = PitchAutopilot(gains)
    per_sample = gains.elevator_rate_limit * gains.period
    previous = 0.0
    for _ in range(30):
        out = pilot.command(math.radians(90), 0.0, 0.0)
        assert out - previous <= per_sample + 1e-15
        assert abs(out) <= gains.elevator_limit
        previous = out
    assert previous == pytest.approx(gains.elevator_limit)
    # The memory term uses the limited value: no wind-up, the command leaves saturation at once.
    assert pilot.command(0.0, 0.0, 0.0) == pytest.approx(gains.elevator_limit - per_sample)


def test_default_closed_loop_is_stable_with_both_damping_gains():
    params, gains = VehicleParams(), AutopilotGains()
    open_loop = np.linalg.eigvals(closed_loop(params, AutopilotGains(k1=0, k2=0, k2_fast=0, k3=0))[0])
    assert np.max(np.abs(open_loop)) > 1                            # the stand-in vehicle is unstable
    for fast in (False, True):
        poles = np.linalg.eigvals(closed_loop(params, gains, fast)[0])
        assert np.max(np.abs(poles)) < 0.97
        assert np.min(damping_ratios(poles, gains.period)) >= 0.5


def test_bad_gains_raise_input_error():
    with pytest.raises(InputError):
        AutopilotGains(k3=1.0)
    with pytest.raises(InputError):
        AutopilotGains(period=0.0)
