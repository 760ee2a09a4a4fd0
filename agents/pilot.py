"""The pilot's primitive actions (agents/pilot.aop): the cooperative guidance of §4.3 the AOP way (§5).

The decisions live in pilot.aop: `check.data&go` = `assess.maneuvers` (perceive, consult the mapper
when needed, update the beliefs on the safety of each maneuver) then `keep.maneuvering`, whose ELSE
priorities pick the maneuver believed safe. These functions are the numbers behind the decisions,
with the same laws and the same input derivation as the reference pilot (agents/cooperative.py,
agents/automaton.py):

- `perceive`: the sonar `data` as a `Percept`; the terrain-following command (the scenario's law);
  the forward obstacle; whether the mapper must be asked and where (`reference.coordinates`): on a
  far forward obstacle in q0 (input 1), and about the reference point in q1, q2 and q3;
- `update.safety`: the Fig. 7 input symbol (`automaton.input_symbol`) from the percepts and the
  mapper's answer to *this* sample's query; the reference point kept as the reference pilot keeps
  it; the transition δ(state, symbol) believed as "the next state's maneuver is safe, every other
  unsafe" (tf1/pursuit pilots only ever believe follow.terrain safe);
- the maneuvers: q0 `follow.terrain` = the terrain-following law; q1 `investigate.terrain` and q2
  `careful.terrain.following` = the law when the mapper reports free space over the reference, else
  max(TF, LOS to it); q3 `collision.avoidance.near.terrain` = max(TF, LOS to the reference point)
  (pure LOS on the sample it starts from q0 by input 5). Each sends its command to the plant over the
  command channel (it crosses the link to the plant's transputer) and, in q1 with a steerable
  forward sounder (test 7), the beam's commanded angle.

In the AOP version the maneuver run at a sample is the one the beliefs just updated make safe: the
automaton's *next* state. Every sample is traced as kind "pilot" (symbol, state, command) and each
state change as kind "state"; `PilotEnvironment.states` logs (time, state) for `state_time_s`.

Sonar health (docs/faults.md): `check.sonar`, at every tick, believes `B(sonar, stale)` when no new
ping has come for `stale_s`, or a beam the laws use repeats the very same echo for longer than that
(a live sounder's noise never does), or the downward beam missed two echoes within that time (it
always sees the bed at the reference altitude); `B(sonar, fresh)` once none has held for `stale_s`.
pilot.aop then makes `emerge` capable, the first alternative of `keep.maneuvering`. `emerge` climbs
at the steepest allowed angle, eased to level at the sea surface (the carriage: 1 m short of the
tank's far wall), on a depth dead-reckoned from the last ping's estimate when no ping comes. A tick
with no command (no new ping) repeats the held one, so the plant's watchdog hears a live pilot.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aop.runtime.bindings import Actions

from .automaton import (ATTENTION, CLEAR, COLLISION_AVOIDANCE, FAR_OBSTACLE, FIG7, NEAR_OBSTACLE, NO_INPUT,
                        PASSED_REFERENCE, SURVEY, TERRAIN_FOLLOWING, Percepts, input_symbol)
from .cooperative import Percept, TerrainFollowingPilot, survey_beam_deg
from .guidance import limit_pitch_step
from .sonar import believed_data
from aop.plants.watchdog import WALL_STANDOFF_M

actions = Actions("pilot")

MANEUVERS = {TERRAIN_FOLLOWING: "follow.terrain", SURVEY: "investigate.terrain",
             ATTENTION: "careful.terrain.following", COLLISION_AVOIDANCE: "collision.avoidance.near.terrain"}
OTHER_MANEUVERS = ("cruise.at.constant.depth", "emerge")

# Graceful degradation (the paper's §2.1.1; docs/faults.md): the mapper is believed unavailable
# after this many consecutive queries without an answer in time (3 × the 0.2 s timeout: over a
# second of silence, three guidance samples), and meanwhile the pilot follows the terrain with its
# reference altitude z0 raised by this factor — the map's view of obstacles beyond the sonar's
# beams is lost, so the margin that view bought is taken back in altitude.
MAPPER_TIMEOUTS_UNAVAILABLE = 3
WIDE_MARGIN_FACTOR = 1.5

# Sonar health: the data are stale after this long without a new ping, with a beam frozen, or with
# the downward beam failing (`[agents.pilot] stale_s`): twelve of the sonar operator's 0.4 s INFORMs,
# so a sonar losing half its pings (a gap this long once in about 4000 pings) is not taken for a dead
# one, and an emerge that would only shake the guidance is not started; meanwhile the vehicle flies
# 5 m (the carriage 1 m) blind, a fifth (a third) of the 25 m (3 m) collision limit distance of §4.3.
DEFAULT_STALE_S = 5.0
# The downward beam always sees the bed at the reference altitude (no fault-free run of the fault
# table, docs/faults.md, misses two echoes within stale_s): this many misses make the data stale.
DOWN_MISSES_STALE = 2
# emerge levels off over the last metres below the surface, as the plant's watchdog does
EMERGE_EASE_M = 2.0
# the vehicle's climb that remains (a fifth of the steepest: 6 deg) when blind and reckoned at the surface
BLIND_CLIMB_SHARE = 0.2


@dataclass
class PilotEnvironment:
    """What the pilot's actions work on.

    `laws`: a reference-pilot object giving the laws (TF, LOS, bounds, the carriage's speed) for the
    scenario's platform and law; `cooperative`: False for tf1/pursuit; `command_channel`: the kernel
    channel to the plant's actuator driver; `make_command(value, beam_deg)`: the message it carries;
    `steerable`, `beam_limits_deg`: the forward sounder's motor (test 7). The rest is the pilot's
    working memory between its actions and the state log.
    """

    laws: TerrainFollowingPilot
    cooperative: bool
    command_channel: Any
    make_command: Any
    steerable: bool = False
    beam_limits_deg: tuple[float, float] = (0.0, 180.0)
    state: str = TERRAIN_FOLLOWING
    reference: tuple[float, float] | None = None
    states: list[tuple[float, str]] = field(default_factory=lambda: [(0.0, TERRAIN_FOLLOWING)])
    samples: int = 0
    sent_sample: int = -1                          # the sample the last command was sent for
    # per sample
    percept: Percept | None = None
    tf: float = 0.0
    forward: tuple[float, float] | None = None
    query_time: float = math.nan
    mapper_free: bool | None = None
    answer: Any = None
    symbol: int = NO_INPUT
    pure_los: bool = False
    los_point: tuple[float, float] | None = None
    last_pitch_command: float | None = None
    # graceful degradation: the mapper's health as the pilot sees it
    mapper_available: bool = True
    mapper_misses: int = 0                      # consecutive queries unanswered in time
    unavailable_since: float = math.nan
    degraded: list[tuple[float, float]] = field(default_factory=list)   # closed (from, to) spans
    wide_laws: TerrainFollowingPilot | None = None
    # sonar health (check.sonar) and the emerge maneuver's dead reckoning
    stale_s: float = DEFAULT_STALE_S
    sonar_stale: bool = False
    stale_reason: str = ""
    stale_log: list[tuple[float, str]] = field(default_factory=list)   # (time, reason or "fresh")
    last_ping: Any = None
    last_ping_at: float = math.nan                 # when the newest ping was first believed
    beam_runs: dict[int, tuple[float, float, bool]] = field(default_factory=dict)  # since, range, echo
    emerged_at: float = math.nan
    stale_until: float = -math.inf                 # stale (emerging) at least until then
    last_command: Any = None                       # the latest command sent, and how many so far
    commands: int = 0
    commands_at_tick: int = 0                      # `commands` at the previous tick's check.sonar
    heartbeat_due: bool = False
    down_misses: list[float] = field(default_factory=list)  # ping times of the last stale_s
    reckon: tuple[float, float, float] | None = None   # (time, depth, depth rate) while emerging

    def degraded_s(self, now: float) -> float:
        """Seconds the pilot has believed the mapper unavailable, up to `now`."""
        open_span = 0.0 if self.mapper_available else now - self.unavailable_since
        return sum(b - a for a, b in self.degraded) + open_span


@actions.primitive("perceive", instructions=2500)
def perceive(ctx) -> bool:
    """Read `data`; compute the terrain-following command; decide whether to ask the mapper."""
    env: PilotEnvironment = ctx.env
    data = believed_data(ctx)
    if data is None:
        return False
    laws = env.laws
    percept = Percept(data.x, data.z, data.theta, data.z_rate, np.asarray(data.ranges),
                      np.asarray(data.echo), np.asarray(data.mount_deg))
    env.percept = percept
    env.samples += 1
    env.tf, _ = _following_laws(env).terrain_following(percept)
    env.forward = laws.forward_point(percept) if laws.forward_looking(percept) else None
    env.answer, env.mapper_free, env.query_time = None, None, math.nan
    origin = None
    if env.cooperative:
        if env.state != TERRAIN_FOLLOWING and env.reference is not None:
            origin = env.reference                                   # q1, q2, q3: about the reference
        elif env.state == TERRAIN_FOLLOWING and env.forward is not None:
            fan = laws.fan(percept)
            if fan.forward_echo and laws.params.collision_range <= fan.forward < laws.params.survey_range:
                origin = env.forward                                 # input 1: about the obstacle
    if env.cooperative and not env.mapper_available and origin is None:
        origin = _probe_origin(env)
    if origin is not None:
        # The window's origin and the free height the pilot needs over the obstacle: its margin z0
        # (it passes z0 over the highest obstacle), "enough free space" (§7, mapper.py).
        ctx.believe("reference.coordinates", (float(origin[0]), float(origin[1]), float(laws.params.z0)))
    needed = "needed" if origin is not None else "unneeded"
    if ctx.belief("mapper.query") != needed:
        ctx.believe("mapper.query", needed)
    return True


@actions.primitive("prepare.query", instructions=100)
def prepare_query(ctx) -> bool:
    """Remember when this sample's query went out: only an answer believed since counts."""
    ctx.env.query_time = ctx.now
    return True


@actions.primitive("go.on", instructions=20)
def go_on(ctx) -> bool:
    """No consultation this sample."""
    return True


def _fresh_answer(ctx, env: PilotEnvironment) -> Any:
    """The mapper's window result believed since this sample's query (None: not asked, or timed out)."""
    if math.isnan(env.query_time):
        return None
    record = ctx.mind.beliefs.records.get("highest.obstacle")
    if record is None or record.time < env.query_time or record.source != "mapper":
        return None
    return record.value


@actions.primitive("update.safety", instructions=3000)
def update_safety(ctx) -> bool:
    """Fig. 7 as belief updating: the input symbol, the reference point, the safe maneuver."""
    env: PilotEnvironment = ctx.env
    if env.percept is None:
        return False
    laws, percept, state = env.laws, env.percept, env.state
    if not env.cooperative:
        next_state, symbol = TERRAIN_FOLLOWING, NO_INPUT
    else:
        answer = _fresh_answer(ctx, env)
        env.answer = answer
        _track_mapper(ctx, env, answer)
        env.mapper_free = None if answer is None else bool(answer.found and answer.free_over)
        fan = laws.fan(percept)
        reference = env.reference if state != TERRAIN_FOLLOWING else None
        percepts = Percepts(
            forward_range=fan.forward, forward_echo=fan.forward_echo,
            forward_looking=laws.forward_looking(percept),
            mapper_free=env.mapper_free,
            reference_distance=None if reference is None else
            math.hypot(reference[0] - percept.x, reference[1] - percept.z),
            passed_reference=reference is not None and percept.x > reference[0])
        symbol = input_symbol(state, percepts, laws.params.survey_range, laws.params.collision_range)
        forward = env.forward
        env.pure_los, env.los_point = False, None
        # The reference point, kept exactly as the reference pilot keeps it (agents/cooperative.py).
        if state == TERRAIN_FOLLOWING:
            if symbol == FAR_OBSTACLE and forward is not None:
                env.reference = (answer.x, answer.z) if answer is not None and answer.found else forward
            elif symbol == NEAR_OBSTACLE and forward is not None:
                env.reference, env.pure_los = forward, True
        elif state in (SURVEY, ATTENTION):
            if symbol == NEAR_OBSTACLE and forward is not None:
                env.reference = _steeper(laws, percept, env.reference, forward)
            elif symbol == PASSED_REFERENCE:
                env.reference = None
            else:
                point = (answer.x, answer.z) if answer is not None and answer.found else env.reference
                if symbol == CLEAR:
                    env.reference = point
                env.los_point = point
        else:
            if symbol == PASSED_REFERENCE:
                env.reference = None
            else:
                if answer is not None and answer.found:
                    env.reference = (answer.x, answer.z)
                if forward is not None and fan.forward < laws.params.survey_range:
                    env.reference = _steeper(laws, percept, env.reference, forward)
        next_state = FIG7.step(state, symbol)
        if next_state != TERRAIN_FOLLOWING and env.reference is None:
            next_state = TERRAIN_FOLLOWING          # nothing to survey or avoid without a reference
        if not env.mapper_available and next_state in (SURVEY, ATTENTION):
            next_state = TERRAIN_FOLLOWING          # survey and attention need the map
    env.symbol = symbol
    safe = MANEUVERS[next_state]
    for maneuver in (*MANEUVERS.values(), *OTHER_MANEUVERS):
        value = "safe" if maneuver == safe else "unsafe"
        if ctx.belief(maneuver) != value:
            ctx.believe(maneuver, value)
    if next_state != env.state:
        env.state = next_state
        env.states.append((ctx.now, next_state))
        ctx.emit("state", state=next_state, symbol=symbol, previous=state)
    return True


# ------------------------------------------------------------------------- graceful degradation

def _following_laws(env: PilotEnvironment) -> TerrainFollowingPilot:
    """The laws the terrain-following command comes from: the scenario's, or while the mapper is
    unavailable the same laws with z0 × WIDE_MARGIN_FACTOR."""
    if env.mapper_available:
        return env.laws
    if env.wide_laws is None:
        laws = env.laws
        wide = dataclasses.replace(laws.params, z0=laws.params.z0 * WIDE_MARGIN_FACTOR)
        env.wide_laws = TerrainFollowingPilot(wide, laws.layout, law=laws.law, platform=laws.platform,
                                              speed=laws.speed)
    return env.wide_laws


def _probe_origin(env: PilotEnvironment) -> tuple[float, float]:
    """Where a probe of an unavailable mapper looks when the sample needs no window: ahead along
    the forward beam if it sees something, else just below the vehicle."""
    if env.forward is not None:
        return env.forward
    return (env.percept.x, env.percept.z + env.laws.params.z0)


def _track_mapper(ctx, env: PilotEnvironment, answer: Any) -> None:
    """Update the belief `mapper` (available / unavailable) from this sample's consultation.

    Available: a query unanswered in time (no fresh answer) counts a miss, an answer resets the
    count; MAPPER_TIMEOUTS_UNAVAILABLE misses in a row make it unavailable. Unavailable: any answer
    from the mapper believed since it became so (a probe's, however late) makes it available.
    """
    if env.mapper_available:
        if math.isnan(env.query_time):
            return                                      # not consulted this sample
        env.mapper_misses = 0 if answer is not None else env.mapper_misses + 1
        if env.mapper_misses < MAPPER_TIMEOUTS_UNAVAILABLE:
            return
        env.mapper_available, env.unavailable_since = False, ctx.now
    else:
        record = ctx.mind.beliefs.records.get("highest.obstacle")
        if record is None or record.source != "mapper" or record.time <= env.unavailable_since:
            return
        env.mapper_available, env.mapper_misses = True, 0
        env.degraded.append((env.unavailable_since, ctx.now))
    value = "available" if env.mapper_available else "unavailable"
    ctx.believe("mapper", value)


def _steeper(laws: TerrainFollowingPilot, percept: Percept, reference, forward):
    """The reference, replaced by the forward obstacle when its LOS is steeper (§4.3, q3)."""
    if reference is None or laws.los(percept, forward)[0] > laws.los(percept, reference)[0]:
        return forward
    return reference


def _send(ctx, env: PilotEnvironment, angle: float, maneuver: str, target=None):
    """Send the command for `angle` (θref, or the carriage's speed) and the steerable beam's angle."""
    if env.sent_sample == env.samples:
        # the standing commitments re-run the maneuver: one command per sample, but a tick after
        # one without any repeats the held command, so the plant's watchdog hears a live pilot
        if env.heartbeat_due and env.last_command is not None:
            env.heartbeat_due = False
            yield env.command_channel.write(env.last_command)
        return True
    env.sent_sample = env.samples
    env.heartbeat_due = False
    laws = env.laws
    if laws.platform == "vehicle":      # a ramp the autopilot can follow (guidance.limit_pitch_step)
        angle = limit_pitch_step(env.last_pitch_command, angle, laws.params.max_pitch_step)
        env.last_pitch_command = angle
    value = angle if laws.platform == "vehicle" else laws.speed_for(angle)
    beam = _beam_command(env) if env.steerable else math.nan
    ctx.emit("pilot", maneuver=maneuver, state=env.state, symbol=env.symbol, command=round(value, 6),
             target=None if target is None else [round(v, 6) for v in target],
             mapper_free=env.mapper_free)
    env.last_command = env.make_command(value, beam)
    env.commands += 1
    yield env.command_channel.write(env.last_command)
    return True


def _beam_command(env: PilotEnvironment) -> float:
    """Test 7: in survey the forward beam looks over the reference obstacle
    (cooperative.survey_beam_deg); otherwise nominal."""
    laws, percept = env.laws, env.percept
    nominal = laws.layout.nominal_deg[laws.layout.forward]
    if env.state != SURVEY or env.reference is None:
        return nominal
    free = env.answer.free_above_m if env.answer is not None else 0.0
    return survey_beam_deg(percept, env.reference, laws.params.z0, env.beam_limits_deg, free)


def _toward_reference(env: PilotEnvironment) -> tuple[float, Any]:
    """max(TF, LOS to the reference − z0) and the LOS target (TF alone without a reference)."""
    point = env.los_point or env.reference
    if point is None:
        return env.tf, None
    los, target = env.laws.los(env.percept, point)
    return max(env.tf, los), target


@actions.primitive("follow.terrain", instructions=1500)
def follow_terrain(ctx):
    """q0: the terrain-following law of the scenario (tf1 §4.1 or pursuit §4.2)."""
    env: PilotEnvironment = ctx.env
    if env.percept is None:
        return False
    return (yield from _send(ctx, env, env.tf, "follow.terrain"))


@actions.primitive("investigate.terrain", instructions=1500)
def investigate_terrain(ctx):
    """q1 survey: follow the terrain if the mapper reports free space, else max(TF, LOS)."""
    env: PilotEnvironment = ctx.env
    angle, target = (env.tf, None) if env.mapper_free else _toward_reference(env)
    return (yield from _send(ctx, env, angle, "investigate.terrain", target))


@actions.primitive("careful.terrain.following", instructions=1500)
def careful_terrain_following(ctx):
    """q2 attention: the survey's course of action with what the map already knows."""
    env: PilotEnvironment = ctx.env
    angle, target = (env.tf, None) if env.mapper_free else _toward_reference(env)
    return (yield from _send(ctx, env, angle, "careful.terrain.following", target))


@actions.primitive("collision.avoidance.near.terrain", instructions=1500)
def collision_avoidance_near_terrain(ctx):
    """q3: turn up by max(LOS to the reference point, TF); pure LOS on entering from q0 (input 5)."""
    env: PilotEnvironment = ctx.env
    if env.pure_los and env.reference is not None:
        angle, target = env.laws.los(env.percept, env.reference)
    else:
        angle, target = _toward_reference(env)
    return (yield from _send(ctx, env, angle, "collision.avoidance.near.terrain", target))


@actions.primitive("cruise.at.constant.depth", instructions=500)
def cruise_at_constant_depth(ctx):
    """Hold the present depth: a level pitch command (zero transversal speed for the carriage)."""
    env: PilotEnvironment = ctx.env
    return (yield from _send(ctx, env, env.laws.params.trim_pitch, "cruise.at.constant.depth"))


@actions.primitive("emerge", instructions=500)
def emerge(ctx):
    """Climb away from the terrain at the steepest allowed angle, levelling off at the surface;
    with stale sonar data once per tick (no new sample comes to pace it)."""
    env: PilotEnvironment = ctx.env
    if env.sonar_stale and env.emerged_at != ctx.now:
        env.sent_sample = -1
    env.emerged_at = ctx.now
    return (yield from _send(ctx, env, _emerge_angle(ctx, env), "emerge"))


# ------------------------------------------------------------------------------------ sonar health

@actions.primitive("check.sonar", instructions=300)
def check_sonar(ctx) -> bool:
    """Believe `B(sonar, stale)` or `B(sonar, fresh)` from the pings' arrival and the beams' readings.

    Nothing before the first ping: a sonar that never starts leaves the pilot without a command to
    send, and the plant's watchdog surfaces the vehicle."""
    env: PilotEnvironment = ctx.env
    env.heartbeat_due = env.commands == env.commands_at_tick      # nothing sent during the last tick
    env.commands_at_tick = env.commands
    data = believed_data(ctx)
    if data is None or env.stale_s <= 0:           # no ping yet, or the check turned off
        return True
    if data is not env.last_ping:
        env.last_ping, env.last_ping_at = data, ctx.now
        _track_beams(env, data)
    reason = _staleness(env, data, ctx.now)
    if reason is not None:
        env.stale_until = ctx.now + env.stale_s        # fresh again after stale_s without a reason
    stale = reason is not None or (env.sonar_stale and ctx.now < env.stale_until)
    if stale != env.sonar_stale:
        env.sonar_stale = stale
        env.stale_reason = reason or ""
        env.stale_log.append((ctx.now, reason or "fresh"))
        if not stale:
            env.reckon = None
        ctx.believe("sonar", "stale" if stale else "fresh")
    return True


def _track_beams(env: PilotEnvironment, data: Any) -> None:
    """For each beam the laws use, since when (ping time) it has read the same (the same range with
    an echo; a beam without echo is not frozen, it sees nothing), and the ping times of the
    downward beam's missed echoes within stale_s."""
    down = env.laws.layout.down
    if not data.echo[down]:
        env.down_misses.append(float(data.time))
    while env.down_misses and data.time - env.down_misses[0] > env.stale_s:
        env.down_misses.pop(0)
    for i in env.laws.layout.fan_indices:
        rng, echo = float(data.ranges[i]), bool(data.echo[i])
        run = env.beam_runs.get(i)
        same = run is not None and run[2] == echo and (not echo or run[1] == rng)
        if not same:
            env.beam_runs[i] = (float(data.time), rng, echo)


def _staleness(env: PilotEnvironment, data: Any, now: float) -> str | None:
    """Why the sonar data are stale, or None: no new ping, a frozen echo, a failing downward beam."""
    limit = env.stale_s
    if now - env.last_ping_at > limit:
        return "no new ping"
    layout = env.laws.layout
    for i, (since, _, echo) in sorted(env.beam_runs.items()):
        if echo and data.time - since > limit:
            return f"beam {layout.nominal_deg[i]:g} stuck"
    if len(env.down_misses) >= DOWN_MISSES_STALE:
        return f"beam {layout.nominal_deg[layout.down]:g} missing echoes"
    return None


def _emerge_angle(ctx, env: PilotEnvironment) -> float:
    """The steepest allowed climb (θref; the carriage's path angle), eased to level over the last
    EMERGE_EASE_M above the safe line: the sea surface, or for the carriage WALL_STANDOFF_M short of
    the tank's far wall at z = 0. The depth is the newest ping's estimate, dead-reckoned since at
    the rate of the last emerge command (or the estimated depth rate)."""
    laws, data, now = env.laws, env.last_ping, ctx.now
    if data is None:
        return laws.params.pitch_limit
    base_t, base_z, rate = float(data.time), float(data.z), float(data.z_rate)
    if env.reckon is not None and env.reckon[0] >= base_t:
        base_t, base_z, rate = env.reckon
    depth = base_z + rate * (now - base_t)
    safe_z = 0.0 if laws.platform == "vehicle" else WALL_STANDOFF_M
    share = min(1.0, max(0.0, (depth - safe_z) / EMERGE_EASE_M))
    if laws.platform == "vehicle" and now - env.last_ping_at > env.stale_s:
        # Blind (no ping): the reckoning ignores the angle of attack and overestimates the climb,
        # so the vehicle cannot know it has arrived; it keeps climbing gently to the surface.
        share = max(share, BLIND_CLIMB_SHARE)
    trim = laws.params.trim_pitch if laws.platform == "vehicle" else 0.0
    angle = trim + (laws.params.pitch_limit - trim) * share
    if laws.platform == "vehicle":
        rate = -laws.speed * math.sin(angle)
    else:
        rate = laws.speed_for(angle)
    env.reckon = (now, depth, rate)
    return angle
