"""The guidance laws of §4 on hand-computed cases, and the stability derivation of λ."""

import math
import warnings

import numpy as np
import pytest

from aop.agents import guidance as g

ANGLES = np.radians([0.0, 30.0, 60.0, 90.0])


def flat_ranges(altitude: float, theta: float = 0.0, forward: float = 50.0) -> np.ndarray:
    """Axis ranges of the four beams over a flat bed `altitude` below, pitch `theta` (nose up)."""
    down = ANGLES[:3] + theta
    return np.append(altitude / np.cos(down), forward)


def params(**kw):
    return g.simulation(beam_half_width=0.0, **kw)   # axis geometry: hand-computable


def test_eq2_points_and_eq1_slopes_of_a_flat_bed_under_a_level_body_are_zero():
    x, z = g.beam_points(flat_ranges(10.0)[:3], ANGLES[:3])
    np.testing.assert_allclose(z, 10.0)
    np.testing.assert_allclose(x, [0.0, 10 * math.tan(math.radians(30)), 10 * math.tan(math.radians(60))])
    np.testing.assert_allclose(g.adjacent_slopes(flat_ranges(10.0)[:3], ANGLES[:3]), 0.0, atol=1e-12)


def test_slopes_see_a_pitched_body_over_a_flat_bed_as_minus_theta():
    theta = math.radians(5.0)
    r = flat_ranges(10.0, theta)[:3]
    np.testing.assert_allclose(g.adjacent_slopes(r, ANGLES[:3]), -theta, atol=1e-12)
    np.testing.assert_allclose(g.slopes_from_below(r[0], r[1:], ANGLES[1:3]), -theta, atol=0.02)


def test_a_bed_rising_ahead_gives_positive_slopes_at_any_beam_angle():
    # Bed z = 10 − 0.3 x below the vehicle: echo of a beam at a has r (cos a + 0.3 sin a) = 10.
    angles = np.radians([0.0, 45.0])                       # the tank's diagonal beam
    r = 10.0 / (np.cos(angles) + 0.3 * np.sin(angles))
    assert g.adjacent_slopes(r, angles)[0] == pytest.approx(math.atan(0.3))


def test_eq4_b1_is_zero_at_z0_and_nose_up_below_it():
    assert g.altitude_los(10.0, 10.0, 10.0) == 0.0
    assert g.altitude_los(6.0, 10.0, 8.0) == pytest.approx(math.atan(0.5))
    assert g.altitude_los(14.0, 10.0, 8.0) == pytest.approx(-math.atan(0.5))


def test_flat_bed_at_z0_gives_zero_delta_for_both_laws():
    fan = g.Fan(flat_ranges(10.0), ANGLES, forward_echo=False)
    assert g.first_version(fan, params()).delta == pytest.approx(0.0, abs=1e-12)
    assert g.pursuit(fan, params(), alpha=0.0).delta == pytest.approx(0.0, abs=1e-12)


def test_a_bed_rising_ahead_turns_the_nose_up():
    # Bed rising at 20° from just ahead: beams 2 and 3 echo short.
    slope = math.tan(math.radians(20.0))
    r = 10.0 / (np.cos(ANGLES[:3]) + slope * np.sin(ANGLES[:3]))
    fan = g.Fan(np.append(r, 50.0), ANGLES, forward_echo=False)
    assert g.first_version(fan, params()).delta > math.radians(10)
    assert g.pursuit(fan, params(), alpha=0.0).delta > math.radians(5)


def test_first_version_restrictive_criterion_and_k():
    p = params()
    # Above z0 with beams' z projections above z0: only b1 (k = 1 since b1 < 0).
    fan = g.Fan(flat_ranges(14.0), ANGLES, forward_echo=False)
    out = g.first_version(fan, p)
    assert out.delta == pytest.approx(math.atan2(-4.0, p.preview))
    # Below z0, level: slopes usable and 0, k b1 > 0 wins: Δθ = k b1.
    fan = g.Fan(flat_ranges(8.0), ANGLES, forward_echo=False)
    assert g.first_version(fan, p).delta == pytest.approx(p.k_below * math.atan2(2.0, p.preview))


def test_eq5_override_when_forward_range_is_below_the_limit():
    p = params()
    fan = g.Fan(np.append(flat_ranges(10.0)[:3], 20.0), ANGLES, forward_echo=True)
    assert g.pursuit(fan, p, 0.0).override and g.pursuit(fan, p, 0.0).delta == pytest.approx(math.atan(10 / 20))
    assert g.first_version(fan, p).delta == pytest.approx(math.atan(10 / 20))
    # R1 = 6 m ≠ z0 = 10 m tells the two readings of b4 apart: §4.1's first version takes R1 / R4
    # ("using the terrain slope as reference"), §4.2's pursuit z0 / R4; forward_slope overrides both.
    low = g.Fan(np.append(flat_ranges(6.0)[:3], 20.0), ANGLES, forward_echo=True)
    first = g.first_version(low, p)
    assert first.override and first.delta == pytest.approx(math.atan(6.0 / 20.0))
    assert g.pursuit(low, p, 0.0).delta == pytest.approx(math.atan(10.0 / 20.0))
    assert g.first_version(low, params(forward_slope="margin")).delta == pytest.approx(math.atan(10.0 / 20.0))
    assert g.pursuit(low, params(forward_slope="terrain"), 0.0).delta == pytest.approx(math.atan(6.0 / 20.0))
    far = g.Fan(np.append(flat_ranges(10.0)[:3], 30.0), ANGLES, forward_echo=True)
    assert not g.pursuit(far, p, 0.0).override


@pytest.mark.parametrize("r2, r3, expected", [(5, 20, 0.1), (20, 5, 0.3), (5, 5, 0.2), (20, 20, 0.0)])
def test_eq18_four_cases(r2, r3, expected):
    assert g.lead_term(0.1, 0.3, r2, r3, lim2=10, lim3=10) == pytest.approx(expected)


def test_eq14_angle_of_attack_sign():
    # Level, sinking at 0.1 m/s at 1 m/s: the velocity is below the nose, α > 0.
    assert g.angle_of_attack(0.1, 1.0, 0.0) == pytest.approx(0.1)
    # Climbing along the nose (θ = 0.1, ż = −U sin θ): α ≈ 0.
    assert g.angle_of_attack(-math.sin(0.1), 1.0, 0.1) == pytest.approx(0.0, abs=1e-3)


def test_velocity_pursuit_adds_alpha():
    fan = g.Fan(flat_ranges(10.0), ANGLES, forward_echo=False)
    assert g.pursuit(fan, params(), alpha=0.05).delta == pytest.approx(0.05)


def test_los_pitch_is_nose_up_toward_a_target_above_and_the_margin_is_subtracted():
    assert g.los_target(30.0, 50.0, 10.0) == (30.0, 40.0)
    assert g.los_pitch(0.0, 50.0, 10.0, 40.0) == pytest.approx(math.pi / 4)
    assert g.los_pitch(0.0, 50.0, 10.0, 60.0) == pytest.approx(-math.pi / 4)


def test_pitch_command_is_eq3_and_bounded():
    p = params()
    assert g.pitch_command(0.1, 0.05, p) == pytest.approx(0.15)
    assert g.pitch_command(0.4, 0.4, p) == pytest.approx(p.pitch_limit)


def test_carriage_speed_sign_and_limit():
    assert g.carriage_speed(math.atan(0.5), 0.2, 0.3) == pytest.approx(-0.1)   # nose up → toward smaller z
    assert g.carriage_speed(-1.2, 0.2, 0.3) == pytest.approx(0.3)


def test_effective_angles_shift_only_the_intermediate_beams():
    p = g.simulation()
    np.testing.assert_allclose(p.effective_angles(ANGLES), ANGLES - np.array([0, 1, 1, 0]) * p.beam_half_width)


def test_default_lims_follow_z0_and_beam_angle():
    p = params()
    np.testing.assert_allclose(p.beam_limits(ANGLES[1:3]), 1.5 * 10 / np.cos(ANGLES[1:3]))
    # a given limit per beam, the missing ones derived
    np.testing.assert_allclose(params(lims=(12.0, None)).beam_limits(ANGLES[1:3]), [12.0, 30.0])


def test_pursuit_takes_its_beam_limits_at_the_nominal_angle_not_the_edge_corrected_one():
    """The 60° beam at 25 m: inside lim3 = 1.5 z0 / cos 60° = 30 m, outside 1.5 z0 / cos 55° = 26.2 m
    — the derived limit must belong to the mount angle, whatever eq. 2's edge correction does."""
    p = g.simulation()                           # σφ = 5°: eq. 2 places the 60° echo at 55°
    laws = g.PilotLaws(p, g.BeamLayout.from_angles([0.0, 30.0, 60.0, 90.0]), "pursuit", "vehicle", 1.0)
    r = np.array([10.0, 40.0, 25.0, 50.0])       # the 30° beam beyond lim2 (17.3 m): b'3 alone
    percept = g.Percept(0.0, 0.0, 0.0, 0.0, r, np.array([True, True, True, False]), np.degrees(ANGLES))
    fan = laws.fan(percept)
    np.testing.assert_allclose(fan.nominal, ANGLES)
    out = g.pursuit(fan, p, 0.0)
    expected = float(g.slopes_from_below(10.0, r[2:3], fan.angles[2:3])[0])
    assert out.slope == pytest.approx(expected) and out.slope != 0.0


def test_simulation_lambda_has_the_documented_margin_over_the_stability_minimum():
    lam_min = g.minimum_stable_preview(kp=1.0, kd=0.0, alpha_gain=0.0)     # first version, k = 1
    assert lam_min == pytest.approx(g.SIM_PREVIEW_MIN, abs=0.02)
    p = g.simulation()
    assert p.preview >= 1.8 * lam_min
    assert p.preview / p.k_below >= 1.2 * lam_min
    assert g.loop_spectral_radius(p.preview / p.k_below, kp=1.0, kd=0.0, alpha_gain=0.0) < 1.0
    assert g.loop_spectral_radius(0.8 * lam_min, kp=1.0, kd=0.0, alpha_gain=0.0) > 1.0
    # Pursuit with the lead term is stable at the chosen λ, and K_D is near its best there.
    radius = g.loop_spectral_radius(p.preview, kp=p.kp, kd=p.kd)
    assert radius < 0.95
    assert radius <= min(g.loop_spectral_radius(p.preview, kp=1.0, kd=kd) for kd in (0.3, 0.9)) + 1e-9


def test_reading_eq6_literally_would_double_theta_and_diverge():
    assert g.literal_eq6_pitch_loop_gain() > 1.0


def test_params_validation():
    with pytest.raises(ValueError):
        g.simulation(k_below=0.5)
    with pytest.raises(ValueError):
        g.tank(survey_range=3.0, collision_range=5.0)
    with pytest.raises(ValueError, match="max_pitch_step must be a number, got 'x'"):
        g.simulation(max_pitch_step="x")
    with pytest.raises(ValueError, match="kd must be a number"):
        g.simulation(kd=True)


def test_eq1_is_the_papers_tan_inverse_when_the_60_degree_echo_lands_nearer_in_x():
    # Level body; R2 = 20 m at 30°, R3 = 5 m at 60°: echo 3 at x = 4.33 m lies nearer than echo 2 at
    # x = 10 m, and higher. tan⁻¹ of the ratio gives a nose-down −69.1°; arctan2 would give +110.9°.
    r = np.array([10.0, 20.0, 5.0])
    x, z = g.beam_points(r, ANGLES[:3])
    assert x[2] < x[1] and z[2] < z[1]
    b3 = g.adjacent_slopes(r, ANGLES[:3])[1]
    assert b3 == pytest.approx(-math.atan((z[2] - z[1]) / (x[2] - x[1])))
    assert b3 == pytest.approx(math.radians(-69.064), abs=1e-4)
    assert -math.pi / 2 <= b3 < 0


def test_eq1_with_echoes_at_the_same_x_is_a_vertical_slope_without_division_warnings():
    # Two beams both at 0°: both echoes at x = 0, Δx = 0.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = g.adjacent_slopes(np.array([10.0, 4.0]), np.array([0.0, 0.0]))
    assert b[0] == pytest.approx(math.pi / 2)       # the second echo 6 m higher: a wall rising ahead


# ------------------------------------------------------------- the scenario's guidance constants

def _built_params(name: str, **overrides):
    from aop.scenario import load
    from aop.scenario.runner import run_scenario

    scenario = load(name).with_overrides({"duration_s": 0.5, **overrides})
    return run_scenario(scenario).built.pilot.laws.params


def test_lim2_belongs_to_the_tanks_45_degree_beam_and_a_limit_without_a_beam_is_an_error():
    from aop.scenario.build import RunInputError

    assert _built_params("tank-test2", **{"guidance.lim2_m": 4.0}).lims == (4.0,)
    assert _built_params("tank-test2").lims is None          # derived: 1.5 z0 / cos 45°
    with pytest.raises(RunInputError, match=r"guidance\.lim3_m: the sonar has 1 intermediate beam\(s\) \(45°\)"):
        _built_params("tank-test2", **{"guidance.lim3_m": 9.0})
    with pytest.raises(RunInputError, match=r"guidance\.lim2_m: the sonar has 0 intermediate beam"):
        _built_params("tank-test1", **{"guidance.lim2_m": 5.2})


def test_the_pitch_step_is_given_in_degrees_and_the_old_radian_key_names_the_new_one():
    from aop.scenario import ScenarioError, load

    assert _built_params("sim-steep-pursuit").max_pitch_step == pytest.approx(g.SIM_MAX_PITCH_STEP)
    assert _built_params("sim-steep-pursuit", **{"guidance.max_pitch_step_deg": 5.0}).max_pitch_step \
        == pytest.approx(math.radians(5.0))
    with pytest.raises(ScenarioError, match=r"guidance\.params\.max_pitch_step: renamed: give "
                                            r"guidance\.max_pitch_step_deg \(degrees"):
        load("sim-steep-pursuit").with_overrides({"guidance.params": {"max_pitch_step": 0.17}})


def test_the_edge_correction_removes_the_first_return_bias_on_a_flat_bed():
    """docs/guidance.md, "First-return correction": a beam of half-width σφ over a flat bed returns
    first from its ray nearest the vertical, at a − σφ. Taken at its axis a, every slanted echo reads
    short, every slope looks like a rise, and the first version flies high in a limit cycle; at
    a − σφ it holds z0 (reference loop, flat bed, 150 s, seed 1)."""
    from aop.agents import reference_loop as rl

    terrain = rl.flat(60.0, 400.0)
    runs = {hw: rl.run_reference(terrain, "tf1", duration=150.0, seed=1,
                                 params=g.simulation(beam_half_width=hw)).summary(terrain, 10.0)
            for hw in (0.0, math.radians(5.0))}
    axis, edge = runs[0.0], runs[math.radians(5.0)]
    assert axis["mean_altitude_m"] > 10.8 and axis["pitch_reversals"] > 60
    assert abs(edge["mean_altitude_m"] - 10.0) < 0.1 and edge["pitch_reversals"] <= 5


# ------------------------------------------------- issue 17: the LOS flown, the climb that cannot wait

def test_the_flight_path_gain_is_the_climb_the_nonlinear_vehicle_holds_under_a_held_pitch_command():
    """flight_path_gain (the linear loop's steady γ/θref) against the nonlinear vehicle flown by the
    eq. 19 autopilot: a held 5° command climbs at 0.757 × 5° (the depth rate over U), not at 5°."""
    from aop.plants.autopilot import simulate_pitch_loop
    from aop.plants.vehicle import VehicleParams

    theta_ref, duration = math.radians(5.0), 60.0
    run = simulate_pitch_loop(theta_ref, duration, VehicleParams(surge_speed=1.0))
    late = run.time > duration - 10.0
    climb = -np.polyfit(run.time[late], run.depth[late], 1)[0] / 1.0          # −ż / U
    assert g.flight_path_gain(1.0) == pytest.approx(0.757, abs=0.002)
    assert math.asin(climb) == pytest.approx(g.flight_path_gain(1.0) * theta_ref, rel=0.03)


def _laws(platform="vehicle"):
    if platform == "vehicle":
        return g.PilotLaws(g.simulation(), g.BeamLayout.from_angles([0, 30, 60, 90]), "pursuit", "vehicle", 1.0)
    return g.PilotLaws(g.tank(survey_range=13.0), g.BeamLayout.from_angles([0, 45, 90]), "tf1", "carriage", 0.2)


def _at(x, z):
    return g.Percept(x, z, 0.0, 0.0, np.full(4, 20.0), np.ones(4, bool), np.array([0.0, 30.0, 60.0, 90.0]))


def test_the_vehicles_los_command_flies_the_line_and_holds_the_level_of_a_target_below():
    laws, here = _laws(), _at(0.0, 50.0)
    gain = g.flight_path_gain(1.0)
    # a target (z0 above the point) 5 m above the vehicle, 40 m ahead: the line's angle over the gain
    assert laws.los(here, (40.0, 55.0))[0] == pytest.approx(math.atan2(5.0, 40.0) / gain)
    # 2 m below: the target's level with eq. 4's preview λ, not the line down to it
    assert laws.los(here, (40.0, 62.0))[0] == pytest.approx(math.atan2(-2.0, 10.0) / gain)
    # what "steeper" compares is the line itself, unbounded: two targets past the pitch limit differ
    steep, steeper = laws.los_angle(here, (10.0, 50.0)), laws.los_angle(here, (10.0, 45.0))
    assert laws.los(here, (10.0, 50.0))[0] == laws.los(here, (10.0, 45.0))[0] == laws.params.pitch_limit
    assert steeper > steep
    carriage = _laws("carriage")
    assert carriage.los(_at(0.0, 5.0), (4.0, 5.0))[0] == pytest.approx(math.atan2(3.0, 4.0))


def test_the_rise_limit_is_what_the_steepest_climb_rises_from_the_collision_limit():
    vehicle, carriage = _laws(), _laws("carriage")
    assert math.degrees(vehicle.climb_limit()) == pytest.approx(22.72, abs=0.01)
    # 3 samples of the 10° ramp at 0.4 s and 1 m/s: 1.2 m flown at half the climb
    assert vehicle.rise_limit(0.4) == pytest.approx((25.0 - 0.6) * math.tan(vehicle.climb_limit()))
    assert vehicle.rise_limit(0.4) > vehicle.params.z0 > vehicle.rise_limit(4.0)
    assert carriage.rise_limit(0.4) == pytest.approx(3.0 * 0.3 / 0.2)     # no ramp: v_max / U over 3 m


def _survey(free_answers, point):
    """A cooperative reference pilot seeing a forward echo 40 m ahead at every sample, its mapper
    answering `point` free or not by `free_answers`; the outputs of each sample."""
    from aop.agents.cooperative import CooperativePilot
    from aop.plants.grid import WindowSearchResult

    answers = iter(free_answers)
    pilot = CooperativePilot(g.simulation(), g.BeamLayout.from_angles([0, 30, 60, 90]),
                             lambda origin: (lambda free: WindowSearchResult(
                                 True, *point, 0, 0, free, 5.0 if free else 0.0, 0, 0, 1))(next(answers)))
    ranges = np.array([10.0, 10 / math.cos(math.radians(25)), 10 / math.cos(math.radians(55)), 40.0])
    # pitched 5° down, so that the forward echo (40 m on the axis) lies 3.5 m below the vehicle
    return [pilot.step(g.Percept(0.1 * k, 50.0, math.radians(-5.0), 0.0, ranges, np.ones(4, bool), np.array([0.0, 30.0, 60.0, 90.0])))
            for k in range(len(free_answers))]


def test_attention_keeps_following_the_terrain_once_free_space_was_seen_over_the_reference():
    """pilot.aop's B(free.space.seen): an answer that no longer reports the free space does not
    turn the vehicle up again (the alternating answers that pumped the pitch loop)."""
    out = _survey([True, True, False, False], (40.0, 53.0))     # LOS target 7 m above the vehicle
    assert [o.state for o in out] == ["q0", "q1", "q2", "q2"]
    assert all(o.los_target is None for o in out)                 # terrain following throughout
    out = _survey([True, False, False], (40.0, 53.0))              # free only on the first query
    assert out[1].los_target is not None                           # not seen in survey: LOS


def test_a_climb_that_cannot_wait_for_the_collision_limit_ignores_the_free_space_report():
    """pilot.aop's B(climb, due): a LOS target 15 m above the vehicle is more than the steepest
    climb begun at 25 m can rise (10.2 m), so the survey climbs at once, free space or not, and
    goes on climbing; 7 m above (the test above) it follows the terrain."""
    out = _survey([True, True, True, True], (40.0, 45.0))
    assert out[0].los_target is None                  # q0 → q1: the reference is set on this sample
    assert all(o.los_target == pytest.approx((40.0, 35.0)) for o in out[1:])
    assert all(o.angle > o.law.delta for o in out[1:])
