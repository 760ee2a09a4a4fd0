"""Tests 5-6 against tests 2-3 (§7: the cooperative runs "show a better performance concerning the
collision avoidance than the correspondent tests using the pure terrain following algorithm"):
the clearance split into what it is measured to — the bed (hills, valley, the hill's plate) and
the tank's far side (the solid ceiling at z = 0 that the summary's `min_clearance_m` includes).

    python scripts/tank_clearances.py [--seeds 0-19] [--jobs 2]

Prints one Markdown row per test: over the seeds, the mean of each run's minimum clearance to
the bed (whole run, and passing the hill's plate: from 2 m before its foot to 1 m past its top),
the mean of the minimum distance to the far side, the summary's `min_clearance_m`, and the number
of seeds where the cooperative test keeps more bed clearance than its tf1 counterpart.
docs/guidance.md quotes its output.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import sys

PAIRS = ((5, 2), (6, 3))
TESTS = (2, 3, 5, 6)


def measure(job: tuple[int, int]) -> tuple[int, int, float, float, float, float]:
    """(test, seed, bed clearance, plate clearance, far-side distance, summary clearance) of one run."""
    import numpy as np

    from aop.scenario import load
    from aop.scenario.runner import run_scenario

    test, seed = job
    result = run_scenario(load(f"tank-test{test}").with_overrides({"seed": seed}))
    terrain = result.built.world.terrain
    x, z = result.trajectory["x"], result.trajectory["z"]
    bed = terrain.with_ceiling(None).clearance(x, z)
    plate = terrain.obstacles[0]
    near = (x >= plate[:, 0].min() - 2.0) & (x <= plate[:, 0].max() + 1.0)
    far_side = z - float(terrain.ceiling)
    return (test, seed, float(bed.min()), float(bed[near].min()), float(far_side.min()),
            float(result.summary["min_clearance_m"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-19", help="A-B, inclusive")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    low, _, high = args.seeds.partition("-")
    seeds = range(int(low), int(high or low) + 1)
    jobs = [(test, seed) for test in TESTS for seed in seeds]
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(measure, jobs))
    by = {(t, s): r for t, s, *r in rows}
    n = len(seeds)
    print(f"| test | bed, whole run (m) | bed, at the plate (m) | far side (m) | min_clearance_m | seeds |")
    print("|---|---|---|---|---|---|")
    for test in TESTS:
        values = [by[(test, s)] for s in seeds]
        mean = [sum(v[k] for v in values) / n for k in range(4)]
        pair = dict(PAIRS).get(test)
        more = (f"bed: {sum(by[(test, s)][0] > by[(pair, s)][0] for s in seeds)}/{n}, plate: "
                f"{sum(by[(test, s)][1] > by[(pair, s)][1] for s in seeds)}/{n} above test {pair}"
                if pair else "")
        print(f"| {test} | {mean[0]:.2f} | {mean[1]:.2f} | {mean[2]:.2f} | {mean[3]:.2f} | {more} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
