"""The pitch autopilot: the paper's discrete elevator law, eq. 19, with the damping switch of §4.2.

    δe(t) = k1 (θref(t) − θ(t)) − k2 ω(t) + k3 δe(t − 1)                              (19)

evaluated once per sample period; k2 is raised to `k2_fast` while the pitch rate ω is negative beyond
a limit (ω < −ω_lim: the nose is dropping fast), "to prevent high attack angles when following the
terrain" (the paper, after Ishitani et al.). The output is then saturated and rate-limited like the
servo it drives, and that limited value is the δe(t − 1) of the next sample, so the k3 memory never
winds up beyond the actuator.

The paper gives no gains. The defaults come from the stand-in vehicle alone (docs/plants_dynamics.md,
no terrain involved): a grid over (k1, k2, k3) with k2_fast = 1.25 k2, keeping the gains whose linear
closed loop (`closed_loop`: the exact zero-order-hold vehicle at U = 1.5 m/s, 0.1 s period) has a
spectral radius below 0.97 and every damping ratio ≥ 0.5 with both k2 and k2_fast, and a static gain
θ/θref ≥ 0.9; then flying the saturated, rate-limited loop through pitch steps of ±5°, ±10°, ±20°,
rejecting elevator chatter, and ranking by the time-weighted absolute error. The chosen gains have no
overshoot and a steady error of ≈ 6 % (eq. 19 has no integral action for k3 < 1; the guidance's
θref = θ0 + θ + Δθ of eq. 3 closes the outer loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from aop.plants.errors import InputError
from aop.plants.vehicle import Vehicle, VehicleParams, VehicleState, linear_model, zoh_discretise


@dataclass(frozen=True)
class AutopilotGains:
    """Eq. 19's gains and the autopilot's timing and limits (radians, seconds).

    k1 (rad of elevator per rad of pitch error), k2 and k2_fast (rad per rad/s of pitch rate), k3
    (dimensionless, |k3| < 1). The fast damping is used while pitch_rate < −fast_rate_limit.
    elevator_limit / elevator_rate_limit: the servo's, the same as the vehicle's by default.
    """

    k1: float = 2.1
    k2: float = 3.4
    k3: float = 0.3
    k2_fast: float = 4.25
    fast_rate_limit: float = math.radians(5.0)   # ω_lim, rad/s
    period: float = 0.1                          # s
    elevator_limit: float = math.radians(25.0)
    elevator_rate_limit: float = math.radians(60.0)

    def __post_init__(self) -> None:
        for name in ("period", "elevator_limit", "elevator_rate_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError("<autopilot gains>", 0, f"{name} must be a positive number, got {value!r}")
        if self.fast_rate_limit < 0:
            raise InputError("<autopilot gains>", 0, "fast_rate_limit must not be negative")
        if not abs(self.k3) < 1:
            raise InputError("<autopilot gains>", 0, f"|k3| must be below 1 for a stable law, got {self.k3!r}")

    def for_vehicle(self, params: VehicleParams) -> AutopilotGains:
        """The same gains with the elevator limits of `params`' servo."""
        return replace(self, elevator_limit=params.elevator_limit,
                       elevator_rate_limit=params.elevator_rate_limit)


class PitchAutopilot:
    """Eq. 19 sampled every `gains.period` seconds; the caller supplies each sample's inputs.

    `command(theta_ref, theta, pitch_rate)` computes one sample and returns the elevator (rad,
    nose-up positive), already saturated and rate-limited over one period. `elevator` is the last
    output, i.e. δe(t − 1) of the next sample; `fast_damping` says whether the last sample used k2_fast.
    """

    def __init__(self, gains: AutopilotGains | None = None, initial_elevator: float = 0.0) -> None:
        self.gains = gains or AutopilotGains()
        self.elevator = float(np.clip(initial_elevator, -self.gains.elevator_limit, self.gains.elevator_limit))
        self.fast_damping = False

    def damping_gain(self, pitch_rate: float) -> float:
        """k2_fast when the pitch rate is negative beyond the limit (ω < −ω_lim), else k2."""
        return self.gains.k2_fast if pitch_rate < -self.gains.fast_rate_limit else self.gains.k2

    def command(self, theta_ref: float, theta: float, pitch_rate: float) -> float:
        """One sample of eq. 19 followed by the servo's saturation and rate limit."""
        g = self.gains
        k2 = self.damping_gain(pitch_rate)
        self.fast_damping = pitch_rate < -g.fast_rate_limit
        raw = g.k1 * (theta_ref - theta) - k2 * pitch_rate + g.k3 * self.elevator
        max_move = g.elevator_rate_limit * g.period
        moved = self.elevator + float(np.clip(raw - self.elevator, -max_move, max_move))
        self.elevator = float(np.clip(moved, -g.elevator_limit, g.elevator_limit))
        return self.elevator


def closed_loop(params: VehicleParams, gains: AutopilotGains, fast: bool = False
                ) -> tuple[np.ndarray, np.ndarray]:
    """The linear closed loop of eq. 19 with the vehicle, sampled at gains.period (limits ignored).

    State (w, q, θ, δe(t − 1)); returns (A_cl, B_cl) with X(k+1) = A_cl X(k) + B_cl θref. `fast`
    uses k2_fast. Its eigenvalues are the closed-loop poles in the z plane.
    """
    a, b, _ = linear_model(params).dynamics
    phi, gamma = zoh_discretise(a, b, gains.period)
    k2 = gains.k2_fast if fast else gains.k2
    feedback = np.array([0.0, -k2, -gains.k1, gains.k3])     # δe(k) = feedback · X(k) + k1 θref
    a_cl = np.zeros((4, 4))
    a_cl[:3, :3] = phi
    a_cl[:3, :] += np.outer(gamma, feedback)
    a_cl[3, :] = feedback
    b_cl = np.concatenate([gamma * gains.k1, [gains.k1]])
    return a_cl, b_cl


def static_pitch_gain(params: VehicleParams, gains: AutopilotGains) -> float:
    """θ/θref in steady state of the linear closed loop (1 would be no steady error)."""
    a_cl, b_cl = closed_loop(params, gains)
    return float(np.linalg.solve(np.eye(4) - a_cl, b_cl)[2])


def damping_ratios(poles: np.ndarray, period: float) -> np.ndarray:
    """Damping ratio ζ of each z-plane pole, through s = ln(z)/T (ζ = 1 for real positive poles)."""
    s = np.log(np.asarray(poles, dtype=complex)) / period
    magnitude = np.abs(s)
    return np.where(magnitude > 0, -s.real / np.where(magnitude > 0, magnitude, 1.0), 1.0)


@dataclass(frozen=True)
class PitchResponse:
    """A simulated pitch loop: sample times (s) and, at each, θ, q (rad, rad/s), δe and the k2 switch."""

    time: np.ndarray
    theta: np.ndarray
    pitch_rate: np.ndarray
    elevator: np.ndarray
    fast_damping: np.ndarray
    depth: np.ndarray


def simulate_pitch_loop(theta_ref: float, duration: float, params: VehicleParams | None = None,
                        gains: AutopilotGains | None = None, plant_dt: float = 0.02,
                        initial: VehicleState | None = None) -> PitchResponse:
    """Fly the vehicle under the autopilot holding `theta_ref` (rad) for `duration` seconds.

    The autopilot samples the true θ and q every gains.period (a multiple of plant_dt) and holds its
    command; the vehicle integrates at plant_dt. Used by the tests and the documentation.
    """
    params = params or VehicleParams()
    gains = (gains or AutopilotGains()).for_vehicle(params)
    ratio = gains.period / plant_dt
    substeps = int(round(ratio))
    if substeps < 1 or abs(ratio - substeps) > 1e-9:
        raise ValueError("gains.period must be a whole multiple of plant_dt")
    vehicle = Vehicle(params, initial)
    pilot = PitchAutopilot(gains)
    samples = int(round(duration / gains.period))
    out = np.zeros((samples + 1, 6))
    for k in range(samples + 1):
        s = vehicle.state
        command = pilot.command(theta_ref, s.theta, s.q)
        out[k] = (k * gains.period, s.theta, s.q, command, pilot.fast_damping, s.z)
        if k < samples:
            for _ in range(substeps):
                vehicle.step(plant_dt, command)
    return PitchResponse(out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4].astype(bool), out[:, 5])
