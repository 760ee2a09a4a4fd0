"""The sonar operator's primitive actions (agents/sonar.aop): turn the latest ping into `data`.

The echo-sounder driver on the plant's transputer INFORMs the operator of every ping (the belief
`ping`, a `SonarData` of the scenario wiring: ranges, echo flags, beam angles and the navigation
estimate). `read.echo.sounders` believes the newest one as `data`, which the commitment
`ping&inform` then INFORMs to the pilot and the mapper.

Echoes that are not the bed. The sounders hear whatever reflects: a pitched-up beam's upper ray
meets the sea surface, a beam across the tank meets its far side. `classify.echoes` (sense) sorts
each beam's echo by where it can have come from, from the vehicle's measured depth, the known
ceiling (`SonarEnvironment`: the sea surface or the tank's side, at its known depth) and the beam's
geometry (plants/sonar.py `ceiling_range`): an echo at or beyond the range where the beam's
steepest-climbing ray meets the ceiling may be the ceiling, and is classed `surface` or `side` (a
solid ceiling: the tank's far side); every other echo is `bed`. sonar.aop decides what to do with them: `reject.echoes(kind)` (act)
passes the data on with those echoes taken out — the beam reports no echo, its range the maximum
range as for any beam without echo, and its `max_range` the gate (the ceiling's range less the
margin), so that the mapper marks free only the water the beam did see.

Lost readings. A transducer whose built-in test flags its reading invalid (`SonarData.valid`, a
drop-out) saw nothing at all: `read.echo.sounders` (sense) counts such beams, and sonar.aop has
`withhold.invalid.beams` (act) pass the data on with each one's `max_range` 0, so the mapper marks no
water free for it, and with the flag kept, so the pilot can tell a lost reading from open water.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from aop.plants.sonar import ceiling_range
from aop.runtime.bindings import Actions

actions = Actions("sonar")

BED, SURFACE, SIDE = "bed", "surface", "side"


@dataclass
class SonarEnvironment:
    """What the operator knows of the world besides the ping: the ceiling (`ceiling_kind` "surface"
    for the sea surface, "solid" for a wall such as the tank's far side; `ceiling_depth` m, None for
    none), each beam's half width σφ (rad, the scenario's order) and the measurement uncertainties
    the gate allows for: `depth_std_m` of the depth sensor, `pitch_std_rad` of the pitch estimate,
    `range_std_m` of the sounders. Three standard deviations of each are given to the bed (a gated
    echo must be beyond the ceiling's range by all of them together) — see `gate_ranges`."""

    ceiling_kind: str = "surface"
    ceiling_depth: float | None = None
    half_widths: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    depth_std_m: float = 0.05
    pitch_std_rad: float = math.radians(0.2)
    range_std_m: float = 0.05
    _classified: object = None           # the ping last classified (one classification per ping)
    classes: tuple[str, ...] = ()        # its beams' classes
    gates: tuple[float, ...] = ()        # its beams' gate ranges (m; inf where no ray climbs)

    def gate_ranges(self, data: Any) -> np.ndarray:
        """Per beam: the range beyond which an echo may be the ceiling (inf where it cannot be).

        The ceiling's height over the sensor is taken 3σ of the depth sensor short, the beam 3σ of
        the pitch estimate wider, and the range 3σ of the sounder nearer: every error moves the gate
        toward the vehicle, so an echo from the ceiling is never taken for the bed."""
        beams = len(data.ranges)
        if self.ceiling_depth is None:
            return np.full(beams, np.inf)
        height = float(data.z) - float(self.ceiling_depth) - 3.0 * self.depth_std_m
        angles = np.radians(np.asarray(data.mount_deg, dtype=float)) + float(data.theta)
        widths = np.broadcast_to(np.asarray(self.half_widths, dtype=float), (beams,)) + 3.0 * self.pitch_std_rad
        return ceiling_range(height, angles, widths) - 3.0 * self.range_std_m


def believed_data(ctx) -> Any | None:
    """The sonar `data` an agent believes (the newest ping INFORMed to it), or None before the first
    ping. Before its first ping the operator's `INFORM(pilot, data)` carries the bare fact (an
    INFORM of a fact not believed sends the value true), so a reader of `data` must not take every
    believed value for a ping: a lost or late first ping (`drop:plant->sonar:P`,
    `delay:plant->sonar:S`) would otherwise hand it `True`."""
    data = ctx.belief("data")
    return data if hasattr(data, "ranges") else None


@actions.primitive("read.echo.sounders", instructions=400)
def read_echo_sounders(ctx) -> bool:
    """Believe `data` = the newest ping (nothing to do before the first one arrives, nor when the
    newest ping is already the one believed, gated or not), and `beams.invalid`, how many of its
    beams gave no valid reading."""
    ping = ctx.belief("ping")
    if ping is None:
        return False
    env = ctx.env
    if ping is getattr(env, "_classified", None):
        return True                       # `data` already holds this ping (perhaps gated)
    if ctx.belief("data") is not ping:
        ctx.believe("data", ping)
    invalid = float(sum(not ping.beam_valid(i) for i in range(len(ping.ranges))))
    if ctx.belief("beams.invalid", 0.0) != invalid:   # believed on a change only: the trace stays lean
        ctx.believe("beams.invalid", invalid)
    return True


@actions.primitive("withhold.invalid.beams", instructions=200)
def withhold_invalid_beams(ctx) -> bool:
    """Act: believe `data` with each invalid beam's `max_range` 0 (it saw no water); nothing to do
    when they already are (the same ping at the next tick)."""
    data = believed_data(ctx)
    if data is None:
        return False
    invalid = [i for i in range(len(data.ranges)) if not data.beam_valid(i) and data.max_range[i] != 0.0]
    if invalid:
        max_range = tuple(0.0 if i in invalid else float(r) for i, r in enumerate(data.max_range))
        ctx.believe("data", dataclasses.replace(data, max_range=max_range))
    return True


def classify(env: SonarEnvironment | None, data: Any) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """Each beam's class (`bed`, `surface`, `side`; `bed` also for a beam without echo: it passes
    nothing on that needs rejecting) and its gate range (m)."""
    beams = len(data.ranges)
    if env is None or env.ceiling_depth is None:
        return (BED,) * beams, (math.inf,) * beams
    gates = env.gate_ranges(data)
    kind = SIDE if env.ceiling_kind == "solid" else SURFACE
    classes = tuple(kind if echo and rng >= gate else BED
                    for rng, echo, gate in zip(data.ranges, data.echo, gates.tolist()))
    return classes, tuple(float(g) for g in gates)


@actions.primitive("classify.echoes", instructions=600)
def classify_echoes(ctx) -> bool:
    """Sense: believe `echoes.surface` and `echoes.side`, how many beams of the newest ping heard an
    echo that may be the sea surface or a solid side such as the tank's (the known ceiling), and `echo.classes` (the tuple
    of every beam's class, for the trace and for a reader)."""
    env = ctx.env
    ping = ctx.belief("ping")
    data = believed_data(ctx)
    if data is None or ping is None:
        return False
    if env is not None and ping is not env._classified:
        env._classified = ping
        env.classes, env.gates = classify(env, ping)
    classes = env.classes if env is not None else (BED,) * len(data.ranges)
    for fact, value in (("echo.classes", tuple(classes)),
                        ("echoes.surface", float(sum(c == SURFACE for c in classes))),
                        ("echoes.side", float(sum(c == SIDE for c in classes)))):
        if ctx.belief(fact) != value:     # believed on a change only: the trace stays lean
            ctx.believe(fact, value)
    return True


@actions.primitive("reject.echoes", instructions=300)
def reject_echoes(ctx, kind) -> bool:
    """Act: believe `data` = the ping with the echoes of class `kind` (surface or side) taken out:
    each such beam reports no echo (range = its maximum range, as any beam without echo) and its
    `max_range` becomes the gate, the range up to which it did see water."""
    env = ctx.env
    data = believed_data(ctx)
    kind = str(kind)
    if env is None or data is None or kind not in (SURFACE, SIDE) or kind not in env.classes:
        return False
    ranges, echo, max_range = list(data.ranges), list(data.echo), list(data.max_range)
    gated = list(data.gated) if data.gated else [math.nan] * len(ranges)
    for i, c in enumerate(env.classes):
        if c == kind and echo[i]:
            echo[i] = False
            gated[i] = float(ranges[i])      # the pilot still tells a stuck transducer by it
            ranges[i] = float(data.max_range[i])
            max_range[i] = float(max(0.0, min(env.gates[i], data.max_range[i])))
    ctx.believe("data", dataclasses.replace(data, ranges=tuple(ranges), echo=tuple(echo),
                                            max_range=tuple(max_range), gated=tuple(gated)))
    return True
