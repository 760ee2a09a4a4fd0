"""The maneuver-state automaton of the paper's Fig. 7 (§4.3) as a table, and its input symbols.

The automaton is the 5-tuple (Q, Σ, δ, q0, F): Q = {q0 terrain following, q1 survey, q2 attention,
q3 collision avoidance}, Σ = {1, 2, 3, 4, 5}, δ: Q × Σ → Q the table `TRANSITIONS`, q0 the initial
state and F = {q0}. A sample at which nothing happens carries the empty symbol NO_INPUT (0), which
leaves every state unchanged. docs/guidance.md justifies each entry from the paper's text and marks
those the paper leaves open.

The symbols (derived per guidance sample by `input_symbol`):
 1 a forward obstacle beyond the collision limit but nearer than the survey limit;
 2 the mapper reports free space over the reference, or no more forward detections;
 3 the vehicle is within the collision limit of the reference point;
 4 the vehicle has just passed over the reference point;
 5 a forward obstacle nearer than the collision limit.
Everything here is pure and deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

TERRAIN_FOLLOWING = "q0"
SURVEY = "q1"
ATTENTION = "q2"
COLLISION_AVOIDANCE = "q3"
STATES = (TERRAIN_FOLLOWING, SURVEY, ATTENTION, COLLISION_AVOIDANCE)
STATE_LABELS = MappingProxyType({TERRAIN_FOLLOWING: "terrain following", SURVEY: "survey",
                                 ATTENTION: "attention", COLLISION_AVOIDANCE: "collision avoidance"})

NO_INPUT = 0
FAR_OBSTACLE, CLEAR, NEAR_REFERENCE, PASSED_REFERENCE, NEAR_OBSTACLE = 1, 2, 3, 4, 5
ALPHABET = (FAR_OBSTACLE, CLEAR, NEAR_REFERENCE, PASSED_REFERENCE, NEAR_OBSTACLE)

_q0, _q1, _q2, _q3 = STATES

#: δ of Fig. 7, every (state, symbol) of Q × Σ. See docs/guidance.md for the justification of each.
TRANSITIONS: Mapping[tuple[str, int], str] = MappingProxyType({
    # q0: "if the forward obstacle is far enough (input 1) ... changed to survey"; "if the forward
    # range is below a given limit (input 5) ... collision avoidance". 2, 3, 4 need a reference point,
    # which q0 does not hold: they cannot arise, and leave q0.
    (_q0, 1): _q1, (_q0, 2): _q0, (_q0, 3): _q0, (_q0, 4): _q0, (_q0, 5): _q3,
    # q1: "while new obstacles are detected ... at distances greater than the limit, this state is
    # maintained" (1); free space or no more detections → attention (2); the limit distance to a
    # forward obstacle (5) or to the reference point (3) → collision avoidance. 4 (passed the
    # reference without nearing it): the paper is silent; we return to q0, the final state.
    (_q1, 1): _q1, (_q1, 2): _q2, (_q1, 3): _q3, (_q1, 4): _q0, (_q1, 5): _q3,
    # q2: "the same course of actions followed at the survey state": 3, 5 → q3; 2 keeps attention
    # (the reference is updated again); 1 keeps it as it keeps the survey ("while new obstacles are
    # detected ... at distances greater than the limit, this state is maintained"). Returning to q1
    # on 1 reopened the survey on the very hill it had just cleared (the forward beam back at 90°
    # sees it again): tank test 7 entered the valley on 9 of seeds 0-19, on 15 with q2 kept.
    # Silent in the text, our choice: passing the reference (4) ends it in q0.
    (_q2, 1): _q2, (_q2, 2): _q2, (_q2, 3): _q3, (_q2, 4): _q0, (_q2, 5): _q3,
    # q3: "having just passed over the reference point (input 4), the pilot returns to terrain
    # following"; new obstacles (1, 5), reports (2) and nearness (3) keep the maneuver going.
    (_q3, 1): _q3, (_q3, 2): _q3, (_q3, 3): _q3, (_q3, 4): _q0, (_q3, 5): _q3,
})


@dataclass(frozen=True)
class Automaton:
    """A deterministic finite automaton (Q, Σ, δ, q0, F); `step` extends δ with NO_INPUT → same state."""

    states: tuple[str, ...]
    alphabet: tuple[int, ...]
    delta: Mapping[tuple[str, int], str]
    initial: str
    final: frozenset[str]

    def __post_init__(self) -> None:
        missing = [(q, s) for q in self.states for s in self.alphabet if (q, s) not in self.delta]
        if missing:
            raise ValueError(f"δ is not total: no entry for {missing}")
        if self.initial not in self.states or not self.final <= set(self.states):
            raise ValueError("the initial and final states must belong to Q")
        if any(target not in self.states for target in self.delta.values()):
            raise ValueError("δ maps outside Q")

    def step(self, state: str, symbol: int) -> str:
        """δ(state, symbol); NO_INPUT leaves the state as it is. Raises KeyError off Q × Σ."""
        if symbol == NO_INPUT:
            if state not in self.states:
                raise KeyError(state)
            return state
        return self.delta[(state, symbol)]

    def run(self, symbols: list[int] | tuple[int, ...], start: str | None = None) -> list[str]:
        """The states visited from `start` (default q0) over `symbols`, the start included."""
        visited = [self.initial if start is None else start]
        for symbol in symbols:
            visited.append(self.step(visited[-1], symbol))
        return visited

    def accepts(self, symbols: list[int] | tuple[int, ...]) -> bool:
        """True when the run from q0 over `symbols` ends in F."""
        return self.run(symbols)[-1] in self.final


FIG7 = Automaton(STATES, ALPHABET, TRANSITIONS, TERRAIN_FOLLOWING, frozenset({TERRAIN_FOLLOWING}))


@dataclass(frozen=True)
class Percepts:
    """What one guidance sample knows for deriving its symbol.

    forward_range (m) and forward_echo: the forward beam's reading. forward_looking: the forward
    beam points forward (False while the survey steers it up, test 7: then it reports nothing about
    obstacles ahead). mapper_free: the mapper's answer this sample (None when it was not asked).
    reference_distance (m): from the vehicle to the stored reference point (None without one). passed_reference: the vehicle's x is beyond the reference point's.
    """

    forward_range: float
    forward_echo: bool
    forward_looking: bool = True
    mapper_free: bool | None = None
    reference_distance: float | None = None
    passed_reference: bool = False


def input_symbol(state: str, percepts: Percepts, survey_range: float, collision_range: float) -> int:
    """The input symbol of this sample (NO_INPUT when nothing happens), by priority 5, 4, 3, 2, 1.

    Forward obstacle: an echo of the forward-looking beam, 5 below `collision_range`, 1 from it up
    to `survey_range`. With a reference point (states q1, q2, q3): 4 once passed over, 3 within
    `collision_range` of it, 2 when the mapper reports free space or the forward beam (looking
    forward) detects nothing within `survey_range`. Danger first: an obstacle at the limit must not
    be masked by a report. In q0 there is no reference, so only 1, 5 or NO_INPUT.
    """
    looking = percepts.forward_looking and percepts.forward_echo
    if looking and percepts.forward_range < collision_range:
        return NEAR_OBSTACLE
    far = looking and percepts.forward_range < survey_range
    if state != TERRAIN_FOLLOWING and percepts.reference_distance is not None:
        if percepts.passed_reference:
            return PASSED_REFERENCE
        if percepts.reference_distance < collision_range:
            return NEAR_REFERENCE
        no_detection = percepts.forward_looking and not far
        if percepts.mapper_free or no_detection:
            return CLEAR
    return FAR_OBSTACLE if far else NO_INPUT
