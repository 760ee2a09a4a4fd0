"""The pilot's primitive actions (agents/pilot.aop): what the pilot senses and how it acts.

Every decision of the cooperative guidance (§4.3 the AOP way, §5) is in pilot.aop: the Fig. 7
inputs, the safety of each maneuver (belief rules), the reference point, when to consult or probe
the mapper, the degraded mode without it, emerging and cruising. These functions only

- *sense*: `perceive` turns the sonar `data` into numeric beliefs — the forward beam's range and
  whether it looks forward, the forward obstacle's point and the line of sight (LOS) to it, the
  distance to the reference point the mind holds, whether it has been passed and the LOS to it,
  whether the downward or an intermediate beam echoes and how far the downward beam reaches, how
  long a beam has repeated the very same echo, how long a beam has given no valid reading
  (`beam.invalid.s`; meanwhile the laws see its last valid reading, never a lost one taken for open
  water), how long the downward beam has heard no echo (`down.silent.s`), when the newest ping
  came and where the vehicle was (`ping`, `sample(t, x, z)`); `read.answer` turns
  the mapper's answer into `mapper.free`, `mapper.point` and the LOS to it;
- *act*: each maneuver computes its command with the guidance laws (agents/guidance.py, through
  the scenario's laws object) and sends it to the plant, and records what it is doing as
  `B(current.maneuver, name)`: the maneuver state of Fig. 7 is the maneuver being carried out.

The LOS angles are sensed because comparing two of them ("the forward obstacle's LOS is steeper")
needs the bounded atan of eq. 9, which the language has no business computing; the distance is
sensed for the same reason (a square root). No primitive believes the safety of a maneuver: those
beliefs are derived, and `ctx.believe` refuses a derived fact.

Every sample is traced as kind "pilot" (the maneuver, its state label, the input symbol, the
maneuvers believed safe at the choice, the command) and each state change as kind "state";
`PilotEnvironment.states` logs (time, state) for `state_time_s`; `PilotEnvironment.samples_log`
keeps each sample's percept and mapper answer for the independent check against the reference
pilot (tests/test_equivalence.py).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aop.plants.watchdog import WALL_STANDOFF_M
from aop.runtime.bindings import Actions

from .guidance import Percept, limit_pitch_step, survey_beam_deg
from .sonar import believed_data

actions = Actions("pilot")

#: The maneuver states of Fig. 7 by the maneuver that carries each out (the others keep no label
#: of the paper: they are traced under their own names).
STATE_OF = {"follow.terrain": "q0", "investigate.terrain": "q1", "careful.terrain.following": "q2",
            "collision.avoidance.near.terrain": "q3", "cruise.at.constant.depth": "cruise",
            "emerge": "emerge"}
MANEUVERS = tuple(STATE_OF)

# Graceful degradation (the paper's §2.1.1; docs/faults.md): pilot.aop believes the mapper
# unavailable after three consecutive unanswered consultations and then derives
# `B(terrain.margin, wide)`; the laws then run with the reference altitude z0 raised by this factor —
# the map's view of obstacles beyond the sonar's beams is lost, so the margin it bought is taken
# back in altitude.
WIDE_MARGIN_FACTOR = 1.5

# Sonar health (docs/faults.md; the decision is pilot.aop's): the data are stale after this long
# without a new ping, with a beam frozen, or with the downward beam failing (`[agents.pilot]
# stale_s`, sensed as `stale.limit`): twelve of the sonar operator's 0.4 s INFORMs, so a sonar losing
# half its pings (a gap this long once in about 4000 pings) is not taken for a dead one; meanwhile
# the vehicle flies 5 m (the carriage 1 m) blind, a fifth (a third) of the 25 m (3 m) collision
# limit distance of §4.3.
DEFAULT_STALE_S = 5.0
# emerge levels off over the last metres below the surface, as the plant's watchdog does
EMERGE_EASE_M = 2.0
# the vehicle's climb that remains (a fifth of the steepest: 6 deg) when blind and reckoned at the surface
BLIND_CLIMB_SHARE = 0.2


@dataclass
class PilotEnvironment:
    """What the pilot's actions work on.

    `laws`: the laws object of the scenario's platform and law (TF, LOS, fan, bounds, the
    carriage's speed); `cooperative`: False for tf1/pursuit; `command_channel`: the kernel channel
    to the plant's actuator driver; `make_command(value, beam_deg)`: the message it carries;
    `steerable`, `beam_limits_deg`: the forward sounder's motor (test 7). The rest is what sensing
    keeps between pings, the state log, and the record of each sample.
    """

    laws: Any
    cooperative: bool
    command_channel: Any
    make_command: Any
    steerable: bool = False
    beam_limits_deg: tuple[float, float] = (0.0, 180.0)
    state: str = "q0"
    states: list[tuple[float, str]] = field(default_factory=lambda: [(0.0, "q0")])
    samples: int = 0
    percept: Percept | None = None
    answer: Any = None
    last_data: Any = None
    last_pitch_command: float | None = None
    beam_runs: dict[int, tuple[float, float, bool]] = field(default_factory=dict)  # since, range, echo
    # per beam: its last valid reading (range, echo, max range), and since when (ping time) it has
    # given none (absent while it is valid)
    last_valid: dict[int, tuple[float, bool, float]] = field(default_factory=dict)
    invalid_since: dict[int, float] = field(default_factory=dict)
    down_silent_since: float | None = None   # ping time of the downward beam's first miss since its last echo
    # sonar health: the limit, the log of pilot.aop's B(sonar, ...) changes, the emerge's reckoning
    stale_s: float = DEFAULT_STALE_S
    sonar_stale: bool = False
    stale_log: list[tuple[float, str]] = field(default_factory=list)   # (time, reason or "fresh")
    last_ping_at: float = math.nan                 # when the newest ping was first believed
    emerged_at: float = math.nan
    reckon: tuple[float, float, float] | None = None   # (time, depth, depth rate) while emerging
    # one command per sample; the held one repeated when a tick sent none (the plant's watchdog)
    sent_sample: int = -1
    last_command: Any = None
    commands: int = 0
    commands_at_tick: int = 0
    heartbeat_due: bool = False
    samples_log: list[dict] = field(default_factory=list)
    first_sample_at: float = math.nan
    # the mapper's health as the pilot's beliefs say it, for degraded_s
    mapper_available: bool = True
    unavailable_since: float = math.nan
    degraded: list[tuple[float, float]] = field(default_factory=list)   # closed (from, to) spans
    wide_laws: Any = None

    def degraded_s(self, now: float) -> float:
        """Seconds the pilot has believed the mapper unavailable, up to `now`."""
        open_span = 0.0 if self.mapper_available else now - self.unavailable_since
        return sum(b - a for a, b in self.degraded) + open_span


def _set(ctx, fact: str, value: Any) -> None:
    """Believe `fact` only when its value changes (a belief's `since` is when it last changed)."""
    if ctx.belief(fact) != value:
        ctx.believe(fact, value)


def _drop(ctx, fact: str) -> None:
    if ctx.belief(fact) is not None:
        ctx.forget(fact)


def _point(p) -> tuple[str, float, float]:
    return ("point", float(p[0]), float(p[1]))


# ----------------------------------------------------------------------------------- sensing

@actions.primitive("perceive", instructions=2500)
def perceive(ctx) -> bool:
    """Turn the newest sonar `data` into numeric beliefs (module doc)."""
    env: PilotEnvironment = ctx.env
    data = believed_data(ctx)
    if data is None:                                 # before the first ping (the bare fact `data`)
        return False
    laws = env.laws
    if env.samples == 0:                             # the guidance's constants, once
        p = laws.params
        ctx.believe("guidance", "cooperative" if env.cooperative else "terrain.following")
        ctx.believe("survey.limit", float(p.survey_range))
        ctx.believe("collision.limit", float(p.collision_range))
        ctx.believe("margin", float(p.z0))
        ctx.believe("stale.limit", float(env.stale_s))
        ctx.believe("platform", laws.platform)
        env.first_sample_at = ctx.now
    elif env.samples == 1:
        # how high above the vehicle a LOS target may lie and still be reached from the collision
        # limit (guidance.PilotLaws.rise_limit), with the guidance sample interval as flown; which
        # platform heeds it is pilot.aop's decision (`B(platform, vehicle)`)
        ctx.believe("rise.limit", float(laws.rise_limit(ctx.now - env.first_sample_at)))
    if data is not env.last_data:
        env.last_data, env.last_ping_at = data, ctx.now
        _track_validity(env, data)
        _track_beams(env, data)
    ranges, echo, reach = _readings(env, data)
    percept = Percept(data.x, data.z, data.theta, data.z_rate, ranges, echo, np.asarray(data.mount_deg))
    env.percept = percept
    env.samples += 1
    env.answer = None
    fan = laws.fan(percept)
    looking = laws.forward_looking(percept)
    forward = laws.forward_point(percept) if looking else None
    # when the newest ping came (its arrival: a ping delayed on its way is not yet old) and where
    ctx.believe("ping", ("sample", float(env.last_ping_at), float(percept.x), float(percept.z)))
    _set(ctx, "forward.looking", bool(looking))
    # the forward beam's range, obstacle and LOS only while it sees one (nothing reads them else)
    if forward is not None:
        ctx.believe("forward.range", float(fan.forward))
        ctx.believe("forward.obstacle", _point(forward))
        ctx.believe("forward.los", laws.los_angle(percept, forward))
    else:
        for fact in ("forward.range", "forward.obstacle", "forward.los"):
            _drop(ctx, fact)
    reference = ctx.belief("reference")
    if type(reference) is tuple and len(reference) == 3:
        rx, rz = reference[1], reference[2]
        ctx.believe("reference.distance", math.hypot(rx - percept.x, rz - percept.z))
        _set(ctx, "reference.passed", bool(percept.x > rx))
        ctx.believe("reference.rise", float(percept.z - (rz - laws.params.z0)))   # of its LOS target
        ctx.believe("reference.los", laws.los_angle(percept, (rx, rz)))
    else:
        for fact in ("reference.distance", "reference.passed", "reference.los", "reference.rise"):
            _drop(ctx, fact)
    bed = [i for i in (laws.layout.down, *laws.layout.middle)]
    _set(ctx, "bed.echo", bool(echo[bed].any()))
    # how far the downward beam reaches (the range it reports when it hears nothing)
    _set(ctx, "down.reach", float(reach[laws.layout.down]))
    _set(ctx, "beam.frozen.s", float(_frozen(env, data)[1]))
    _set(ctx, "beam.invalid.s", float(_invalid_for(env, data)[1]))
    silent = 0.0 if env.down_silent_since is None else data.time - env.down_silent_since
    _set(ctx, "down.silent.s", float(silent))
    return True


def _track_validity(env: PilotEnvironment, data: Any) -> None:
    """Per beam the laws use: its last valid reading, and since when (ping time) it has had none."""
    for i in env.laws.layout.fan_indices:
        if data.beam_valid(i):
            env.last_valid[i] = (float(data.ranges[i]), bool(data.echo[i]), float(data.max_range[i]))
            env.invalid_since.pop(i, None)
        else:
            env.invalid_since.setdefault(i, float(data.time))


def _readings(env: PilotEnvironment, data: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ranges, echo flags and reaches the laws see: each invalid beam's last valid reading (held
    for at most stale_s: pilot.aop finds the data lost after that), or before any valid one, no echo
    and no reach (a beam that never gave a reading tells nothing)."""
    if not env.invalid_since:                        # every beam valid (every fault-free ping): no copies
        return np.asarray(data.ranges), np.asarray(data.echo), np.asarray(data.max_range)
    ranges = np.array(data.ranges, dtype=float)
    echo = np.array(data.echo, dtype=bool)
    reach = np.array(data.max_range, dtype=float)
    for i in env.invalid_since:
        ranges[i], echo[i], reach[i] = env.last_valid.get(i, (float(data.ranges[i]), False, 0.0))
    return ranges, echo, reach


def _invalid_for(env: PilotEnvironment, data: Any) -> tuple[int | None, float]:
    """The beam that has given no valid reading longest, and for how long (ping time, s)."""
    if not env.invalid_since:
        return None, 0.0
    since, beam = min((t, i) for i, t in env.invalid_since.items())
    return beam, float(data.time - since)


def _frozen(env: PilotEnvironment, data: Any) -> tuple[int | None, float]:
    """The beam that has repeated the very same echo longest, and for how long (ping time, s)."""
    runs = [(data.time - since, i) for i, (since, _, echo) in env.beam_runs.items() if echo]
    if not runs:
        return None, 0.0
    seconds, beam = max(runs)
    return beam, float(seconds)


def _track_beams(env: PilotEnvironment, data: Any) -> None:
    """For each beam the laws use, since when (ping time) it has read the very same echo (a beam
    without echo is not frozen: it sees nothing), and since when the downward beam has heard no echo
    (a lost reading is neither: it says nothing of the bed)."""
    layout = env.laws.layout
    if data.beam_valid(layout.down):
        if data.echo[layout.down]:
            env.down_silent_since = None
        elif env.down_silent_since is None:
            env.down_silent_since = float(data.time)
    gated = getattr(data, "gated", ())
    for i in layout.fan_indices:
        if not data.beam_valid(i):
            continue
        rng, echo = float(data.ranges[i]), bool(data.echo[i])
        if gated and math.isfinite(gated[i]):   # an echo the sonar operator gated out is still
            rng, echo = float(gated[i]), True  # the transducer's reading: frozen if it repeats
        run = env.beam_runs.get(i)
        if run is None or run[2] != echo or (echo and run[1] != rng):
            env.beam_runs[i] = (float(data.time), rng, echo)


@actions.primitive("read.answer", instructions=300)
def read_answer(ctx) -> bool:
    """The mapper's answer believed since this sample's query (pilot.aop forgets the old one when
    it asks): `mapper.free`, and when the window holds an obstacle `mapper.point` and `mapper.los`."""
    env: PilotEnvironment = ctx.env
    record = ctx.mind.beliefs.records.get("highest.obstacle")
    answer = record.value if record is not None and record.source == "mapper" \
        and hasattr(record.value, "found") else None
    env.answer = answer
    if answer is None:
        for fact in ("mapper.free", "mapper.point", "mapper.los"):
            _drop(ctx, fact)
    else:
        _set(ctx, "mapper.free", bool(answer.free_over))   # an empty window may report free space too
        if answer.found and env.percept is not None:
            ctx.believe("mapper.point", _point((answer.x, answer.z)))
            ctx.believe("mapper.los", env.laws.los_angle(env.percept, (answer.x, answer.z)))
        else:
            _drop(ctx, "mapper.point")
            _drop(ctx, "mapper.los")
    return True


# --------------------------------------------------------------------------------------- acting

def _laws(ctx, env: PilotEnvironment):
    """The laws of this sample: the scenario's, or with z0 × WIDE_MARGIN_FACTOR while pilot.aop
    believes `B(terrain.margin, wide)`."""
    if ctx.belief("terrain.margin") != "wide":
        return env.laws
    if env.wide_laws is None:
        laws = env.laws
        wide = dataclasses.replace(laws.params, z0=laws.params.z0 * WIDE_MARGIN_FACTOR)
        env.wide_laws = type(laws)(wide, laws.layout, law=laws.law, platform=laws.platform, speed=laws.speed)
    return env.wide_laws


def _tf(ctx, env: PilotEnvironment) -> float:
    """The terrain-following command (the scenario's law, eq. 3)."""
    return _laws(ctx, env).terrain_following(env.percept)[0]


def _ref(ctx, fact: str):
    value = ctx.belief(fact)
    return (value[1], value[2]) if type(value) is tuple and len(value) == 3 else None


def _toward(ctx, env: PilotEnvironment, tf: float):
    """max(TF, LOS to the LOS point or the reference − z0) and the LOS target (TF alone without one)."""
    point = _ref(ctx, "los.point") or _ref(ctx, "reference")
    if point is None:
        return tf, None
    los, target = env.laws.los(env.percept, point)
    return max(tf, los), target


def _terrain_clear(ctx) -> bool:
    """pilot.aop's B(terrain.clear): survey and attention follow the terrain."""
    return ctx.belief("terrain.clear") is True


def _send(ctx, env: PilotEnvironment, angle: float, maneuver: str, target=None):
    """Record the maneuver being carried out, send the command for `angle` (θref, or the carriage's
    speed) and the steerable beam's angle. One command per sample: a standing commitment that runs
    the maneuver again on a tick without a new ping sends nothing, except the held command when
    the last tick sent none (hold.command: the plant's watchdog must hear a live pilot)."""
    if env.sent_sample == env.samples:
        if env.heartbeat_due and env.last_command is not None:
            env.heartbeat_due = False
            yield env.command_channel.write(env.last_command)
        return True
    env.sent_sample = env.samples
    env.heartbeat_due = False
    laws = env.laws
    previous = env.state
    state = STATE_OF[maneuver]
    symbol = ctx.belief("input", 0)
    safe = [m for m in MANEUVERS if ctx.belief(m) == "safe"]
    asked = ctx.belief("mapper.query") == "needed"          # this sample's, before the state moves
    _set(ctx, "current.maneuver", maneuver)
    _track_mapper(ctx, env)
    env.samples_log.append({"t": ctx.now, "percept": env.percept, "answer": env.answer, "state": state,
                            "symbol": int(symbol), "safe": safe, "reference": _ref(ctx, "reference"),
                            "asked": asked})
    if state != previous:
        env.state = state
        env.states.append((ctx.now, state))
        ctx.emit("state", state=state, symbol=symbol, previous=previous)
    if laws.platform == "vehicle":      # a ramp the autopilot can follow (guidance.limit_pitch_step)
        angle = limit_pitch_step(env.last_pitch_command, angle, laws.params.max_pitch_step)
        env.last_pitch_command = angle
    value = angle if laws.platform == "vehicle" else laws.speed_for(angle)
    beam = _beam_command(ctx, env) if env.steerable else math.nan
    ctx.emit("pilot", maneuver=maneuver, state=state, symbol=symbol, safe=safe, command=round(value, 6),
             target=None if target is None else [round(v, 6) for v in target],
             mapper_free=ctx.belief("mapper.free"))
    env.last_command = env.make_command(value, beam)
    env.commands += 1
    yield env.command_channel.write(env.last_command)
    return True


def _track_mapper(ctx, env: PilotEnvironment) -> None:
    """Log the spans the mind believes the mapper unavailable (for degraded_s)."""
    available = ctx.belief("mapper") != "unavailable"
    if available == env.mapper_available:
        return
    env.mapper_available = available
    if available:
        env.degraded.append((env.unavailable_since, ctx.now))
    else:
        env.unavailable_since = ctx.now


def _beam_command(ctx, env: PilotEnvironment) -> float:
    """Test 7: where pilot.aop believes `beam.over.reference` the forward beam looks over the
    reference obstacle (guidance.survey_beam_deg); otherwise nominal."""
    laws, percept = env.laws, env.percept
    nominal = laws.layout.nominal_deg[laws.layout.forward]
    reference = _ref(ctx, "reference")
    if ctx.belief("beam.over.reference") is not True or reference is None:   # pilot.aop decides
        return nominal
    free = env.answer.free_above_m if env.answer is not None else 0.0
    return survey_beam_deg(percept, reference, laws.params.z0, env.beam_limits_deg, free)


@actions.primitive("follow.terrain", instructions=1500)
def follow_terrain(ctx):
    """q0: the terrain-following law of the scenario (tf1 §4.1 or pursuit §4.2)."""
    env: PilotEnvironment = ctx.env
    if env.percept is None:
        return False
    return (yield from _send(ctx, env, _tf(ctx, env), "follow.terrain"))


@actions.primitive("investigate.terrain", instructions=1500)
def investigate_terrain(ctx):
    """q1 survey: follow the terrain while pilot.aop believes `B(terrain.clear)` (free space over
    the reference, and the climb can wait), else max(TF, LOS)."""
    env: PilotEnvironment = ctx.env
    tf = _tf(ctx, env)
    angle, target = (tf, None) if _terrain_clear(ctx) else _toward(ctx, env, tf)
    return (yield from _send(ctx, env, angle, "investigate.terrain", target))


@actions.primitive("careful.terrain.following", instructions=1500)
def careful_terrain_following(ctx):
    """q2 attention: the survey's course of action with what the map already knows."""
    env: PilotEnvironment = ctx.env
    tf = _tf(ctx, env)
    angle, target = (tf, None) if _terrain_clear(ctx) else _toward(ctx, env, tf)
    return (yield from _send(ctx, env, angle, "careful.terrain.following", target))


@actions.primitive("collision.avoidance.near.terrain", instructions=1500)
def collision_avoidance_near_terrain(ctx):
    """q3: max(LOS to the reference point, TF); pure LOS when pilot.aop believes `pure.los`."""
    env: PilotEnvironment = ctx.env
    reference = _ref(ctx, "reference")
    if ctx.belief("pure.los") is True and reference is not None:
        angle, target = env.laws.los(env.percept, reference)
    else:
        angle, target = _toward(ctx, env, _tf(ctx, env))
    return (yield from _send(ctx, env, angle, "collision.avoidance.near.terrain", target))


@actions.primitive("cruise.at.constant.depth", instructions=500)
def cruise_at_constant_depth(ctx):
    """Hold the present depth: a level pitch command (zero transversal speed for the carriage)."""
    env: PilotEnvironment = ctx.env
    level = env.laws.params.trim_pitch if env.laws.platform == "vehicle" else 0.0
    return (yield from _send(ctx, env, level, "cruise.at.constant.depth"))


@actions.primitive("emerge", instructions=500)
def emerge(ctx):
    """Climb away from the terrain at the steepest allowed angle, levelling off at the surface; with
    stale sonar data once per tick (no new sample comes to pace it)."""
    env: PilotEnvironment = ctx.env
    if ctx.belief("sonar") == "stale" and env.emerged_at != ctx.now:
        env.sent_sample = -1
    env.emerged_at = ctx.now
    return (yield from _send(ctx, env, _emerge_angle(ctx, env), "emerge"))


def _emerge_angle(ctx, env: PilotEnvironment) -> float:
    """The steepest allowed climb (θref; the carriage's path angle), eased to level over the last
    EMERGE_EASE_M above the safe line: the sea surface, or for the carriage WALL_STANDOFF_M short of
    the tank's far wall at z = 0. The depth is the newest ping's estimate, dead-reckoned since at
    the rate of the last emerge command (or the estimated depth rate)."""
    laws, data, now = env.laws, env.last_data, ctx.now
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
    rate = -laws.speed * math.sin(angle) if laws.platform == "vehicle" else laws.speed_for(angle)
    env.reckon = (now, depth, rate)
    return angle


@actions.primitive("hold.command", instructions=300)
def hold_command(ctx) -> bool:
    """At every tick (pilot.aop's check.sonar): note whether a command went out since the last tick
    (if none did, the next maneuver run repeats the held one), and log pilot.aop's belief about the
    sonar (`stale_log`: time, and why it is lost, or "fresh")."""
    env: PilotEnvironment = ctx.env
    env.heartbeat_due = env.commands == env.commands_at_tick
    env.commands_at_tick = env.commands
    stale = ctx.belief("sonar") == "stale"
    if stale != env.sonar_stale:
        env.sonar_stale = stale
        env.stale_log.append((ctx.now, _lost_why(ctx, env) if stale else "fresh"))
        if not stale:
            env.reckon = None
    return True


def _lost_why(ctx, env: PilotEnvironment) -> str:
    """The log's words for pilot.aop's B(sonar.lost, why)."""
    why, layout = ctx.belief("sonar.lost"), env.laws.layout
    if why == "beam.stuck" and env.last_data is not None:
        beam, _ = _frozen(env, env.last_data)
        return f"beam {layout.nominal_deg[beam]:g} stuck"
    if why == "beam.invalid" and env.last_data is not None:
        beam, _ = _invalid_for(env, env.last_data)
        return f"beam {layout.nominal_deg[beam]:g} invalid"
    if why == "down.beam.missing":
        return f"beam {layout.nominal_deg[layout.down]:g} missing echoes"
    return "no new ping" if why == "no.new.ping" else str(why)
