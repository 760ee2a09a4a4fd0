"""How far the bundled vehicle runs come to the edges of the vehicle model's envelope, and what the
world's new keys read for them: the numbers of docs/plants_dynamics.md ("Envelope").

    python scripts/plant_envelope.py [--duration S|course]

For each bundled vehicle scenario (its own seed and terrain): the largest |pitch| and |angle of
attack| atan(w/U) over every plant step, and the summary's surfaced / max_pitch_deg /
course_fraction / altitude_p05_m. Deterministic: the same numbers on every machine.
"""

from __future__ import annotations

import argparse
import math

from aop.scenario import bundled_names, load
from aop.scenario.runner import run_scenario


def envelope_of(name: str, duration: float | str | None) -> dict:
    """Run `name` (with `duration` when given) and measure its attitude at every plant step."""
    scenario = load(name)
    if duration is not None:
        scenario = scenario.with_overrides({"duration_s": duration})
    from aop.scenario import build as build_module

    peaks = {"pitch": 0.0, "attack": 0.0}
    step = build_module.World._step

    def measured_step(world) -> None:   # observe the true state after each step, change nothing
        step(world)
        s = world.vehicle.state
        peaks["pitch"] = max(peaks["pitch"], abs(math.degrees(s.theta)))
        peaks["attack"] = max(peaks["attack"], abs(math.degrees(math.atan2(s.w, world.vehicle.params.surge_speed))))

    build_module.World._step = measured_step
    try:
        summary = run_scenario(scenario).summary
    finally:
        build_module.World._step = step
    return {"scenario": name, **peaks, **{k: summary[k] for k in
            ("sim_time_s", "collided", "surfaced", "max_pitch_deg", "altitude_p05_m", "course_fraction")}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", default=None, help="override duration_s (seconds or 'course')")
    args = parser.parse_args()
    duration = args.duration if args.duration in (None, "course") else float(args.duration)
    names = [n for n in bundled_names() if load(n).plant.kind == "vehicle"]
    print("| scenario | sim time (s) | max \\|pitch\\| (°) | max \\|attack\\| (°) | collided | surfaced "
          "| altitude p05 (m) | course fraction |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        r = envelope_of(name, duration)
        print(f"| {r['scenario']} | {r['sim_time_s']:.1f} | {r['pitch']:.1f} | {r['attack']:.1f} | "
              f"{r['collided']} | {r['surfaced']} | {r['altitude_p05_m']:.2f} | {r['course_fraction']:.2f} |")


if __name__ == "__main__":
    main()
