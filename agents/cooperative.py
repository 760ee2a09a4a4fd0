"""Reference pilots: the cooperative guidance of the paper's §4.3 (the "Occam version", a plain
state machine, to check the AOP pilot of §5 against) and the two pure terrain-following pilots.

All three take one `Percept` per guidance sample and return a `PilotOutput`: the maneuver state and
input symbol, the command (θref for the vehicle; the path angle and transversal speed for the
carriage, §7), the LOS target, whether and what the mapper was asked, and the commanded angle of a
steerable forward beam (test 7). The mapper is consulted through a callable
`ask_mapper(origin) -> WindowSearchResult` (plants/grid.py's window search, Fig. 6).

Cooperative guidance, per state (Fig. 7, automaton.py):
- q0: terrain following, no communication. Input 1: ask the mapper about the forward obstacle; free
  → keep following the terrain, not free → max(TF, LOS to the mapper's point); store that point as
  the reference; → q1. Input 5: LOS to the forward obstacle (its depth − z0); it becomes the
  reference; → q3.
- q1 survey / q2 attention: ask the mapper about the reference every sample; free → TF, not free →
  max(TF, LOS to the mapper's point). Input 2 updates the reference with the mapper's point.
  In q1 a steerable forward beam is turned over the reference obstacle (`survey_beam_deg`, z0/2
  above it), and returns to its nominal angle when the survey ends (free space reported, or the
  collision limit reached).
- q3 collision avoidance: the reference is updated by the mapper; a forward obstacle whose LOS is
  steeper than the reference's becomes the reference; θref = max(TF, LOS to the reference);
  input 4 (passed over it) → q0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from aop.plants.grid import WindowSearchResult

from .automaton import (ATTENTION, FIG7, NO_INPUT, SURVEY, TERRAIN_FOLLOWING,
                        FAR_OBSTACLE, NEAR_OBSTACLE, CLEAR, PASSED_REFERENCE, Percepts, input_symbol)
from .guidance import (Fan, GuidanceParams, LawOutput, Percept, angle_of_attack, carriage_speed,
                       first_version, los_pitch, los_target, pitch_command, pursuit, survey_beam_deg)

Platform = Literal["vehicle", "carriage"]
TerrainLaw = Literal["tf1", "pursuit"]
AskMapper = Callable[[tuple[float, float]], WindowSearchResult]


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


@dataclass(frozen=True)
class PilotOutput:
    """One guidance sample's decision.

    state: the maneuver state at this sample (the state whose actions ran); next_state: after δ.
    symbol: the input symbol (NO_INPUT 0 when nothing happened). angle: the commanded absolute
    pitch θref (vehicle) or path angle (carriage), rad nose up. speed: the carriage's commanded
    transversal speed (m/s, + toward the bed), None for the vehicle. law: the terrain-following
    law's evaluation. los_target: the LOS target (x, z) used, or None. asked_mapper / mapper: the
    window-search query of this sample. reference: the stored reference point after this sample.
    beam_command_deg: the steerable beam's commanded body angle (None without one).
    """

    state: str
    next_state: str
    symbol: int
    angle: float
    speed: float | None
    law: LawOutput
    los_target: tuple[float, float] | None = None
    asked_mapper: bool = False
    mapper: WindowSearchResult | None = None
    reference: tuple[float, float] | None = None
    beam_command_deg: float | None = None


class _PilotBase:
    """What every pilot shares: the beam layout, the platform, the terrain-following law."""

    def __init__(self, params: GuidanceParams, layout: BeamLayout, law: TerrainLaw,
                 platform: Platform, speed: float) -> None:
        if law not in ("tf1", "pursuit") or platform not in ("vehicle", "carriage"):
            raise ValueError("law must be 'tf1' or 'pursuit', platform 'vehicle' or 'carriage'")
        if not speed > 0:
            raise ValueError("the forward speed must be positive")
        self.params, self.layout, self.law, self.platform, self.speed = params, layout, law, platform, speed

    def fan(self, percept: Percept) -> Fan:
        """The law's fan (down, middle…, forward) at the nominal angles, edge-corrected (GuidanceParams)."""
        order = list(self.layout.fan_indices)
        angles = self.params.effective_angles(np.radians([self.layout.nominal_deg[i] for i in order]))
        return Fan(np.asarray(percept.ranges, float)[order], angles,
                   bool(np.asarray(percept.echo)[self.layout.forward]) and self.forward_looking(percept))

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
        angle = self.params.trim_pitch + los_pitch(percept.x, percept.z, *target)
        return self.bound(angle), target

    def bound(self, angle: float) -> float:
        """The command within ±pitch_limit."""
        return float(min(self.params.pitch_limit, max(-self.params.pitch_limit, angle)))

    def speed_for(self, angle: float) -> float | None:
        """The carriage's transversal speed for a path angle (None for the vehicle)."""
        if self.platform == "vehicle":
            return None
        return carriage_speed(angle, self.speed, self.params.max_speed)

    def forward_point(self, percept: Percept) -> tuple[float, float] | None:
        """World (x, z) of the forward echo, or None when the forward beam has none."""
        i = self.layout.forward
        if not bool(np.asarray(percept.echo)[i]):
            return None
        a = math.radians(float(np.asarray(percept.angles_deg)[i])) + percept.theta
        r = float(np.asarray(percept.ranges)[i])
        return percept.x + r * math.sin(a), percept.z + r * math.cos(a)


class TerrainFollowingPilot(_PilotBase):
    """The pure terrain followers: §4.1's first version ("tf1") or §4.2's pursuit ("pursuit").

    Always in q0 (no mapper, no states); the forward override of eq. 5 is part of the laws.
    """

    def __init__(self, params: GuidanceParams, layout: BeamLayout, law: TerrainLaw = "pursuit",
                 platform: Platform = "vehicle", speed: float = 1.0) -> None:
        super().__init__(params, layout, law, platform, speed)
        self.state = TERRAIN_FOLLOWING

    def step(self, percept: Percept) -> PilotOutput:
        """One guidance sample."""
        angle, out = self.terrain_following(percept)
        return PilotOutput(self.state, self.state, NO_INPUT, angle, self.speed_for(angle), out)


class CooperativePilot(_PilotBase):
    """§4.3's cooperative guidance: the Fig. 7 automaton, the laws and the mapper (module doc).

    `ask_mapper(origin)` is the window search from `origin` (x, z); `steerable` says whether the
    forward beam is on a motor (test 7), `beam_limits_deg` its travel. `state` and `reference`
    are inspectable between samples.
    """

    def __init__(self, params: GuidanceParams, layout: BeamLayout, ask_mapper: AskMapper,
                 law: TerrainLaw = "pursuit", platform: Platform = "vehicle", speed: float = 1.0,
                 steerable: bool = False, beam_limits_deg: tuple[float, float] = (90.0, 160.0)) -> None:
        super().__init__(params, layout, law, platform, speed)
        self.ask_mapper = ask_mapper
        self.steerable = steerable
        self.beam_limits_deg = beam_limits_deg
        self.state = TERRAIN_FOLLOWING
        self.reference: tuple[float, float] | None = None

    def step(self, percept: Percept) -> PilotOutput:
        """One guidance sample: consult the mapper as the state requires, derive the input symbol,
        act as the current state prescribes for it, take the transition."""
        state = self.state
        tf, law = self.terrain_following(percept)
        forward = self.forward_point(percept) if self.forward_looking(percept) else None
        answer: WindowSearchResult | None = None
        asked = False
        if state != TERRAIN_FOLLOWING and self.reference is not None:
            answer, asked = self.ask_mapper(self.reference), True
        fan = self.fan(percept)
        percepts = Percepts(
            forward_range=fan.forward, forward_echo=fan.forward_echo,
            forward_looking=self.forward_looking(percept),
            mapper_free=None if answer is None else bool(answer.found and answer.free_over),
            reference_distance=(None if self.reference is None else
                                math.hypot(self.reference[0] - percept.x, self.reference[1] - percept.z)),
            passed_reference=self.reference is not None and percept.x > self.reference[0])
        symbol = input_symbol(state, percepts, self.params.survey_range, self.params.collision_range)
        angle, target = tf, None

        if state == TERRAIN_FOLLOWING:
            if symbol == FAR_OBSTACLE and forward is not None:
                answer, asked = self.ask_mapper(forward), True
                point = (answer.x, answer.z) if answer.found else forward
                self.reference = point
                if not (answer.found and answer.free_over):
                    angle, target = self._max_with_los(percept, tf, point)
            elif symbol == NEAR_OBSTACLE and forward is not None:
                self.reference = forward
                angle, target = self.los(percept, forward)
        elif state in (SURVEY, ATTENTION):
            if symbol == NEAR_OBSTACLE and forward is not None:
                self.reference = self._steeper(percept, forward)
                angle, target = self._max_with_los(percept, tf, self.reference)
            elif symbol == PASSED_REFERENCE:
                self.reference = None
            else:
                point = (answer.x, answer.z) if answer is not None and answer.found else self.reference
                if symbol == CLEAR:
                    self.reference = point
                if not percepts.mapper_free:
                    angle, target = self._max_with_los(percept, tf, point)
        else:  # collision avoidance
            if symbol == PASSED_REFERENCE:
                self.reference = None
            else:
                if answer is not None and answer.found:
                    self.reference = (answer.x, answer.z)
                if forward is not None and fan.forward < self.params.survey_range:
                    self.reference = self._steeper(percept, forward)
                angle, target = self._max_with_los(percept, tf, self.reference)

        self.state = FIG7.step(state, symbol)
        return PilotOutput(state, self.state, symbol, angle, self.speed_for(angle), law, target, asked,
                           answer, self.reference, self._beam_command(percept, answer))

    def _max_with_los(self, percept: Percept, tf: float, point: tuple[float, float]
                      ) -> tuple[float, tuple[float, float]]:
        """max(TF, LOS to `point` − z0) and the LOS target."""
        los, target = self.los(percept, point)
        return max(tf, los), target

    def _steeper(self, percept: Percept, forward: tuple[float, float]) -> tuple[float, float]:
        """The reference, replaced by the forward obstacle when its LOS is steeper (§4.3, q3)."""
        if self.reference is None:
            return forward
        if self.los(percept, forward)[0] > self.los(percept, self.reference)[0]:
            return forward
        return self.reference

    def _beam_command(self, percept: Percept, answer: WindowSearchResult | None) -> float | None:
        """Test 7: in survey the forward beam looks over the reference (`survey_beam_deg`)."""
        if not self.steerable:
            return None
        nominal = self.layout.nominal_deg[self.layout.forward]
        if self.state != SURVEY or self.reference is None:
            return nominal
        free = answer.free_above_m if answer is not None else 0.0
        return survey_beam_deg(percept, self.reference, self.params.z0, self.beam_limits_deg, free)
