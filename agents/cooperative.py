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

from aop.plants.grid import WindowSearchResult

from .automaton import (ATTENTION, FIG7, NO_INPUT, SURVEY, TERRAIN_FOLLOWING,
                        FAR_OBSTACLE, NEAR_OBSTACLE, CLEAR, PASSED_REFERENCE, Percepts, input_symbol)
from .guidance import (BeamLayout, GuidanceParams, LawOutput, Percept, PilotLaws, Platform,  # noqa: F401
                       TerrainLaw, survey_beam_deg)

AskMapper = Callable[[tuple[float, float]], WindowSearchResult]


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


class TerrainFollowingPilot(PilotLaws):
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


class CooperativePilot(PilotLaws):
    """§4.3's cooperative guidance: the Fig. 7 automaton, the laws and the mapper (module doc).

    `ask_mapper(origin)` is the window search from `origin` (x, z); `steerable` says whether the
    forward beam is on a motor (test 7), `beam_limits_deg` its travel; `period_s` the guidance
    sampling interval (§7: 0.4 s), for the rise limit (`PilotLaws.rise_limit`). `state` and `reference`
    are inspectable between samples.
    """

    def __init__(self, params: GuidanceParams, layout: BeamLayout, ask_mapper: AskMapper,
                 law: TerrainLaw = "pursuit", platform: Platform = "vehicle", speed: float = 1.0,
                 steerable: bool = False, beam_limits_deg: tuple[float, float] = (90.0, 160.0),
                 period_s: float = 0.4) -> None:
        super().__init__(params, layout, law, platform, speed)
        self.ask_mapper = ask_mapper
        self.steerable = steerable
        self.beam_limits_deg = beam_limits_deg
        self.state = TERRAIN_FOLLOWING
        self.reference: tuple[float, float] | None = None
        self.free_seen = False      # the map showed free space over the reference (survey, attention)
        self.climb_begun = False    # the reference's LOS target rose beyond the rise limit
        self._rise_limit = self.rise_limit(period_s) if platform == "vehicle" else math.inf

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
            mapper_free=None if answer is None else bool(answer.free_over),
            reference_distance=(None if self.reference is None else
                                math.hypot(self.reference[0] - percept.x, self.reference[1] - percept.z)),
            passed_reference=self.reference is not None and percept.x > self.reference[0])
        symbol = input_symbol(state, percepts, self.params.survey_range, self.params.collision_range)
        due = (self.reference is not None
               and percept.z - (self.reference[1] - self.params.z0) > self._rise_limit)
        angle, target = tf, None

        if state == TERRAIN_FOLLOWING:
            if symbol == FAR_OBSTACLE and forward is not None:
                answer, asked = self.ask_mapper(forward), True
                point = (answer.x, answer.z) if answer.found else forward
                self.reference = point
                if not answer.free_over:
                    angle, target = self._max_with_los(percept, tf, point)
            elif symbol == NEAR_OBSTACLE and forward is not None:
                self.reference = forward
                angle, target = self.los(percept, forward)
        elif state in (SURVEY, ATTENTION):
            if due:
                self.climb_begun = True
            if symbol == NEAR_OBSTACLE and forward is not None:
                steeper = self._steeper(percept, forward)
                if steeper != self.reference:
                    self.free_seen = False
                self.reference = steeper
                angle, target = self._max_with_los(percept, tf, self.reference)
            elif symbol == PASSED_REFERENCE:
                self.reference = None
            else:
                point = (answer.x, answer.z) if answer is not None and answer.found else self.reference
                if symbol == CLEAR:
                    self.reference = point
                if (symbol == FAR_OBSTACLE and forward is not None
                        and self.los_angle(percept, forward) > self.los_angle(percept, self.reference)
                        and not (answer is not None and answer.found
                                 and self.los_angle(percept, point) >= self.los_angle(percept, forward))):
                    self.reference = point = forward     # a face rising above the LOS target
                    self.free_seen = False
                if percepts.mapper_free:
                    self.free_seen = True
                if self.climb_begun or not (percepts.mapper_free or self.free_seen):
                    angle, target = self._max_with_los(percept, tf, point)
        else:  # collision avoidance
            if symbol == PASSED_REFERENCE:
                self.reference = None
            else:
                if answer is not None and answer.found and (
                        self.los_angle(percept, (answer.x, answer.z)) > self.los_angle(percept, self.reference)):
                    self.reference = (answer.x, answer.z)
                if forward is not None and fan.forward < self.params.survey_range:
                    self.reference = self._steeper(percept, forward)
                angle, target = self._max_with_los(percept, tf, self.reference)

        if self.reference is None:
            self.free_seen = self.climb_begun = False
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
        if self.los_angle(percept, forward) > self.los_angle(percept, self.reference):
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
