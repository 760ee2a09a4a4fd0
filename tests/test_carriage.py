"""The carriage test bed: constant forward speed, the 0.3 m/s limit, the 0.1 s control period."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aop.plants.carriage import Carriage, CarriageParams, EncoderNoise, WheelEncoders


def test_forward_speed_is_constant_0_2():
    carriage = Carriage()
    for k in range(50):
        carriage.command(0.3 * (-1) ** k)
        state = carriage.step(0.07)
        assert state.vx == 0.2
    assert carriage.position[0] == pytest.approx(0.2 * 50 * 0.07)
    assert carriage.pitch == 0.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(0.001, 0.5)), min_size=1, max_size=40))
def test_transversal_speed_never_exceeds_0_3(commands):
    carriage = Carriage()
    for speed, dt in commands:
        carriage.command(speed)
        state = carriage.step(dt)
        assert abs(state.vz) <= 0.3 + 1e-12
        assert abs(state.vz_reference) <= 0.3


def test_command_takes_effect_only_on_period_boundaries():
    carriage = Carriage()
    carriage.step(0.02)                        # t = 0 sample taken with demand 0
    carriage.command(0.2)
    references = []
    for _ in range(15):                        # 0.02 → 0.32 s in 0.02 s steps
        references.append((round(carriage.time + 0.02, 10), carriage.step(0.02).vz_reference))
    # Sampled at 0.1: the reference is 0 before the step that reaches 0.1 s, 0.2 from it on.
    for t, ref in references:
        assert ref == (0.0 if t < 0.1 - 1e-9 else 0.2)
    carriage.command(-0.1)
    carriage.step(0.05)                        # 0.32 → 0.37: no boundary crossed
    assert carriage.state.vz_reference == 0.2
    carriage.step(0.05)                        # crosses 0.4
    assert carriage.state.vz_reference == -0.1


def test_a_step_over_several_periods_samples_the_demand_each_time():
    carriage = Carriage()
    carriage.command(0.25)
    carriage.step(1.0)
    assert carriage.next_sample_time == pytest.approx(1.1)
    assert carriage.state.vz_reference == 0.25


def test_velocity_follows_the_first_order_lag_exactly():
    params = CarriageParams(velocity_lag=0.5)
    carriage = Carriage(params)
    carriage.command(0.3)
    for _ in range(20):
        carriage.step(0.05)
    t = 1.0
    assert carriage.state.vz == pytest.approx(0.3 * (1 - np.exp(-t / 0.5)), abs=1e-12)
    assert carriage.position[1] == pytest.approx(0.3 * (t - 0.5 * (1 - np.exp(-t / 0.5))), abs=1e-12)


def test_encoders_are_exact_by_default_and_seeded_when_noisy():
    carriage = Carriage(z=1.0)
    carriage.command(0.1)
    state = carriage.step(0.5)
    assert np.array_equal(WheelEncoders().measure(state), [state.x, state.vx, state.z, state.vz])
    noise = EncoderNoise(position_std=0.01, velocity_std=0.01, position_step=0.001)
    a = WheelEncoders(noise, np.random.default_rng(3)).measure(state)
    b = WheelEncoders(noise, np.random.default_rng(3)).measure(state)
    c = WheelEncoders(noise, np.random.default_rng(4)).measure(state)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.allclose(a[[0, 2]] / 0.001, np.round(a[[0, 2]] / 0.001))
    with pytest.raises(ValueError):
        WheelEncoders(noise)
