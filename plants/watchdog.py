"""The plant's command watchdog: the safety layer beside the actuators (docs/faults.md).

Real vehicles do not trust their guidance computer to stay alive: a timer on the actuator side is
reset by every command that arrives, and if none arrives for a set time the actuators take a safe
action on their own. Here the safe state is the sea surface (depth z = 0): a vehicle that has lost
its pilot climbs to it. The carriage test bed backs its sub-carriage away from the sea-bed wall
towards the tank's far side and stops `WALL_STANDOFF_M` short of it (there the ceiling is solid: the
tank's north side is a wall, not a surface to float at). `safe_z` is that line. Which command does
that depends on the plant:

- the vehicle: the pitch reference θref (what the pilot's commands set) becomes a climb of
  `climb_rad` above the trim pitch, eased linearly to the trim pitch over the last `ease_depth_m`
  below `safe_z`, so it levels off there instead of leaving the water; the eq. 19 autopilot
  then pitches up at its own bounded rate;
- the carriage: the transversal speed demand becomes `retreat_speed` towards `safe_z` (away
  from the bed), eased the same way. The main carriage's forward speed is a constant of the test bed (§6:
  "a non-zero fixed value for the forward velocity is set initially") that the guidance interface
  does not command, so the watchdog cannot stop it.

The watchdog fires once and latches: after it, the pilot's commands are refused for the rest of the
run (a guidance that went silent for `timeout_s` is not trusted again without an operator). It
looks at the plant's own time and depth only (no sonar, no navigation filter), so it works whatever
else has failed. Until it fires it changes nothing: no command, no trace event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

DEFAULT_TIMEOUT_S = 2.0
"""Seconds without a fresh command before the watchdog fires: five of the pilot's 0.4 s guidance
samples (§7), so one or two lost or late commands never fire it, while the vehicle flies only 2 m
(the carriage 0.4 m) blind — well inside the 25 m (tank: 3 m) collision limit distance of §4.3."""

DEFAULT_CLIMB_RAD = math.radians(30.0)
"""The vehicle's climb above trim: the guidance's own pitch limit (agents/guidance.py), the
steepest attitude the laws ever command, so the autopilot is asked for nothing new."""

WALL_STANDOFF_M = 1.0
"""How far short of a solid ceiling (the tank's far wall) the retreat stops: three hull radii (the
0.3 m of `plant.hull_radius_m`), room for the velocity loop's lag and the position noise."""

DEFAULT_EASE_DEPTH_M = 2.0
"""Over the last metres below the surface the climb eases linearly to level (a time constant of a
few seconds at the vehicle's 1 m/s), so the plant settles at the surface instead of overshooting."""


@dataclass(frozen=True)
class WatchdogEvent:
    """What the watchdog did: `effect` "fired", the plant time `t` (s), the seconds since the last
    fresh command `silent_s`, the safe command first applied, and the depth (m) at that time."""

    effect: str
    t: float
    silent_s: float
    command: float
    depth_m: float


class CommandWatchdog:
    """A latching command watchdog for a vehicle (`platform="vehicle"`) or the carriage.

    `feed(t)` is called for every command reaching the plant at plant time `t` and says whether the
    command may be applied (False once the watchdog has fired). `override(t, depth)` is called at
    every plant sample before the held command is used: None while commands are fresh, else the
    safe command for the plant at `depth` (m, positive down). `emit(kind, **fields)`, when given,
    traces the firing as kind "watchdog".
    """

    def __init__(self, platform: str, timeout_s: float = DEFAULT_TIMEOUT_S, *, trim_rad: float = 0.0,
                 climb_rad: float = DEFAULT_CLIMB_RAD, retreat_speed: float = 0.3,
                 ease_depth_m: float = DEFAULT_EASE_DEPTH_M, safe_z: float = 0.0,
                 emit: Callable[..., Any] | None = None) -> None:
        if platform not in ("vehicle", "carriage"):
            raise ValueError(f"platform must be 'vehicle' or 'carriage', not {platform!r}")
        for name, value in (("timeout_s", timeout_s), ("climb_rad", climb_rad),
                            ("retreat_speed", retreat_speed), ("ease_depth_m", ease_depth_m)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.platform = platform
        self.timeout_s = float(timeout_s)
        self.trim_rad = float(trim_rad)
        self.climb_rad = float(climb_rad)
        self.retreat_speed = float(retreat_speed)
        self.ease_depth_m = float(ease_depth_m)
        self.safe_z = float(safe_z)
        self.emit = emit
        self.last_command_t = 0.0       # the plant starts on its initial command, as if fed at t = 0
        self.fired: WatchdogEvent | None = None
        self.refused = 0                # commands refused after firing

    def feed(self, t: float) -> bool:
        """A fresh command at plant time `t`: reset the timer; False (refuse it) once fired."""
        if self.fired is not None:
            self.refused += 1
            return False
        self.last_command_t = t
        return True

    def override(self, t: float, depth: float) -> float | None:
        """The safe command at plant time `t` and `depth`, or None while commands are fresh."""
        if self.fired is None:
            silent = t - self.last_command_t
            if silent <= self.timeout_s + 1e-9:
                return None
            command = self.safe_command(depth)
            self.fired = WatchdogEvent("fired", t, silent, command, depth)
            if self.emit is not None:
                self.emit("watchdog", effect="fired", plant_t=round(t, 6), silent_s=round(silent, 6),
                          command=round(command, 6), depth_m=round(depth, 6), platform=self.platform)
            return command
        return self.safe_command(depth)

    def safe_command(self, depth: float) -> float:
        """θref (rad) for the vehicle, the transversal speed (m/s, negative = away from the bed) for
        the carriage: full climb more than `ease_depth_m` below `safe_z`, eased to level at it."""
        share = min(1.0, max(0.0, (depth - self.safe_z) / self.ease_depth_m))
        if self.platform == "vehicle":
            return self.trim_rad + self.climb_rad * share
        return 0.0 - self.retreat_speed * share        # +0.0 (not -0.0) once at safe_z
