"""Navigation: Kalman filters (filterpy) that estimate what the guidance needs from noisy sensors.

Vehicle: state (w, q, θ, z) — the vehicle's linear model (plants/vehicle.py, `linear_model`, with the
small-angle depth kinematics ż ≈ w − U θ), discretised exactly (zero-order hold) at the filter's
period, with the elevator as the control input. Measurements: a depth gauge (z), a pitch sensor (θ)
and a rate gyro (q), each with Gaussian noise of a configurable standard deviation. Process noise: a
white heave force and pitch moment (unmodelled hydrodynamics and waves) per unit mass / inertia,
discretised with Van Loan's method. Forward position x is dead-reckoned from the estimate
(ẋ = U cos θ + w sin θ): no sensor observes it.

Carriage: state (x, vx, z, vz) with x at constant speed and vz the first-order lag of the held
transversal reference (plants/carriage.py), measured by the wheel-shaft encoders.

Both expose `predict(u)`, `update(measurement)` and `estimate` → NavigationEstimate(x, z, θ, q, ż).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from aop.plants.carriage import CarriageParams, CarriageState
from aop.plants.vehicle import (LINEAR_STATE_FIELDS, VehicleParams, VehicleState, linear_model,
                                matrix_exponential, zoh_discretise)


@dataclass(frozen=True)
class NavigationEstimate:
    """What the guidance uses: position x, z (m), pitch θ (rad), pitch rate q (rad/s), depth rate ż (m/s)."""

    x: float
    z: float
    theta: float
    q: float
    z_rate: float


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the vehicle's sensors (SI units).

    Defaults (ours, typical of small-AUV sensors): depth gauge 0.05 m (0.1 % of a 50 m full scale),
    pitch sensor 0.5°, rate gyro 0.2°/s.
    """

    depth_std: float = 0.05
    pitch_std: float = math.radians(0.5)
    rate_std: float = math.radians(0.2)

    @property
    def covariance(self) -> np.ndarray:
        """R: the diagonal measurement covariance of [z, θ, q]."""
        return np.diag([self.depth_std, self.pitch_std, self.rate_std]) ** 2


class NoisySensors:
    """Turns the vehicle's true state into the measurement vector [z, θ, q] with seeded noise."""

    def __init__(self, noise: SensorNoise | None = None, rng: np.random.Generator | None = None) -> None:
        self.noise = noise or SensorNoise()
        if rng is None:
            raise ValueError("NoisySensors needs a numpy Generator (rng) for its noise")
        self._rng = rng
        self._std = np.sqrt(np.diag(self.noise.covariance))

    def measure(self, state: VehicleState) -> np.ndarray:
        """One reading [depth (m), pitch (rad), pitch rate (rad/s)] of `state`."""
        truth = np.array([state.z, state.theta, state.q])
        return truth + self._rng.standard_normal(3) * self._std


def _van_loan(a: np.ndarray, g: np.ndarray, qc: np.ndarray, dt: float) -> np.ndarray:
    """Q = ∫₀^dt e^(A s) G Qc Gᵀ e^(Aᵀ s) ds, from one exponential of [[−A, G Qc Gᵀ], [0, Aᵀ]] dt."""
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a * dt
    block[:n, n:] = g @ qc @ g.T * dt
    block[n:, n:] = a.T * dt
    e = matrix_exponential(block)
    phi_t = e[n:, n:]
    q = phi_t.T @ e[:n, n:]
    return (q + q.T) / 2


_W, _Q, _THETA, _Z = (LINEAR_STATE_FIELDS.index(name) for name in ("w", "q", "theta", "z"))


class VehicleNavigator:
    """A KalmanFilter over (w, q, θ, z) with the elevator as control, plus dead-reckoned x.

    dt: the filter period (s); every `predict` advances exactly dt. heave_accel_std (m/s² per √Hz)
    and pitch_accel_std (rad/s² per √Hz): the process noise densities. The initial covariance is
    diag(initial_std)² over (w, q, θ, z).
    """

    def __init__(self, params: VehicleParams, dt: float, initial: VehicleState | None = None,
                 noise: SensorNoise | None = None, heave_accel_std: float = 0.05,
                 pitch_accel_std: float = 0.02,
                 initial_std: tuple[float, float, float, float] = (0.2, 0.05, 0.1, 1.0)) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        self.params = params
        self.dt = float(dt)
        self.noise = noise or SensorNoise()
        model = linear_model(params)
        phi, gamma = zoh_discretise(model.a, np.column_stack([model.b, model.d]), self.dt)
        kf = KalmanFilter(dim_x=4, dim_z=3, dim_u=1)
        kf.F = phi
        kf.B = gamma[:, :1]
        self._drift = gamma[:, 1]             # the constant buoyancy force's effect per step
        kf.H = np.zeros((3, 4))
        kf.H[0, _Z] = kf.H[1, _THETA] = kf.H[2, _Q] = 1.0
        kf.R = self.noise.covariance
        g = np.zeros((4, 2))
        g[_W, 0] = g[_Q, 1] = 1.0
        kf.Q = _van_loan(model.a, g, np.diag([heave_accel_std, pitch_accel_std]) ** 2, self.dt)
        start = initial or VehicleState()
        kf.x = np.array([start.w, start.q, start.theta, start.z], dtype=float)
        kf.P = np.diag(np.asarray(initial_std, dtype=float) ** 2)
        self.filter = kf
        self._x_position = start.x

    def predict(self, elevator: float) -> None:
        """Advance one period with the elevator (rad) held; dead-reckon x over the period."""
        vx_before = self._forward_speed()
        self.filter.predict(u=np.array([float(elevator)]))
        self.filter.x = self.filter.x + self._drift
        # Trapezoidal dead reckoning between the estimates at both ends of the period.
        self._x_position += self.dt * (vx_before + self._forward_speed()) / 2

    def _forward_speed(self) -> float:
        w, theta = float(self.filter.x[_W]), float(self.filter.x[_THETA])
        return self.params.surge_speed * math.cos(theta) + w * math.sin(theta)

    def update(self, measurement: np.ndarray) -> None:
        """Correct with one reading [z, θ, q] (as NoisySensors produces)."""
        self.filter.update(np.asarray(measurement, dtype=float))

    @property
    def covariance(self) -> np.ndarray:
        """P over (w, q, θ, z)."""
        return self.filter.P.copy()

    @property
    def estimate(self) -> NavigationEstimate:
        """The current estimate (x dead-reckoned)."""
        w, q, theta, z = (float(v) for v in self.filter.x[[_W, _Q, _THETA, _Z]])
        z_rate = -self.params.surge_speed * math.sin(theta) + w * math.cos(theta)
        return NavigationEstimate(self._x_position, z, theta, q, z_rate)


class CarriageNavigator:
    """A KalmanFilter over (x, vx, z, vz) from the wheel encoders; control = the held vz reference.

    dt: filter period (s). accel_std: process noise density on both axes (m/s² per √Hz).
    encoder_std: (position, velocity) standard deviations of the encoder readings.
    """

    def __init__(self, params: CarriageParams, dt: float, initial: CarriageState | None = None,
                 encoder_std: tuple[float, float] = (0.005, 0.005), accel_std: float = 0.02,
                 initial_std: tuple[float, float] = (0.5, 0.1)) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        self.params = params
        self.dt = float(dt)
        decay = math.exp(-dt / params.velocity_lag)
        tau = params.velocity_lag
        kf = KalmanFilter(dim_x=4, dim_z=4, dim_u=1)
        kf.F = np.array([[1.0, dt, 0.0, 0.0],
                         [0.0, 1.0, 0.0, 0.0],
                         [0.0, 0.0, 1.0, tau * (1 - decay)],
                         [0.0, 0.0, 0.0, decay]])
        kf.B = np.array([[0.0], [0.0], [dt - tau * (1 - decay)], [1 - decay]])
        kf.H = np.eye(4)
        pos_std, vel_std = encoder_std
        kf.R = np.diag([pos_std, vel_std, pos_std, vel_std]) ** 2
        a = np.zeros((4, 4))
        a[0, 1] = a[2, 3] = 1.0
        a[3, 3] = -1.0 / tau
        g = np.zeros((4, 2))
        g[1, 0] = g[3, 1] = 1.0
        kf.Q = _van_loan(a, g, np.eye(2) * accel_std ** 2, self.dt)
        start = initial or CarriageState(vx=params.forward_speed)
        kf.x = np.array([start.x, start.vx, start.z, start.vz], dtype=float)
        p_std, v_std = initial_std
        kf.P = np.diag([p_std, v_std, p_std, v_std]) ** 2
        self.filter = kf

    def predict(self, vz_reference: float) -> None:
        """Advance one period with the transversal speed reference (m/s) held."""
        self.filter.predict(u=np.array([float(vz_reference)]))

    def update(self, measurement: np.ndarray) -> None:
        """Correct with one encoder reading [x, vx, z, vz] (as WheelEncoders produces)."""
        self.filter.update(np.asarray(measurement, dtype=float))

    @property
    def covariance(self) -> np.ndarray:
        """P over (x, vx, z, vz)."""
        return self.filter.P.copy()

    @property
    def estimate(self) -> NavigationEstimate:
        """The current estimate; θ = q = 0 for the carriage, ż = vz."""
        x, _, z, vz = (float(v) for v in self.filter.x)
        return NavigationEstimate(x, z, 0.0, 0.0, vz)
