"""The towing-carriage test bed of the paper's §6–7, in the world's vertical plane.

x is the tank's forward (west–east) axis, driven by the main carriage at a constant 0.2 m/s; z is the
transversal (north–south) axis, positive towards the scenario's "sea bed" wall, driven by the
sub-carriage. The guidance commands a transversal speed; the carriage's velocity controller samples
that command every 0.1 s (§7), clips it to |v| ≤ 0.3 m/s (§7) and holds it until the next sample. The
"simple proportional law for the velocity control" (§6) makes the sub-carriage velocity a first-order
lag of the held reference, dv/dt = (v_ref − v)/τ, integrated exactly between samples:

    v(t) = v_ref + (v0 − v_ref) e^(−t/τ),   z(t) = z0 + v_ref t + (v0 − v_ref) τ (1 − e^(−t/τ)).

Because v is always a convex combination of speeds within the limit, |v| never exceeds 0.3 m/s.
The carriage does not pitch: `pitch` is 0 and the sonar beam angles are constant (§7).

With a `surface` (an open ceiling, the analogue of the sea surface) the sub-carriage cannot go
beyond it: a step that would end past it ends at it with the transversal velocity zeroed while the
demand pushes on (`at_surface`), the same rule as the vehicle's. The tank's sides are walls instead
(a solid ceiling in the terrain): reaching one is a collision, not a stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aop.plants.errors import InputError

# A boundary closer than this (s) to the end of a step counts as reached, so that float sums of
# plant steps (0.02 + 0.02 + …) do not skip or duplicate a control sample.
_TIME_EPS = 1e-9


@dataclass(frozen=True)
class CarriageParams:
    """The test bed's speeds (m/s), control period and velocity lag (s).

    forward_speed and max_transversal_speed are the paper's (§7); control_period is §7's 0.1 s
    carriage sampling interval; velocity_lag τ of the proportional velocity loop is ours (not in the
    paper), 0.3 s — quick against the 0.4 s guidance period, as the tracking system was built to follow
    free-running ship models.
    """

    forward_speed: float = 0.2
    max_transversal_speed: float = 0.3
    control_period: float = 0.1
    velocity_lag: float = 0.3

    def __post_init__(self) -> None:
        for name in ("max_transversal_speed", "control_period", "velocity_lag"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError("<carriage parameters>", 0, f"{name} must be a positive number, got {value!r}")
        if not math.isfinite(self.forward_speed):
            raise InputError("<carriage parameters>", 0, "forward_speed must be a finite number")


@dataclass(frozen=True)
class CarriageState:
    """Position (m) and velocity (m/s) on both axes, and the transversal speed reference being held."""

    x: float = 0.0
    z: float = 0.0
    vx: float = 0.2
    vz: float = 0.0
    vz_reference: float = 0.0


class Carriage:
    """The main carriage and sub-carriage under their velocity control.

    `command(vz)` sets the guidance's transversal speed demand (any value; it is clipped when
    sampled). `step(dt)` advances time; the demand is sampled only at multiples of control_period
    from time 0, and held in between.
    """

    def __init__(self, params: CarriageParams | None = None, x: float = 0.0, z: float = 0.0,
                 vz: float = 0.0, surface: float | None = None) -> None:
        self.params = params or CarriageParams()
        limit = self.params.max_transversal_speed
        if surface is not None and not (math.isfinite(surface) and z >= surface):
            raise ValueError(f"the carriage starts beyond its surface (z {z:g} m < {surface!r} m)")
        self.surface = None if surface is None else float(surface)
        self.at_surface = self.surface is not None and float(z) == self.surface
        self._x, self._z = float(x), float(z)
        self._vz = float(np.clip(vz, -limit, limit))
        self._demand = 0.0
        self._reference = self._vz
        self._samples = 0          # control samples taken so far; the next one is at samples·period
        self.time = 0.0

    # -- what the sonar, the guidance and the metrics see ------------------------------------------
    @property
    def pitch(self) -> float:
        """Always 0: the test bed does not simulate pitch (§7)."""
        return 0.0

    @property
    def position(self) -> tuple[float, float]:
        """(x, z) in metres."""
        return self._x, self._z

    @property
    def state(self) -> CarriageState:
        """The true state."""
        return CarriageState(self._x, self._z, self.params.forward_speed, self._vz, self._reference)

    @property
    def depth_rate(self) -> float:
        """The transversal speed, the analogue of the vehicle's ż (m/s)."""
        return self._vz

    @property
    def next_sample_time(self) -> float:
        """When the velocity controller next samples the demand (s)."""
        return self._samples * self.params.control_period

    # -- control and integration --------------------------------------------------------------------
    def command(self, transversal_speed: float) -> None:
        """Set the guidance's transversal speed demand (m/s); it takes effect at the next sample."""
        if not math.isfinite(transversal_speed):
            raise ValueError(f"transversal speed command must be finite, got {transversal_speed!r}")
        self._demand = float(transversal_speed)

    def step(self, dt: float) -> CarriageState:
        """Advance `dt` seconds, sampling the demand at every control boundary reached on the way."""
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        end = self.time + dt
        while self.next_sample_time <= end + _TIME_EPS:
            self._advance(self.next_sample_time - self.time)
            limit = self.params.max_transversal_speed
            self._reference = float(np.clip(self._demand, -limit, limit))
            self._samples += 1
        self._advance(end - self.time)
        self.time = end
        if self.surface is not None:
            self.at_surface = self._z <= self.surface
            if self.at_surface:
                self._z = self.surface
                self._vz = max(self._vz, 0.0)
        return self.state

    def _advance(self, span: float) -> None:
        if span <= 0:
            return
        tau = self.params.velocity_lag
        decay = math.exp(-span / tau)
        offset = self._vz - self._reference
        self._z += self._reference * span + offset * tau * (1.0 - decay)
        self._vz = self._reference + offset * decay
        self._x += self.params.forward_speed * span
        self.time += span


@dataclass(frozen=True)
class EncoderNoise:
    """Wheel-shaft encoder errors: Gaussian noise (std) and quantisation steps (0 = none), SI units."""

    position_std: float = 0.0
    velocity_std: float = 0.0
    position_step: float = 0.0
    velocity_step: float = 0.0


class WheelEncoders:
    """The carriages' encoders: measure (x, vx, z, vz) with seeded noise, then quantise.

    Every draw comes from `rng`; with the default EncoderNoise the reading is the true state.
    """

    def __init__(self, noise: EncoderNoise | None = None, rng: np.random.Generator | None = None) -> None:
        self.noise = noise or EncoderNoise()
        has_noise = self.noise.position_std > 0 or self.noise.velocity_std > 0
        if has_noise and rng is None:
            raise ValueError("noisy encoders need a numpy Generator (rng)")
        self._rng = rng

    def measure(self, state: CarriageState) -> np.ndarray:
        """The reading [x, vx, z, vz] of `state`."""
        n = self.noise
        truth = np.array([state.x, state.vx, state.z, state.vz])
        std = np.array([n.position_std, n.velocity_std, n.position_std, n.velocity_std])
        reading = truth + (self._rng.standard_normal(4) * std if np.any(std > 0) else 0.0)
        step = np.array([n.position_step, n.velocity_step, n.position_step, n.velocity_step])
        quantised = step > 0
        reading[quantised] = np.round(reading[quantised] / step[quantised]) * step[quantised]
        return reading
