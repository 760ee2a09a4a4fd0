"""The guidance laws of the paper's section 4 (de Barros, Maeda, Miyajima 1995), as pure functions.

Conventions (the world's): x forward, z depth **positive downwards** (m); pitch θ **nose up**
positive (rad). A transducer's mount angle a is measured from the body z axis toward body x (Fig. 3:
0 straight down, π/2 forward). In body coordinates (x forward, z toward the belly) the echo of beam i
lies at (x_i, z_i) = R_i (sin a_i, cos a_i) — eq. 2 with a_i = (i − 1)·30°, generalised to any angle
(the tank's 45° beam).

Every angle these laws return is **nose-up positive**: a positive slope b_i is a bed rising ahead of
the body x axis, a positive Δθ turns the nose up.

Eq. 3 reading. The paper writes θref = θ0 + θ + Δθ. Every Δθ the paper builds (b1 = σ0 of eqs. 4
and 10, the slopes of eq. 1, the lead of eq. 18, eq. 5) is measured from the **body** axes, so Δθ is
the pitch change relative to the present attitude, and θ + Δθ is the absolute pitch that points the
vehicle where the law wants it: the command is absolute, not an integrator. In eq. 6 the paper writes
b23 = θ + max{b2, b3} — θ + b converts the body slope to a world slope, which makes sense only when
k·b1 is compared in the same frame (θ + k·b1); the θ then cancels from the max and we use
Δθ = max{k·b1, max{b2, b3}} inside eq. 3. Adding θ twice (eq. 6 literally inside eq. 3) would feed
back 2θ into θref and, with the autopilot's static gain of ≈ 0.9, make the pitch loop diverge
(`literal_eq6_pitch_loop_gain`).

Eq. 9 sign. With z positive downwards a target above the vehicle has Z_target < Z_G, so σ_abs of
eq. 9 is negative where the nose must go up; `los_pitch` returns −σ_abs, the nose-up pitch of the line
of sight.

Eqs. 16–17 are garbled in the paper's text ("2b = b_F + u", "σΓ = K_P σ0 + K_D σ"); we reconstruct
them as velocity pursuit with a lead term: Δθ = σ_F + α (16), σ_F = K_P·σ0 + K_D·σ (17).

The parameters that the paper does not give (λ, k, K_P, K_D) are derived from the closed loop
guidance + autopilot + vehicle (`pursuit_loop_matrix`, `minimum_stable_preview`); docs/guidance.md
shows the numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from aop.plants.autopilot import AutopilotGains
from aop.plants.vehicle import VehicleParams, linear_model, zoh_discretise

ForwardSlope = Literal["margin", "terrain"]


# ------------------------------------------------------------------------------------ parameters

@dataclass(frozen=True)
class GuidanceParams:
    """Constants of the laws (metres, radians). Use `simulation()` or `tank()` for the paper's cases.

    z0: required altitude (eqs. 4, 12). preview: λ of eqs. 4 and 11. k_below: k of eq. 8 (used when
    b1 ≥ 0, i.e. below z0). kp, kd: K_P, K_D of eq. 17. lim_factor: lim_i = lim_factor · z0 / cos a_i
    (eq. 18's beam limits, unless `lims` gives them per intermediate beam). survey_range: the forward
    range below which a detection is input 1 of Fig. 7 (the sonar's maximum range in simulation).
    collision_range: eq. 5's and inputs 3 and 5's limit. forward_slope: eq. 5's b4 — "terrain" R1/R4
    (§4.1's, "using the terrain slope as reference") or "margin" z0/R4 (§4.2's, "as in the algorithm
    based on pursuit guidance"); None (default) takes each law's own. lims, lim_factor: per nominal
    beam angle. pitch_limit: |θref| bound (ours). trim_pitch: θ0 of
    eq. 3. max_pitch_step: the largest change of θref from one guidance sample to the next (rad; ours,
    `limit_pitch_step`). max_speed: the carriage's transversal speed limit (§7). beam_half_width: σφ of the
    sounders (rad); the first echo of a slanted beam over a gently sloping bed comes from its edge
    nearest the vertical, so eq. 2 places the echoes of the intermediate beams at a_i − σφ
    (`effective_angles`) — without it a 10° beam at 60° reads 13 % short and biases every slope up.
    """

    z0: float
    preview: float
    k_below: float
    kp: float
    kd: float
    survey_range: float
    collision_range: float
    lim_factor: float = 1.5
    lims: tuple[float | None, ...] | None = None   # per intermediate beam in increasing angle; None: derived
    forward_slope: ForwardSlope | None = None
    pitch_limit: float = math.radians(30.0)
    trim_pitch: float = 0.0
    max_pitch_step: float = math.inf
    max_speed: float = 0.3
    beam_half_width: float = math.radians(5.0)

    def __post_init__(self) -> None:
        for name in ("z0", "preview", "k_below", "kp", "kd", "survey_range", "collision_range",
                     "lim_factor", "pitch_limit", "trim_pitch", "max_pitch_step", "max_speed",
                     "beam_half_width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a number, got {value!r}")
        for name in ("z0", "preview", "survey_range", "collision_range", "lim_factor", "pitch_limit",
                     "max_speed", "max_pitch_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if self.k_below < 1:
            raise ValueError("eq. 8 needs k >= 1")
        if self.collision_range > self.survey_range:
            raise ValueError("collision_range must not exceed survey_range")
        if self.forward_slope not in (None, "margin", "terrain"):
            raise ValueError("forward_slope must be 'margin' or 'terrain'")

    def eq5_slope(self, law: str) -> ForwardSlope:
        """Eq. 5's b4 for `law` ("tf1": R1/R4 of §4.1, "pursuit": z0/R4 of §4.2) unless forward_slope
        says otherwise."""
        if self.forward_slope is not None:
            return self.forward_slope
        return "terrain" if law == "tf1" else "margin"

    def effective_angles(self, angles: np.ndarray) -> np.ndarray:
        """The fan's angles (rad, down first, forward last) with the intermediate beams at a − σφ."""
        angles = np.array(angles, dtype=float)
        angles[1:-1] = np.maximum(angles[1:-1] - self.beam_half_width, 0.0)
        return angles

    def beam_limits(self, angles: np.ndarray) -> np.ndarray:
        """lim_i of eq. 18 for beams at *nominal* body angles `angles` (rad): given, or
        lim_factor·z0/cos a_i ("both beams should be considered only when the vehicle is near to the
        required altitude": the beam's z projection within lim_factor·z0)."""
        angles = np.asarray(angles, dtype=float).reshape(-1)
        derived = self.lim_factor * self.z0 / np.cos(angles)
        given = self.lims or ()
        return np.array([given[i] if i < len(given) and given[i] is not None else derived[i]
                         for i in range(angles.size)], dtype=float)


# Derived in docs/guidance.md from the linearised guidance + autopilot + vehicle loop
# (`minimum_stable_preview`; U = 1 m/s, the bundled simulations' speed; guidance every 0.4 s,
# autopilot every 0.1 s). The binding bound is the first-version law's (no slope damping):
# λ_min = 5.34 m; velocity pursuit with K_D ≥ 0.5 is stable from 1.7 m. We take λ = 10 m (1.87 λ_min),
# k = 1.5 so that λ / k = 6.7 m stays 1.25 λ_min, K_P = 1 (λ already carries σ0's gain) and K_D = 0.6,
# the value that minimises the loop's spectral radius at λ = 10 m.
SIM_PREVIEW_MIN = 5.34
SIM_PREVIEW = 10.0
SIM_K_BELOW = 1.5
SIM_KD = 0.6
# θref may move at most 10° per guidance sample (25°/s). The eq. 19 autopilot on the open-loop
# unstable stand-in vehicle follows a 10° step without overshoot (docs/plants_dynamics.md), but a
# q0 → q3 switch from a −30° dive to a +30° LOS climb (a 60° step) overshot to 44°, and the swing
# back is fluttering of the autopilot's making, not the guidance's.
SIM_MAX_PITCH_STEP = math.radians(10.0)


def simulation(**overrides) -> GuidanceParams:
    """The simulation's parameters (§4.3): 50 m sonar, inputs 3 and 5 at 25 m, z0 = 10 m (ours)."""
    values = dict(z0=10.0, preview=SIM_PREVIEW, k_below=SIM_K_BELOW, kp=1.0, kd=SIM_KD,
                  survey_range=50.0, collision_range=25.0, max_pitch_step=SIM_MAX_PITCH_STEP)
    values.update(overrides)
    return GuidanceParams(**values)


def tank(survey_range: float = 5.0, collision_range: float = 3.0, **overrides) -> GuidanceParams:
    """The tank's parameters (§7): z0 = 3 m, survey 5 m (or 13 m), collision 3 m (or 5 m).

    λ = 1.5 · z0 · U / v_max = 3 m: the carriage's sampled loop is stable for any λ above a few
    centimetres, so what bounds λ is the speed limit — an altitude error of z0 stays in the linear
    (unsaturated) range of `carriage_speed` with a margin of 1.5 (docs/guidance.md).
    """
    values = dict(z0=3.0, preview=1.5 * 3.0 * 0.2 / 0.3, k_below=SIM_K_BELOW, kp=1.0, kd=SIM_KD,
                  survey_range=survey_range, collision_range=collision_range,
                  pitch_limit=math.atan(0.3 / 0.2))
    values.update(overrides)
    return GuidanceParams(**values)


# --------------------------------------------------------------------------------- eqs. 1, 2, 15

def beam_points(ranges: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 2: body-frame (x_i, z_i) = R_i (sin a_i, cos a_i) of each echo (m; angles rad)."""
    ranges = np.asarray(ranges, dtype=float)
    angles = np.asarray(angles, dtype=float)
    return ranges * np.sin(angles), ranges * np.cos(angles)


def adjacent_slopes(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Eq. 1: b_i = −atan((z_i − z_{i−1}) / (x_i − x_{i−1})) for i = 2..n (rad, nose-up positive).

    `ranges`, `angles` (…, n) in fan order (down first). Returns (…, n − 1): slope i − 1 joins the
    echoes of beams i − 1 and i. A flat bed under a level body gives 0; a bed rising ahead, > 0.

    The paper's tan⁻¹ of the ratio, not the quadrant-aware arctan2: the result is the inclination of
    the line through the two echoes, always in [−π/2, π/2]. When the later beam's echo lands nearer
    in x than the earlier one's (a short 60° echo ahead of a long 30° one) both differences are
    negative, so tan⁻¹ gives a nose-down b_i where arctan2 would give a near-π "slope" that is no
    inclination at all (docs/guidance.md, "Eq. 1 quadrant"). Computed as arctan2 with the sign of Δx
    folded into the numerator over |Δx|: the same value without dividing by zero (Δx = 0: ±π/2).
    """
    x, z = beam_points(ranges, angles)
    dz, dx = np.diff(z, axis=-1), np.diff(x, axis=-1)
    return -np.arctan2(np.where(dx < 0, -dz, dz), np.abs(dx))


def slopes_from_below(r1: float | np.ndarray, ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Eq. 15 generalised: b'_i = −atan((z_i − R1) / x_i), the slope from the echo straight below
    (the z axis's intersection with the bed) to beam i's echo (rad, nose-up positive)."""
    x, z = beam_points(ranges, angles)
    return -np.arctan2(z - np.asarray(r1, dtype=float)[..., None], x)


# ---------------------------------------------------------------------------- eqs. 4, 5, 10–14

def altitude_los(r1: float, z0: float, preview: float) -> float:
    """Eqs. 4 and 10–12: b1 = σ0 = atan((z0 − R1) / λ) — nose up when lower than z0 (rad)."""
    return math.atan2(z0 - r1, preview)


def forward_override(r1: float, r4: float, z0: float, slope: ForwardSlope = "margin") -> float:
    """Eq. 5: Δθ = atan(b4) with b4 = z0 / R4 ("margin") or R1 / R4 ("terrain") (rad)."""
    b4 = (z0 if slope == "margin" else r1) / max(r4, 1e-6)
    return math.atan(b4)


def angle_of_attack(depth_rate: float, speed: float, theta: float) -> float:
    """Eq. 14: α = Ż/U + θ with Ż the depth rate (positive diving): the flight-path angle is −Ż/U
    (climb positive), so α = θ − γ is the nose's angle above the velocity (rad)."""
    return depth_rate / speed + theta


def lead_term(b2: float, b3p: float, r2: float, r3: float, lim2: float, lim3: float) -> float:
    """Eq. 18: σ = b2, b'3, their mean, or 0, by which of R2 ≤ lim2 and R3 ≤ lim3 hold."""
    near2, near3 = r2 <= lim2, r3 <= lim3
    if near2 and near3:
        return 0.5 * (b2 + b3p)
    if near2:
        return b2
    if near3:
        return b3p
    return 0.0


# ----------------------------------------------------------------------------- the two TF laws

@dataclass(frozen=True)
class Fan:
    """The beams the laws use, in fan order: the downward beam first, the forward beam last, the
    intermediate ones between (angles in rad, 0 ≤ a ≤ π/2). `ranges` are the measured slant ranges
    (m; the maximum range where there was no echo), `forward_echo` whether the forward beam returned."""

    ranges: np.ndarray
    angles: np.ndarray
    forward_echo: bool = True
    nominal: np.ndarray | None = None     # the mount angles (rad) before the edge correction

    def __post_init__(self) -> None:
        ranges = np.asarray(self.ranges, dtype=float).reshape(-1)
        angles = np.asarray(self.angles, dtype=float).reshape(-1)
        if ranges.size < 2 or ranges.size != angles.size:
            raise ValueError("a fan needs at least the downward and the forward beam")
        nominal = angles if self.nominal is None else np.asarray(self.nominal, dtype=float).reshape(-1)
        if nominal.size != angles.size:
            raise ValueError("a fan's nominal angles must match its beams")
        object.__setattr__(self, "ranges", ranges)
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "nominal", nominal)

    @property
    def r1(self) -> float:
        """The downward range R1."""
        return float(self.ranges[0])

    @property
    def forward(self) -> float:
        """The forward range (R4 in simulation)."""
        return float(self.ranges[-1])

    @property
    def middle(self) -> tuple[np.ndarray, np.ndarray]:
        """(ranges, angles) of the intermediate beams."""
        return self.ranges[1:-1], self.angles[1:-1]


@dataclass(frozen=True)
class LawOutput:
    """One evaluation of a law: Δθ (rad, relative to the body) and the terms it came from."""

    delta: float
    sigma0: float
    slope: float
    alpha: float
    override: bool


def forward_blocked(fan: Fan, params: GuidanceParams) -> bool:
    """Eq. 5's condition: a forward echo nearer than the collision limit (R4 < limit)."""
    return fan.forward_echo and fan.forward < params.collision_range


def first_version(fan: Fan, params: GuidanceParams) -> LawOutput:
    """§4.1, eqs. 4–8: the first terrain-following law; Δθ relative to the body (rad).

    b1 (eq. 4); the slopes b_i (eq. 1) of the beams ahead are used only when their echo's z
    projection is below z0 (the restrictive criterion); then Δθ = max{k b1, max b_i} (eqs. 6–7, with
    the frames reconciled as in the module doc) with k = k_below if b1 ≥ 0 else 1 (eq. 8); else
    Δθ = b1. R4 < limit overrides with eq. 5, b4 = R1/R4 (§4.1's "terrain slope as reference").
    """
    b1 = altitude_los(fan.r1, params.z0, params.preview)
    if forward_blocked(fan, params):
        return LawOutput(forward_override(fan.r1, fan.forward, params.z0, params.eq5_slope("tf1")),
                         b1, 0.0, 0.0, True)
    # b2, b3 of eq. 1: slopes ending at the intermediate beams (the forward beam has eq. 5).
    slopes = adjacent_slopes(fan.ranges[:-1], fan.angles[:-1])
    _, z = beam_points(*fan.middle)
    usable = z < params.z0                  # a beam without echo reads max range: never usable
    k = params.k_below if b1 >= 0 else 1.0
    if np.any(usable):
        b23 = float(np.max(slopes[usable]))
        return LawOutput(max(k * b1, b23), b1, b23, 0.0, False)
    return LawOutput(b1, b1, 0.0, 0.0, False)


def pursuit(fan: Fan, params: GuidanceParams, alpha: float) -> LawOutput:
    """§4.2, eqs. 9–18: velocity pursuit with a lead term; Δθ relative to the body (rad).

    σ0 (eq. 10–12), σ (eq. 18) from b2 (eq. 1, first intermediate beam) and b'3 (eq. 15, second
    intermediate beam; with a single intermediate beam — the tank's 45° — only its b2 term exists),
    σ_F = K_P σ0 + K_D σ (17), Δθ = σ_F + α (16, 13); R4 < limit overrides with eq. 5. `alpha` is
    eq. 14's angle of attack (0 for the carriage, which commands its velocity directly).
    """
    sigma0 = altitude_los(fan.r1, params.z0, params.preview)
    if forward_blocked(fan, params):
        return LawOutput(forward_override(fan.r1, fan.forward, params.z0, params.eq5_slope("pursuit")),
                         sigma0, 0.0, alpha, True)
    ranges, angles = fan.middle
    lims = params.beam_limits(fan.nominal[1:-1])
    terms = []
    if ranges.size >= 1 and ranges[0] <= lims[0]:
        terms.append(float(adjacent_slopes(fan.ranges[:2], fan.angles[:2])[0]))       # b2
    if ranges.size >= 2 and ranges[1] <= lims[1]:
        terms.append(float(slopes_from_below(fan.r1, ranges[1:2], angles[1:2])[0]))  # b'3
    sigma = float(np.mean(terms)) if terms else 0.0            # eq. 18's four cases
    return LawOutput(params.kp * sigma0 + params.kd * sigma + alpha, sigma0, sigma, alpha, False)


# ---------------------------------------------------------------------- eqs. 3 and 9, the carriage

def pitch_command(theta: float, delta: float, params: GuidanceParams) -> float:
    """Eq. 3: θref = θ0 + θ + Δθ (Δθ relative to the body), bounded by ±pitch_limit (rad)."""
    command = params.trim_pitch + theta + delta
    return float(min(params.pitch_limit, max(-params.pitch_limit, command)))


def limit_pitch_step(previous: float | None, command: float, max_step: float) -> float:
    """θref moved from `previous` (the last sample's θref; None on the first) toward `command` by at
    most `max_step` (rad): the same bound in every pilot, so a maneuver switch is a ramp the
    autopilot can follow, not a step."""
    if previous is None:
        return float(command)
    return float(min(previous + max_step, max(previous - max_step, command)))


def los_target(x: float, z: float, z0: float) -> tuple[float, float]:
    """§4.3: "in all the states, calculations of the LOS angle assume that Ztarget is subtracted by
    the margin z0": the point z0 above (x, z)."""
    return x, z - z0


def los_pitch(x: float, z: float, target_x: float, target_z: float, min_run: float = 1e-3) -> float:
    """Eq. 9 as a nose-up pitch: −σ_abs = atan((Z_G − Z_target) / (X_target − X_G)) (rad).

    The horizontal run is floored at `min_run` (m) so a target overhead or just behind gives a
    steep climb rather than a reversed angle; the caller bounds the command.
    """
    return math.atan2(z - target_z, max(target_x - x, min_run))


def carriage_speed(path_angle: float, forward_speed: float, max_speed: float) -> float:
    """§7: the transversal speed that flies the carriage at `path_angle` (rad, nose-up positive,
    i.e. toward smaller z): v = −U tan(angle), clipped to ±max_speed (m/s, positive toward the bed)."""
    bounded = min(max(path_angle, -1.5), 1.5)  # keep tan finite; |v| is clipped anyway
    return float(np.clip(-forward_speed * math.tan(bounded), -max_speed, max_speed))


# --------------------------------------------------------------- stability of the linearised loop

def pursuit_loop_matrix(preview: float, kp: float = 1.0, kd: float = 0.5, alpha_gain: float = 1.0,
                        guidance_period: float = 0.4, vehicle: VehicleParams | None = None,
                        gains: AutopilotGains | None = None, fast_damping: bool = False) -> np.ndarray:
    """The monodromy matrix of the linearised guidance + autopilot + vehicle over one guidance period.

    Flat bed, vehicle near z0, small angles: R1 − z0 ≈ −e (e the depth error, positive deeper), so
    σ0 ≈ e/λ; α ≈ w/U (eq. 14 with ż ≈ w − Uθ); the beam slopes are −θ (a flat bed seen from a
    pitched body), so σ = −θ when the beams are within lim2, lim3. The guidance sets
    θref = θ + kp·σ0 + kd·σ + alpha_gain·α (eq. 3, 16–17) once per period and holds it; the autopilot
    (eq. 19, limits ignored) runs N = period / autopilot period times in between. State
    (w, q, θ, z, δe(t−1), θref). kd = 0 is the beams-out-of-range case, alpha_gain = 0 with kd = 0 and
    kp = k the first-version law (eq. 4 with gain k). The loop is stable iff the spectral radius < 1.
    """
    vehicle = vehicle or VehicleParams(surge_speed=1.0)
    gains = (gains or AutopilotGains()).for_vehicle(vehicle)
    steps = int(round(guidance_period / gains.period))
    if steps < 1 or abs(steps * gains.period - guidance_period) > 1e-9:
        raise ValueError("the guidance period must be a whole multiple of the autopilot period")
    model = linear_model(vehicle)
    phi, gamma = zoh_discretise(model.a, model.b, gains.period)
    k2 = gains.k2_fast if fast_damping else gains.k2
    # δe = k1 (θref − θ) − k2 q + k3 δe(t−1) as a row over (w, q, θ, z, δp, θref).
    law = np.array([0.0, -k2, -gains.k1, 0.0, gains.k3, gains.k1])
    step = np.zeros((6, 6))
    step[:4, :4] = phi
    step[:4, :] += np.outer(gamma, law)
    step[4, :] = law
    step[5, 5] = 1.0
    sample = np.eye(6)
    u = vehicle.surge_speed
    sample[5, :] = [alpha_gain / u, 0.0, 1.0 - kd, kp / preview, 0.0, 0.0]
    return np.linalg.matrix_power(step, steps) @ sample


def loop_spectral_radius(preview: float, **kwargs) -> float:
    """Largest |eigenvalue| of `pursuit_loop_matrix(preview, **kwargs)`; < 1 means stable."""
    return float(np.max(np.abs(np.linalg.eigvals(pursuit_loop_matrix(preview, **kwargs)))))


def minimum_stable_preview(low: float = 0.05, high: float = 500.0, tolerance: float = 1e-3,
                           **kwargs) -> float:
    """The smallest λ (m) above which the linearised loop is stable (Papoulias 1992's bound).

    Scans λ geometrically from `high` down to the first unstable value, then bisects that bracket.
    Raises ValueError when the loop is unstable even at `high`.
    """
    grid = np.geomspace(high, low, 200)
    if loop_spectral_radius(grid[0], **kwargs) >= 1.0:
        raise ValueError("the loop is unstable even at the largest preview distance")
    stable = grid[0]
    for lam in grid[1:]:
        if loop_spectral_radius(lam, **kwargs) >= 1.0:
            unstable = lam
            break
        stable = lam
    else:
        return float(low)
    while stable - unstable > tolerance:
        middle = 0.5 * (stable + unstable)
        if loop_spectral_radius(middle, **kwargs) < 1.0:
            stable = middle
        else:
            unstable = middle
    return float(stable)


@lru_cache(maxsize=16)
def flight_path_gain(speed: float = 1.0, gains: AutopilotGains | None = None) -> float:
    """γ/θref in steady state of the linear eq. 19 autopilot + vehicle (the stand-in at `speed`
    m/s): the flight-path angle γ = θ − w/U the vehicle holds per radian of a held pitch command.

    It is below 1 twice over: the autopilot's static pitch gain (θ/θref ≈ 0.88 at 1 m/s) and the
    angle of attack a climb needs (w/U). A LOS command taken as a pitch (γ_LOS as θref) therefore
    flies a line ≈ 0.76 as steep as the line of sight; dividing by this gain flies the line itself.
    """
    from aop.plants.autopilot import closed_loop

    vehicle = VehicleParams(surge_speed=float(speed))
    a_cl, b_cl = closed_loop(vehicle, (gains or AutopilotGains()).for_vehicle(vehicle))
    w, _, theta, _ = np.linalg.solve(np.eye(4) - a_cl, b_cl)
    return float(theta - w / vehicle.surge_speed)


def literal_eq6_pitch_loop_gain(vehicle: VehicleParams | None = None,
                                gains: AutopilotGains | None = None) -> float:
    """The steady pitch loop gain if θ were added twice (eq. 6 literally inside eq. 3): θref = 2θ + …,
    so θ → 2 g θ with g the autopilot's static gain; above 1 the pitch diverges."""
    from aop.plants.autopilot import static_pitch_gain

    vehicle = vehicle or VehicleParams(surge_speed=1.0)
    return 2.0 * static_pitch_gain(vehicle, (gains or AutopilotGains()).for_vehicle(vehicle))


@dataclass(frozen=True)
class Percept:
    """One guidance sample's inputs: position (m), pitch θ (rad), depth rate ż (m/s, + diving), the
    ping's ranges (m) and echo flags, and the transducers' actual body angles (deg) at the ping."""

    x: float
    z: float
    theta: float
    depth_rate: float
    ranges: np.ndarray
    echo: np.ndarray
    angles_deg: np.ndarray


def survey_beam_deg(percept: Percept, reference: tuple[float, float], z0: float,
                    limits_deg: tuple[float, float], free_above_m: float = 0.0,
                    half_width_rad: float = math.radians(5.0)) -> float:
    """The steered beam's body angle in survey (test 7): over the reference obstacle, at the lowest
    height above it that the map does not yet know to be free.

    §5: the survey helps the mapper "provide more information about a particular site of the
    terrain", the steerable beam being "an action with the same purpose"; §7: the search for free
    spaces "finishes as soon as enough free spaces are found". The mapper's question is the free
    space *over* the highest obstacle, inside its window (Fig. 6), and the vehicle passes z0 over
    it, so the beam looks on the reference's vertical at the frontier of the free space the mapper
    last reported (`free_above_m`, the height of FREE cells directly above the obstacle), within
    [h_min, z0]: h_min = r tan σφ + 0.1 m keeps the beam's lower edge over the obstacle's top at
    the range r (no echo from the obstacle itself, so the sector marks the cells over it free).
    Each ping extends the known free column upward until it reaches z0. Aiming at the LOS target z0
    *above* the obstacle instead sends the beam past the window into the tank's far side.
    Clamped to the motor's travel `limits_deg`.
    """
    x, z = reference
    r = math.hypot(x - percept.x, z - percept.z)
    floor = r * math.tan(half_width_rad) + 0.1
    height = min(z0, max(floor, free_above_m if math.isfinite(free_above_m) else 0.0))
    world = math.degrees(math.atan2(x - percept.x, (z - height) - percept.z))
    low, high = limits_deg
    return float(min(high, max(low, world - math.degrees(percept.theta))))


Platform = Literal["vehicle", "carriage"]
TerrainLaw = Literal["tf1", "pursuit"]


@dataclass(frozen=True)
class BeamLayout:
    """Which transducer plays which role, from their nominal body angles (degrees).

    down: the beam at 0° (R1); forward: the beam at 90° (R4, possibly steerable); middle: the beams
    strictly between, in increasing angle (R2, R3; the tank's 45°). Beams outside [0°, 90°] (the
    tank's upward sounder) are not used by the laws.
    """

    down: int
    forward: int
    middle: tuple[int, ...]
    nominal_deg: tuple[float, ...]

    @classmethod
    def from_angles(cls, angles_deg) -> "BeamLayout":
        """The layout of transducers mounted at `angles_deg`; needs a 0° and a 90° beam."""
        angles = [float(a) for a in angles_deg]
        try:
            down, forward = angles.index(0.0), angles.index(90.0)
        except ValueError:
            raise ValueError("the laws need a downward (0°) and a forward (90°) beam") from None
        middle = tuple(sorted((i for i, a in enumerate(angles) if 0.0 < a < 90.0), key=angles.__getitem__))
        return cls(down, forward, middle, tuple(angles))

    @property
    def fan_indices(self) -> tuple[int, ...]:
        """Indices in fan order: down, middle…, forward."""
        return (self.down, *self.middle, self.forward)


class PilotLaws:
    """The laws of one platform and terrain-following law, applied to a `Percept`: the fan, the
    terrain-following command, the LOS toward a point, the bounds, the forward echo's point. Both
    the reference pilots (agents/cooperative.py) and the AOP pilot's primitives (agents/pilot.py)
    use them; they decide nothing."""

    def __init__(self, params: GuidanceParams, layout: BeamLayout, law: TerrainLaw,
                 platform: Platform, speed: float) -> None:
        if law not in ("tf1", "pursuit") or platform not in ("vehicle", "carriage"):
            raise ValueError("law must be 'tf1' or 'pursuit', platform 'vehicle' or 'carriage'")
        if not speed > 0:
            raise ValueError("the forward speed must be positive")
        self.params, self.layout, self.law, self.platform, self.speed = params, layout, law, platform, speed
        # The LOS of §4.3 is a line to fly: the vehicle's pitch command is the LOS angle over the
        # steady flight-path gain (`flight_path_gain`); the carriage commands its path directly.
        self.path_gain = flight_path_gain(speed) if platform == "vehicle" else 1.0

    def fan(self, percept: Percept) -> Fan:
        """The law's fan (down, middle…, forward) at the nominal angles, edge-corrected (GuidanceParams)."""
        order = list(self.layout.fan_indices)
        nominal = np.radians([self.layout.nominal_deg[i] for i in order])
        return Fan(np.asarray(percept.ranges, float)[order], self.params.effective_angles(nominal),
                   bool(np.asarray(percept.echo)[self.layout.forward]) and self.forward_looking(percept),
                   nominal)

    def forward_looking(self, percept: Percept) -> bool:
        """The forward beam is at its nominal angle (within 1°): it sees obstacles ahead."""
        actual = float(np.asarray(percept.angles_deg)[self.layout.forward])
        return abs(actual - self.layout.nominal_deg[self.layout.forward]) <= 1.0

    def terrain_following(self, percept: Percept) -> tuple[float, LawOutput]:
        """(absolute command angle, law output) of the terrain-following law (eq. 3)."""
        fan = self.fan(percept)
        if self.law == "tf1":
            out = first_version(fan, self.params)
        else:
            # The carriage commands its velocity directly and does not pitch: no angle of attack.
            alpha = (angle_of_attack(percept.depth_rate, self.speed, percept.theta)
                     if self.platform == "vehicle" else 0.0)
            out = pursuit(fan, self.params, alpha)
        theta = percept.theta if self.platform == "vehicle" else 0.0
        return pitch_command(theta, out.delta, self.params), out

    def los(self, percept: Percept, point: tuple[float, float]) -> tuple[float, tuple[float, float]]:
        """(bounded LOS command, LOS target) toward `point` less the margin z0 (eq. 9, §4.3)."""
        target = los_target(point[0], point[1], self.params.z0)
        rise = percept.z - target[1]                  # > 0: the target is above the vehicle
        if rise >= 0.0:
            path = los_pitch(percept.x, percept.z, *target)
        else:
            # §4.3's LOS "turns up" the vehicle. Toward a target below it, eq. 9's line would hold
            # the vehicle over the bed all the way down to the target; the vehicle already has z0
            # over the obstacle there, so the term holds only the target's level (as eq. 4 holds
            # z0, with the preview λ): the same angle as the line at the level, 0, so continuous.
            path = math.atan2(rise, self.params.preview)
        angle = self.params.trim_pitch + path / self.path_gain
        return self.bound(angle), target

    def los_angle(self, percept: Percept, point: tuple[float, float]) -> float:
        """The unbounded angle of eq. 9's line to z0 above `point` (rad, climb positive): what "the
        LOS is steeper" compares (two bounded commands at the pitch limit would compare equal)."""
        return los_pitch(percept.x, percept.z, *los_target(point[0], point[1], self.params.z0))

    def climb_limit(self) -> float:
        """The steepest steady flight-path angle (rad): the pitch limit times the flight-path gain
        (the carriage: its path-angle bound atan(v_max / U))."""
        return (self.params.pitch_limit - self.params.trim_pitch) * self.path_gain

    def rise_limit(self, period_s: float) -> float:
        """How far above the vehicle (m) a LOS target may lie and still be reached by a climb begun
        at the collision limit (inputs 3 and 5): the steepest climb (`climb_limit`) over that
        distance, less the run spent ramping the command up to it (`max_pitch_step` per guidance
        sample of `period_s`, flown at half the climb on average; the carriage has no ramp)."""
        p = self.params
        steps = 0 if math.isinf(p.max_pitch_step) else math.ceil((p.pitch_limit - p.trim_pitch) / p.max_pitch_step)
        ramp_run = steps * period_s * self.speed
        return max(0.0, p.collision_range - ramp_run / 2.0) * math.tan(self.climb_limit())

    def bound(self, angle: float) -> float:
        """The command within ±pitch_limit."""
        return float(min(self.params.pitch_limit, max(-self.params.pitch_limit, angle)))

    def speed_for(self, angle: float) -> float | None:
        """The carriage's transversal speed for a path angle (None for the vehicle)."""
        if self.platform == "vehicle":
            return None
        return carriage_speed(angle, self.speed, self.params.max_speed)

    def forward_point(self, percept: Percept) -> tuple[float, float] | None:
        """World (x, z) of the forward echo on the beam's axis, or None when it has none."""
        i = self.layout.forward
        if not bool(np.asarray(percept.echo)[i]):
            return None
        a = math.radians(float(np.asarray(percept.angles_deg)[i])) + percept.theta
        r = float(np.asarray(percept.ranges)[i])
        return percept.x + r * math.sin(a), percept.z + r * math.cos(a)
