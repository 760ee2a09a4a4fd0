"""The vehicle's vertical plane: constant surge, linear coupled heave and pitch, elevator actuator.

Conventions (shared by the world): world x forward, z depth positive downwards; pitch θ positive nose
up, q = dθ/dt; body x = (cos θ, −sin θ) and body z = (sin θ, cos θ) in world (x, z) components; the
heave velocity w is the velocity along body z (positive towards the vehicle's belly). The elevator
angle δe is positive when it makes a **nose-up** pitching moment (the opposite of the SNAME stern-plane
sign δs of the source of the coefficients, so δe = −δs); then eq. 19 of the paper needs positive gains.

Dynamics (linearised about level flight at the constant surge U, x_G = 0, centre of buoyancy at the
origin; the standard dive-plane model of Prestero 2001, ch. 6):

    (m − Z_ẇ) ẇ − Z_q̇ q̇ = Z_w w + (m U + Z_q) q + Z_δ δs + F_b
    −M_ẇ ẇ + (I_yy − M_q̇) q̇ = M_w w + M_q q − z_G W θ + M_δ δs
    θ̇ = q

with Z_w = Z_uw U, Z_q = Z_uq U, M_w = M_uw U, M_q = M_uq U, Z_δ = Z_uuδs U², M_δ = M_uuδs U², and F_b =
W − B the net downward hydrostatic force (0 for a trimmed, neutrally buoyant vehicle). The kinematics
are kept nonlinear:

    ẋ = U cos θ + w sin θ,     ż = −U sin θ + w cos θ     (so nose up, θ > 0, reduces depth).

Integration: the linear part (w, q, θ) is advanced with its exact zero-order-hold discretisation
(the elevator held over the step), through a matrix exponential computed here by scaling and
squaring with a Padé approximant; the position is then integrated with Simpson's rule over the exact
(w, θ) at the start, middle and end of the step (local error O(dt⁵)).

The coefficients are Prestero's for the REMUS AUV; they stand in for the Pteroa-150, whose derivatives
the paper does not give (see docs/plants_dynamics.md).

Two physical limits the linear model does not know about are enforced on top of it:

- **the sea surface** (`Vehicle(surface=0.0)`): the hull cannot rise above it. A step that would end
  above the surface ends *at* it: the depth is held there and the vertical velocity is zero (ż = 0)
  while the dynamics keep pushing upward; the hydrodynamic states (w, q, θ) keep following the
  submerged model (the vehicle slides along the surface, pressed up by its pitch or its buoyancy)
  until they turn ż downward again and the vehicle leaves the surface;
- **the model's envelope** (`VehicleParams.max_pitch`, `max_attack_angle`): the derivatives are
  linearised about level flight, valid at small angles of attack; past vertical (|θ| > 90°) the
  constant-surge kinematics loop the vehicle. A step that ends outside the envelope (or with a
  non-finite state) raises `VehicleDiverged` instead of reporting numbers that mean nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from aop.plants.errors import InputError

#: Column order of a vehicle state array (one row per vehicle in the batched form).
STATE_FIELDS = ("x", "z", "theta", "w", "q")
X, Z, THETA, W, Q = range(5)

#: Order of the linear model's state (see `linear_model`).
LINEAR_STATE_FIELDS = ("w", "q", "theta", "z")


# --------------------------------------------------------------------------------------------------
# Matrix exponential and zero-order-hold discretisation (scipy is not a dependency).

# Padé(6, 6) coefficients c_k = (2p − k)! p! / ((2p)! k! (p − k)!), p = 6.
_PADE6 = (1.0, 1 / 2, 5 / 44, 1 / 66, 1 / 792, 1 / 15840, 1 / 665280)


def matrix_exponential(a: np.ndarray) -> np.ndarray:
    """exp(a) of a square matrix, by scaling and squaring with a diagonal Padé(6, 6) approximant.

    The matrix is scaled by 2⁻ˢ until its 1-norm is at most 0.5 (where the Padé(6, 6) error is below
    1e-16 relative), the approximant is evaluated and squared s times. Accurate to a few ulps for the
    small, well-conditioned matrices of this module.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"matrix_exponential needs a square matrix, got shape {a.shape}")
    norm = np.linalg.norm(a, 1)
    squarings = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = a / (2.0 ** squarings)
    identity = np.eye(a.shape[0])
    numerator = identity * _PADE6[0]
    denominator = identity * _PADE6[0]
    power = identity
    for k in range(1, len(_PADE6)):
        power = power @ scaled
        numerator = numerator + _PADE6[k] * power
        denominator = denominator + ((-1) ** k) * _PADE6[k] * power
    result = np.linalg.solve(denominator, numerator)
    for _ in range(squarings):
        result = result @ result
    return result


def zoh_discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation (Φ, Γ) of ẋ = A x + B u over a step `dt`.

    Φ = exp(A dt), Γ = ∫₀^dt exp(A s) ds B, both read off one exponential of the block matrix
    [[A, B], [0, 0]] dt. `b` may be 1-D (one input) or 2-D (n × m); Γ has the same shape.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    b2 = b.reshape(a.shape[0], -1)
    n, m = b2.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a * dt
    block[:n, n:] = b2 * dt
    e = matrix_exponential(block)
    return e[:n, :n], e[:n, n:].reshape(b.shape)


# --------------------------------------------------------------------------------------------------
# Parameters and the linear model.


@dataclass(frozen=True)
class VehicleParams:
    """The vertical-plane model's parameters (SI units, angles in radians).

    Defaults: Prestero 2001 (REMUS), Tables 4.x / Appendix — mass, inertia, z_G and weight, the added
    masses and the combined lift/added-mass cross terms, the stern-plane coefficients; U is REMUS's
    nominal 1.5 m/s. `buoyancy_excess` is B − W in newtons (> 0: the vehicle tends to rise); 0 keeps
    the model about a neutrally buoyant trim. Elevator limits are ours (not published for either
    vehicle): ±25° and 60°/s (a 30°/s servo cannot hold the open-loop unstable pitch mode through large steps).
    """

    surge_speed: float = 1.5            # U, m/s
    mass: float = 30.48                 # m, kg
    weight: float = 299.0               # W, N
    inertia_yy: float = 3.45            # I_yy, kg m²
    z_g: float = 1.96e-2                # centre of gravity below the centre of buoyancy, m
    z_wdot: float = -35.5               # Z_ẇ, kg
    z_qdot: float = -1.93               # Z_q̇, kg m/rad
    m_wdot: float = -1.93               # M_ẇ, kg m
    m_qdot: float = -4.88               # M_q̇, kg m²/rad
    z_uw: float = -28.6                 # Z_uw, kg/m
    z_uq: float = -5.22                 # Z_uq, kg/rad
    m_uw: float = 24.0                  # M_uw, kg
    m_uq: float = -2.0                  # M_uq, kg m/rad
    z_uu_delta: float = -9.64           # Z_uuδs, kg/(m rad)
    m_uu_delta: float = -6.15           # M_uuδs, kg/rad
    buoyancy_excess: float = 0.0        # B − W, N
    elevator_limit: float = math.radians(25.0)       # |δe| ≤ this, rad
    elevator_rate_limit: float = math.radians(60.0)  # |dδe/dt| ≤ this, rad/s
    max_pitch: float = math.radians(90.0)             # |θ| beyond this: outside the model, rad
    max_attack_angle: float = math.radians(30.0)      # |atan(w/U)| beyond this: outside the model, rad

    def __post_init__(self) -> None:
        for name in ("surge_speed", "mass", "weight", "inertia_yy", "elevator_limit",
                     "elevator_rate_limit", "max_pitch", "max_attack_angle"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError("<vehicle parameters>", 0, f"{name} must be a positive number, got {value!r}")
        if self.mass - self.z_wdot <= 0 or self.inertia_yy - self.m_qdot <= 0:
            raise InputError("<vehicle parameters>", 0,
                             "the mass and inertia including added mass (m − Z_ẇ, I_yy − M_q̇) must be positive")


@dataclass(frozen=True)
class LinearModel:
    """ẋ = A x + B δe + d of the state (w, q, θ, z), linearised also in the kinematics (ż ≈ w − U θ).

    `dynamics` is the (w, q, θ) block the vehicle integrates exactly; the last row adds the
    small-angle depth kinematics used by the navigation filter and by reference solutions.
    """

    a: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    d: np.ndarray = field(repr=False)

    @property
    def dynamics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, d) restricted to (w, q, θ)."""
        return self.a[:3, :3], self.b[:3], self.d[:3]


def linear_model(params: VehicleParams) -> LinearModel:
    """The linear model (A, B, d) of `params` about level flight, state order LINEAR_STATE_FIELDS.

    B is per radian of elevator δe (nose-up positive); d is the constant drift from buoyancy_excess.
    """
    return _linear_model_cached(params)


@lru_cache(maxsize=64)
def _linear_model_cached(p: VehicleParams) -> LinearModel:
    u = p.surge_speed
    mass_matrix = np.array([[p.mass - p.z_wdot, -p.z_qdot],
                            [-p.m_wdot, p.inertia_yy - p.m_qdot]])
    # Right-hand sides as linear functions of (w, q, θ), the elevator, and the constant force.
    stiffness = np.array([[p.z_uw * u, p.mass * u + p.z_uq * u, 0.0],
                          [p.m_uw * u, p.m_uq * u, -p.z_g * p.weight]])
    control = -np.array([p.z_uu_delta * u * u, p.m_uu_delta * u * u])   # δe = −δs
    constant = np.array([-p.buoyancy_excess, 0.0])                      # B − W acts upwards (−z)
    a = np.zeros((4, 4))
    b = np.zeros(4)
    d = np.zeros(4)
    a[:2, :3] = np.linalg.solve(mass_matrix, stiffness)
    b[:2] = np.linalg.solve(mass_matrix, control)
    d[:2] = np.linalg.solve(mass_matrix, constant)
    a[2, 1] = 1.0                       # θ̇ = q
    a[3, 0], a[3, 2] = 1.0, -u          # ż ≈ w − U θ
    for arr in (a, b, d):
        arr.setflags(write=False)
    return LinearModel(a, b, d)


@dataclass(frozen=True)
class TrimCondition:
    """Level flight at constant depth: pitch θ0 (eq. 3's trimming angle), heave w0, elevator δ0."""

    theta: float
    w: float
    elevator: float


def trim_condition(params: VehicleParams) -> TrimCondition:
    """The steady level flight (ẇ = q̇ = q = 0 and ż = 0) that balances `buoyancy_excess`.

    Solves the heave and pitch balances with w = U tan θ ≈ U θ; for a neutrally buoyant vehicle
    every value is 0. Raises InputError when the elevator needed exceeds its limit.
    """
    model = linear_model(params)
    a, b, d = model.dynamics
    u = params.surge_speed
    # Unknowns (θ, δ): w = U θ, and the first two rows of A (w, 0, θ) + B δ + d = 0.
    lhs = np.column_stack([a[:2, 0] * u + a[:2, 2], b[:2]])
    theta, elevator = np.linalg.solve(lhs, -d[:2])
    if abs(elevator) > params.elevator_limit:
        raise InputError("<vehicle parameters>", 0,
                         f"no trim within the elevator limit: buoyancy_excess {params.buoyancy_excess} N needs "
                         f"{math.degrees(elevator):.1f}° of elevator")
    return TrimCondition(theta=float(theta), w=float(u * theta), elevator=float(elevator))


# --------------------------------------------------------------------------------------------------
# Stepping (batched over vehicles; the single vehicle is a batch of one).


@dataclass(frozen=True)
class _StepMatrices:
    phi_half: np.ndarray
    gamma_half: np.ndarray
    drift_half: np.ndarray
    phi: np.ndarray
    gamma: np.ndarray
    drift: np.ndarray


@lru_cache(maxsize=256)
def _step_matrices(params: VehicleParams, dt: float) -> _StepMatrices:
    a, b, d = linear_model(params).dynamics
    inputs = np.column_stack([b, d])     # the constant force is a second, unit input
    phi_h, gam_h = zoh_discretise(a, inputs, dt / 2)
    phi, gam = zoh_discretise(a, inputs, dt)
    return _StepMatrices(phi_h, gam_h[:, 0], gam_h[:, 1], phi, gam[:, 0], gam[:, 1])


def limit_elevator(params: VehicleParams, current: np.ndarray | float, command: np.ndarray | float,
                   dt: float) -> np.ndarray:
    """The elevator after `dt` of slewing from `current` towards `command`: rate-limited, saturated.

    Vectorised over vehicles. The servo moves at most elevator_rate_limit·dt and never beyond
    ±elevator_limit.
    """
    current = np.asarray(current, dtype=float)
    command = np.clip(np.asarray(command, dtype=float), -params.elevator_limit, params.elevator_limit)
    max_move = params.elevator_rate_limit * dt
    return np.clip(current + np.clip(command - current, -max_move, max_move),
                   -params.elevator_limit, params.elevator_limit)


def step_states(params: VehicleParams, states: np.ndarray, elevator: np.ndarray | float,
                dt: float, surface: float | None = None) -> np.ndarray:
    """Advance vehicle states (n × 5, columns STATE_FIELDS) by `dt` with the elevator held (rad).

    `elevator` is the actual (already limited) elevator angle, one per vehicle or one for all. Exact
    for (w, q, θ); Simpson's rule for (x, z). `surface`: the sea surface's depth, or None; a depth
    that would end above it ends at it (the module's docstring). Returns a new array; `states` is
    not modified. The envelope is not checked here (see `envelope_violation`).
    """
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt!r}")
    states = np.atleast_2d(np.asarray(states, dtype=float))
    mats = _step_matrices(params, float(dt))
    elevator = np.broadcast_to(np.asarray(elevator, dtype=float), (states.shape[0],))
    dyn0 = states[:, [W, Q, THETA]]
    dyn_half = dyn0 @ mats.phi_half.T + np.outer(elevator, mats.gamma_half) + mats.drift_half
    dyn1 = dyn0 @ mats.phi.T + np.outer(elevator, mats.gamma) + mats.drift
    u = params.surge_speed

    def velocity(dyn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w, theta = dyn[:, 0], dyn[:, 2]
        c, s = np.cos(theta), np.sin(theta)
        return u * c + w * s, -u * s + w * c

    vx0, vz0 = velocity(dyn0)
    vxh, vzh = velocity(dyn_half)
    vx1, vz1 = velocity(dyn1)
    out = np.empty_like(states)
    out[:, X] = states[:, X] + dt / 6 * (vx0 + 4 * vxh + vx1)
    out[:, Z] = states[:, Z] + dt / 6 * (vz0 + 4 * vzh + vz1)
    if surface is not None:
        out[:, Z] = np.maximum(out[:, Z], surface)
    out[:, W] = dyn1[:, 0]
    out[:, Q] = dyn1[:, 1]
    out[:, THETA] = dyn1[:, 2]
    return out


class VehicleDiverged(RuntimeError):
    """The vehicle's state left the envelope where its model holds (or is not finite): the run
    cannot go on and mean anything. `time` (s) and `reason` say when and what."""

    def __init__(self, time: float, reason: str) -> None:
        self.time = float(time)
        self.reason = reason
        super().__init__(f"the vehicle left its model's envelope at t = {time:.2f} s: {reason} "
                         "(docs/plants_dynamics.md, 'Envelope')")


def envelope_violation(params: VehicleParams, state: np.ndarray) -> str | None:
    """What is wrong with one state row (x, z, θ, w, q) against the model's envelope, or None.

    Not finite; |θ| > max_pitch; |atan(w/U)| > max_attack_angle (compared as |w| > U tan(limit))."""
    x, z, theta, w, q = (float(v) for v in state)
    if not all(math.isfinite(v) for v in (x, z, theta, w, q)):
        return f"the state is not finite (x {x}, z {z}, pitch {theta}, heave {w}, pitch rate {q})"
    if abs(theta) > params.max_pitch:
        return (f"pitch {math.degrees(theta):.1f}° is beyond ±{math.degrees(params.max_pitch):.0f}° "
                f"(heave {w:.2f} m/s, pitch rate {math.degrees(q):.1f}°/s)")
    if abs(w) > params.surge_speed * _tan_limit(params.max_attack_angle):
        attack = math.degrees(math.atan2(w, params.surge_speed))
        return (f"angle of attack {attack:.1f}° is beyond ±{math.degrees(params.max_attack_angle):.0f}° "
                f"(pitch {math.degrees(theta):.1f}°, heave {w:.2f} m/s)")
    return None


def _tan_limit(angle: float) -> float:
    return math.tan(angle) if angle < math.pi / 2 else math.inf


def depth_rate(params: VehicleParams, states: np.ndarray) -> np.ndarray:
    """ż = −U sin θ + w cos θ of each state row (m/s, positive when diving)."""
    states = np.atleast_2d(states)
    return -params.surge_speed * np.sin(states[:, THETA]) + states[:, W] * np.cos(states[:, THETA])


@dataclass(frozen=True)
class VehicleState:
    """One vehicle's state: position (m), pitch θ (rad, nose up), heave w (m/s), pitch rate q (rad/s)."""

    x: float = 0.0
    z: float = 0.0
    theta: float = 0.0
    w: float = 0.0
    q: float = 0.0

    def as_array(self) -> np.ndarray:
        """The state as a length-5 array in STATE_FIELDS order."""
        return np.array([self.x, self.z, self.theta, self.w, self.q])

    @classmethod
    def from_array(cls, row: np.ndarray) -> VehicleState:
        """The state of a length-5 array in STATE_FIELDS order."""
        return cls(*(float(v) for v in row))


class Vehicle:
    """One vehicle: its state, its elevator servo and the time integrated so far.

    `step(dt, elevator)` first slews the servo towards the commanded angle (rate limit, saturation),
    then holds it for the step. `pitch` and `position` are what the echo sounders need.

    `surface`: the depth of the sea surface (0 in a scenario), or None for unbounded water (the
    default, for the tests of the dynamics alone). `at_surface` says whether the last step ended
    held at it. A step that ends outside the model's envelope raises VehicleDiverged and leaves
    the vehicle as it was.
    """

    def __init__(self, params: VehicleParams | None = None, state: VehicleState | None = None,
                 elevator: float = 0.0, surface: float | None = None) -> None:
        self.params = params or VehicleParams()
        self._state = (state or VehicleState()).as_array()
        self.elevator = float(np.clip(elevator, -self.params.elevator_limit, self.params.elevator_limit))
        self.time = 0.0
        if surface is not None and not math.isfinite(surface):
            raise ValueError(f"surface must be a finite depth or None, got {surface!r}")
        self.surface = None if surface is None else float(surface)
        if self.surface is not None and self._state[Z] < self.surface:
            raise ValueError(f"the vehicle starts above the sea surface (z {self._state[Z]:g} m < "
                             f"{self.surface:g} m)")
        self.at_surface = self.surface is not None and self._state[Z] == self.surface
        self._heave_limit = self.params.surge_speed * _tan_limit(self.params.max_attack_angle)

    @property
    def state(self) -> VehicleState:
        """The current true state."""
        return VehicleState.from_array(self._state)

    @property
    def pitch(self) -> float:
        """θ, rad, positive nose up."""
        return float(self._state[THETA])

    @property
    def position(self) -> tuple[float, float]:
        """(x, z) in metres, z positive downwards."""
        return float(self._state[X]), float(self._state[Z])

    @property
    def depth_rate(self) -> float:
        """ż, m/s, positive when diving; never negative while held at the surface."""
        rate = float(depth_rate(self.params, self._state)[0])
        return max(rate, 0.0) if self.at_surface else rate

    def step(self, dt: float, elevator: float) -> VehicleState:
        """Command the elevator (rad, nose-up positive), integrate `dt` seconds, return the new state.

        Raises VehicleDiverged when the new state is outside the model's envelope."""
        fast = _step_one(self.params, self._state, self.elevator, elevator, dt, self.surface)
        if fast is None:   # NaN, infinities or a bad dt: the array functions say what is wrong
            new_elevator = float(limit_elevator(self.params, self.elevator, elevator, dt))
            row = step_states(self.params, self._state, new_elevator, dt, self.surface)[0]
        else:
            new_elevator, row = fast
        # the common case in two comparisons (NaN fails them too); the message only when it fails
        if not (abs(row[THETA]) <= self.params.max_pitch and abs(row[W]) <= self._heave_limit
                and abs(row[Q]) < math.inf and abs(row[X]) < math.inf and abs(row[Z]) < math.inf):
            problem = envelope_violation(self.params, row)
            if problem is not None:
                raise VehicleDiverged(self.time + dt, problem)
        self.elevator = new_elevator
        self._state = np.array(row, dtype=float)
        self.time += dt
        self.at_surface = self.surface is not None and self._state[Z] <= self.surface
        return VehicleState(*(float(v) for v in row))


def _clip(value: float, low: float, high: float) -> float:
    """np.clip of one float (not NaN), the same way round: `low` first, then `high`, keeping the
    value on a tie (so signed zeros come out as numpy's)."""
    value = low if value < low else value
    return high if value > high else value


def _step_one(params: VehicleParams, state: np.ndarray, current: float, command: float,
              dt: float, surface: float | None = None) -> tuple[float, list[float]] | None:
    """`limit_elevator` then `step_states` for one vehicle, bit for bit the same numbers: the two
    3 × 3 products stay numpy's (same BLAS call, same rounding); the rest is the same float
    arithmetic in the same order on Python floats (math.cos/sin give numpy's values here — the
    tests check it). Returns (elevator, state row), or None when an input is NaN or infinite or dt
    is not positive (the caller then takes the array path)."""
    command = float(command)
    if not (dt > 0 and command == command and current == current):
        return None
    lim = params.elevator_limit
    max_move = params.elevator_rate_limit * dt
    command = _clip(command, -lim, lim)
    elevator = _clip(current + _clip(command - current, -max_move, max_move), -lim, lim)
    mats = _step_matrices(params, float(dt))
    dyn0 = state[[W, Q, THETA]]
    w_h, _, th_h = (dyn0 @ mats.phi_half.T + elevator * mats.gamma_half + mats.drift_half).tolist()
    w1, q1, th1 = (dyn0 @ mats.phi.T + elevator * mats.gamma + mats.drift).tolist()
    x0, z0, th0, w0 = state[X].item(), state[Z].item(), state[THETA].item(), state[W].item()
    u = params.surge_speed
    try:
        c0, s0, ch, sh, c1, s1 = (math.cos(th0), math.sin(th0), math.cos(th_h), math.sin(th_h),
                                  math.cos(th1), math.sin(th1))
    except ValueError:      # an infinite angle
        return None
    row = [0.0] * 5
    row[X] = x0 + dt / 6 * ((u * c0 + w0 * s0) + 4 * (u * ch + w_h * sh) + (u * c1 + w1 * s1))
    row[Z] = z0 + dt / 6 * ((-u * s0 + w0 * c0) + 4 * (-u * sh + w_h * ch) + (-u * s1 + w1 * c1))
    if surface is not None and row[Z] < surface:
        row[Z] = surface
    row[W], row[Q], row[THETA] = w1, q1, th1
    return elevator, row
