"""Echo sounders: an array of transducers whose beams are fans of rays cast against the terrain.

Geometry (the paper's Fig. 3 and eq. 2). A transducer is mounted at a body angle a, measured from
the body z axis toward the body x axis (0° straight down in the body, 90° forward, 180° up). On a
vehicle at pitch θ (nose up positive) its beam axis points in the world direction
(sin(a + θ), cos(a + θ)) in (x, z): the world angle a + θ from the downward vertical toward forward.
The beam is a fan of `rays_per_beam` rays spread evenly over ±σφ (the beam half-width of eq. 20)
around that axis; the echo is the nearest ray that returns (the first return).

Echo model. Each ray that meets a surface within `max_range` returns with a probability that falls
with its angle of incidence ψ (between ray and surface normal), because a smooth surface reflects
specularly away from the transducer at large ψ:
    p_miss(ψ) = floor + (1 − floor) / (1 + exp(−(ψ − ψ½) / w))
(`SpecularMissModel`). One uniform draw u per beam decides for all its rays: a ray returns when
u ≥ p_miss(ψ_ray), so a beam whose rays all graze the surface loses its echo while a beam with one
ray on a rough facet keeps it. The measured range is the returning ray's distance plus Gaussian noise
(σ = `range_noise_std`), clipped to [0, max_range]. No echo (nothing in range, or every hit lost) →
the reading is `max_range`, `echo` is False and the incidence is NaN.

Validity. Besides the echo flag each beam reports whether its reading is valid at all, as real
sounders' data strings do: an NMEA 0183 DBT/DPT sentence leaves the depth field empty when it has no
valid depth, an Echotrac's serial string carries an error character, an Imagenex 852's return a
status byte. "No echo within range" is a valid reading (the receive chain heard its own transmit
ringdown and the noise floor, and nothing above threshold); "no valid reading" is the transducer's
own failure. The physics here never fails a transducer (`valid` is all True); an injected
`sonar:BEAM:dropout:P` fault (aop.scenario.faults) marks the beam's readings invalid.

Every ping draws exactly one uniform and one normal variate per beam from the Generator passed in,
whatever the outcome, so a seeded run is reproducible and its random stream does not depend on what
the beams saw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .geometry import cast_rays_indexed, direction_from_angle, incidence_angle
from .terrain import Terrain

DEFAULT_HALF_WIDTH_DEG = 5.0  # σφ: a 10° beam, typical of a narrow-beam echo sounder
DEFAULT_MAX_RANGE = 50.0  # m, the paper's simulation (section 4.3)
DEFAULT_RANGE_NOISE = 0.05  # m, standard deviation
TANK_MAX_RANGE = 20.0  # m: the paper gives none for the tank; longer than the tank scenario's ranges


@dataclass(frozen=True)
class Transducer:
    """One echo sounder: its body-frame angle (degrees from body z toward body x), beam half-width
    σφ (degrees), maximum range (m), range-noise standard deviation (m), and whether it sits on a
    motor (a steerable transducer; its angle then comes from a `TransducerMotor`)."""

    name: str
    angle_deg: float
    half_width_deg: float = DEFAULT_HALF_WIDTH_DEG
    max_range: float = DEFAULT_MAX_RANGE
    range_noise_std: float = DEFAULT_RANGE_NOISE
    steerable: bool = False

    def __post_init__(self) -> None:
        if not 0.0 < self.half_width_deg < 90.0:
            raise ValueError(f"{self.name}: beam half-width must be in (0, 90) degrees")
        if self.max_range <= 0.0 or self.range_noise_std < 0.0:
            raise ValueError(f"{self.name}: max_range must be > 0 and range_noise_std >= 0")


@dataclass(frozen=True)
class SpecularMissModel:
    """Probability that a ray's echo is lost, rising with the angle of incidence (see module doc).

    `half_loss_incidence_deg` (ψ½) is the incidence at which half the echoes above `floor` are
    lost, `width_deg` (w) how sharp the transition is, `floor` the loss probability at normal
    incidence.
    """

    half_loss_incidence_deg: float = 70.0
    width_deg: float = 4.0
    floor: float = 0.0

    def probability(self, incidence: np.ndarray) -> np.ndarray:
        """p_miss for incidence angles in radians (NaN in → NaN out)."""
        psi = np.degrees(np.asarray(incidence, dtype=float))
        # The logistic written with tanh, which never overflows for a very sharp transition.
        logistic = 0.5 * (1.0 + np.tanh((psi - self.half_loss_incidence_deg) / (2.0 * self.width_deg)))
        return self.floor + (1.0 - self.floor) * logistic


@dataclass(frozen=True)
class SonarReading:
    """The result of one ping; every array has shape (..., B), B the number of transducers.

    `ranges` measured slant ranges (m; `max_range` where there was no echo), `echo` True where an
    echo returned, `incidence` its angle of incidence (rad, NaN without echo), `true_ranges` the
    noise-free distance of the returning ray (inf without echo), `beam_angles` each beam axis's
    world angle a + θ (rad, from the downward vertical toward forward), `names` the transducers;
    `valid` whether each transducer gave a valid reading (module doc; always True from the physics).
    """

    ranges: np.ndarray
    echo: np.ndarray
    incidence: np.ndarray
    true_ranges: np.ndarray
    beam_angles: np.ndarray
    names: tuple[str, ...]

    @property
    def valid(self) -> np.ndarray:
        """Per beam, whether the reading is valid: the modelled transducers never fail by themselves."""
        return np.ones(np.shape(self.echo), dtype=bool)

    def by_name(self, name: str) -> float:
        """The measured range of the named transducer (single-vehicle reading)."""
        return float(self.ranges[..., self.names.index(name)])


@dataclass(frozen=True)
class SonarArray:
    """An array of transducers fixed on one vehicle, pinged together.

    `rays_per_beam` rays (≥ 1) make each beam's fan over ±σφ; `miss_model` is the specular echo
    loss. Use `auv_array()` and `tank_array(n)` for the paper's configurations.
    """

    transducers: tuple[Transducer, ...]
    rays_per_beam: int = 7
    miss_model: SpecularMissModel = field(default_factory=SpecularMissModel)

    def __post_init__(self) -> None:
        if not self.transducers or self.rays_per_beam < 1:
            raise ValueError("a sonar array needs at least one transducer and one ray per beam")

    @property
    def names(self) -> tuple[str, ...]:
        """Transducer names, in order."""
        return tuple(t.name for t in self.transducers)

    @property
    def mount_angles_deg(self) -> np.ndarray:
        """The transducers' body-frame angles (degrees), in order."""
        return np.array([t.angle_deg for t in self.transducers])

    @cached_property
    def _constants(self) -> tuple[np.ndarray, ...]:
        """Per-beam arrays every ping uses, built once (the array is frozen): body angles (deg),
        half-widths (rad), the fan's spread over ±1, maximum ranges, range-noise deviations."""
        n_rays = self.rays_per_beam
        consts = (self.mount_angles_deg,
                  np.radians([t.half_width_deg for t in self.transducers]),
                  np.linspace(-1.0, 1.0, n_rays) if n_rays > 1 else np.zeros(1),
                  np.array([t.max_range for t in self.transducers]),
                  np.array([t.range_noise_std for t in self.transducers]))
        for a in consts:
            a.flags.writeable = False
        return consts

    def ping(self, terrain: Terrain, position: tuple[float, float] | np.ndarray, pitch: float,
             rng: np.random.Generator, mount_angles_deg: np.ndarray | None = None) -> SonarReading:
        """Ping every transducer of one vehicle at `position` (x, z) and `pitch` θ (rad, nose up).

        `mount_angles_deg` overrides the body angles (B,), e.g. with a steerable transducer's actual
        motor angle. Returns a reading whose arrays have shape (B,).
        """
        angles = None if mount_angles_deg is None else np.asarray(mount_angles_deg, float)[None]
        many = self.ping_many(terrain, np.asarray(position, float)[None], np.array([pitch]), rng, angles)
        return SonarReading(many.ranges[0], many.echo[0], many.incidence[0], many.true_ranges[0],
                            many.beam_angles[0], many.names)

    def ping_many(self, terrain: Terrain, positions: np.ndarray, pitches: np.ndarray,
                  rng: np.random.Generator, mount_angles_deg: np.ndarray | None = None) -> SonarReading:
        """Ping V vehicles at once: `positions` (V, 2), `pitches` (V,) rad, optional body angles
        (V, B) degrees. Returns a reading whose arrays have shape (V, B). One vectorised ray cast
        covers all V × B × rays_per_beam rays."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        pitches = np.asarray(pitches, dtype=float).reshape(-1)
        n_vehicles, n_beams, n_rays = positions.shape[0], len(self.transducers), self.rays_per_beam
        body_angles, half_width, spread, max_range, sigma = self._constants
        mounts = (np.broadcast_to(body_angles, (n_vehicles, n_beams))
                  if mount_angles_deg is None else np.asarray(mount_angles_deg, float).reshape(n_vehicles, n_beams))
        beam_angles = np.radians(mounts) + pitches[:, None]  # a + θ, (V, B)
        ray_angles = beam_angles[:, :, None] + half_width[:, None] * spread  # (V, B, R)
        directions = direction_from_angle(ray_angles)  # (V, B, R, 2)

        flat_dirs = directions.reshape(n_vehicles, n_beams * n_rays, 2)
        t, index = cast_rays_indexed(positions, flat_dirs, terrain.segments, float(max_range.max()))
        t = t.reshape(n_vehicles, n_beams, n_rays)
        index = index.reshape(n_vehicles, n_beams, n_rays)
        incidence = incidence_angle(directions, terrain.segments, index)

        u = rng.random((n_vehicles, n_beams))  # one draw per beam, always (reproducible stream)
        noise = rng.standard_normal((n_vehicles, n_beams))
        in_range = np.isfinite(t) & (t <= max_range[:, None])
        with np.errstate(invalid="ignore"):
            returns = in_range & (u[..., None] >= self.miss_model.probability(incidence))
        t_returned = np.where(returns, t, np.inf)
        first = np.argmin(t_returned, axis=2)  # the first return of each beam's fan
        true_ranges = np.take_along_axis(t_returned, first[..., None], axis=2)[..., 0]
        echo = np.isfinite(true_ranges)
        measured = np.clip(true_ranges + sigma * noise, 0.0, max_range)
        ranges = np.where(echo, measured, np.broadcast_to(max_range, echo.shape))
        hit_incidence = np.take_along_axis(incidence, first[..., None], axis=2)[..., 0]
        return SonarReading(ranges, echo, np.where(echo, hit_incidence, np.nan), true_ranges,
                            beam_angles, self.names)


# --------------------------------------------------------------------------------- the motor

def slew(actual_deg: np.ndarray | float, commanded_deg: np.ndarray | float,
         rate_limit_deg_s: float, dt: float) -> np.ndarray:
    """Move `actual_deg` toward `commanded_deg` by at most `rate_limit_deg_s · dt` (vectorised)."""
    step = rate_limit_deg_s * dt
    actual = np.asarray(actual_deg, dtype=float)
    return actual + np.clip(np.asarray(commanded_deg, dtype=float) - actual, -step, step)


@dataclass
class TransducerMotor:
    """The electric motor of a steerable transducer (the paper's test 7, configuration 3).

    `command(angle)` sets the target body angle (clamped to [min_angle_deg, max_angle_deg]);
    `advance(dt)` turns the shaft toward it at no more than `rate_limit_deg_s` and returns the actual
    angle. The paper gives no motor data; 20°/s is our stand-in for a ship-model yaw motor.
    """

    angle_deg: float = 90.0
    rate_limit_deg_s: float = 20.0
    min_angle_deg: float = 0.0
    max_angle_deg: float = 180.0
    commanded_deg: float = field(default=math.nan)

    def __post_init__(self) -> None:
        if self.rate_limit_deg_s <= 0.0 or self.min_angle_deg > self.max_angle_deg:
            raise ValueError("motor needs a positive rate limit and min_angle_deg <= max_angle_deg")
        if math.isnan(self.commanded_deg):
            self.commanded_deg = self.angle_deg

    def command(self, angle_deg: float) -> None:
        """Set the target angle (degrees, body frame), clamped to the motor's travel."""
        self.commanded_deg = float(min(self.max_angle_deg, max(self.min_angle_deg, angle_deg)))

    def advance(self, dt: float) -> float:
        """Turn for `dt` seconds toward the target; return the actual angle (degrees)."""
        if dt < 0:
            raise ValueError("dt must be >= 0")
        self.angle_deg = float(slew(self.angle_deg, self.commanded_deg, self.rate_limit_deg_s, dt))
        return self.angle_deg


# ---------------------------------------------------------------------------- configurations

def auv_array(half_width_deg: float = DEFAULT_HALF_WIDTH_DEG, max_range: float = DEFAULT_MAX_RANGE,
              range_noise_std: float = DEFAULT_RANGE_NOISE, rays_per_beam: int = 7,
              miss_model: SpecularMissModel | None = None) -> SonarArray:
    """The four echo sounders of the Pteroa-150 simulation (Fig. 3): R1..R4 at 0°, 30°, 60°, 90°
    from body z toward body x (R1 straight down, R4 forward), as in eq. 2."""
    transducers = tuple(Transducer(f"R{i + 1}", 30.0 * i, half_width_deg, max_range, range_noise_std)
                        for i in range(4))
    return SonarArray(transducers, rays_per_beam, miss_model or SpecularMissModel())


def tank_array(configuration: int, half_width_deg: float = DEFAULT_HALF_WIDTH_DEG,
               max_range: float = TANK_MAX_RANGE, range_noise_std: float = 0.02,
               rays_per_beam: int = 7, miss_model: SpecularMissModel | None = None) -> SonarArray:
    """The tank experiments' sonar configurations (section 7); the carriage's pitch is always 0.

    1: forward (90°, west→east), downward (0°, north→south), upward (180°, south→north);
    2: forward, downward and one at 45° between them (aiming south-east);
    3: forward on a rotating shaft (`steerable`, driven by a `TransducerMotor`), and downward.
    """
    def make(name: str, angle: float, steerable: bool = False) -> Transducer:
        return Transducer(name, angle, half_width_deg, max_range, range_noise_std, steerable)

    layouts = {
        1: (make("forward", 90.0), make("downward", 0.0), make("upward", 180.0)),
        2: (make("forward", 90.0), make("downward", 0.0), make("diagonal", 45.0)),
        3: (make("forward", 90.0, steerable=True), make("downward", 0.0)),
    }
    if configuration not in layouts:
        raise ValueError(f"tank sonar configuration must be 1, 2 or 3, got {configuration!r}")
    return SonarArray(layouts[configuration], rays_per_beam, miss_model or SpecularMissModel())


# ------------------------------------------------------------------------------ range gating

def ceiling_range(height: np.ndarray | float, angle: np.ndarray | float,
                  half_width: np.ndarray | float) -> np.ndarray:
    """The shortest range at which any ray of a beam meets a horizontal plane `height` m above the
    sensor (a sea surface or a tank side at a known depth): inf when no ray of the beam points up.

    `angle` is the beam axis's world angle a + θ (rad, from the downward vertical toward +x),
    `half_width` σφ (rad). A ray at world angle φ climbs at −cos φ per metre of range, so it meets
    the plane at height / (−cos φ); the beam's steepest-climbing ray is the one nearest straight up
    (φ = π) within [angle − σφ, angle + σφ]. A beam echo at or beyond this range may have come from
    the plane rather than the bed: the range gate real sounders apply from the measured depth.
    """
    angle = np.asarray(angle, dtype=float)
    half_width = np.asarray(half_width, dtype=float)
    off = np.abs(np.mod(angle, 2.0 * math.pi) - math.pi)  # |φ − π|, wrapped to [0, π]
    climb = -np.cos(np.pi - np.maximum(off - half_width, 0.0))  # −cos of the ray nearest straight up
    with np.errstate(divide="ignore", invalid="ignore"):
        gate = np.where(climb > 1e-9, np.maximum(np.asarray(height, dtype=float), 0.0) / climb, np.inf)
    return gate
