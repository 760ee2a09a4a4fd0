"""Sweep throughput: runs per wall second of an 8-run sweep on the local executor.

Ours: `aop.sweep.run(plan, executor="local")` — a forkserver process pool over the machine's cores,
whose server imports the package and builds the language's parser once (aop.sweep.warm), each run
validated and built in its worker; pool start-up is included. Anchor: what a shell loop would do —
one `python -m aop run` subprocess per run, one after the other, each paying the interpreter's
start-up and the package's imports. Both make the same 8 runs: tank-test4 with seeds 0-7 for a
short simulated time (seeds only, so that the anchor's `--seed` and `--duration` name exactly the
same runs).
"""

from __future__ import annotations

import subprocess
import sys
import time

from common import best_time, row

from aop.sweep import plan, run

SEEDS = range(8)


def benchmarks(quick: bool) -> list[dict]:
    """Row `sweep.throughput` (runs / s) with sequential `aop run` subprocesses as anchor."""
    seconds = 20.0 if quick else 60.0
    specs = plan("tank-test4", seeds=SEEDS, settings={"duration_s": [seconds]})
    outcome = {}

    def ours() -> None:
        rows = run(specs, executor="local")
        outcome["failed"] = sum(r["status"] != "ok" for r in rows)

    def anchor() -> None:
        for spec in specs:
            subprocess.run([sys.executable, "-m", "aop", "run", "tank-test4", "--no-progress",
                            "--seed", str(spec.seed), "--duration", str(seconds)],
                           check=True, capture_output=True)

    repeat = 1 if quick else 2
    wall = best_time(ours, repeat, clock=time.perf_counter)     # its runs are other processes
    if outcome["failed"]:
        raise RuntimeError(f"{outcome['failed']} runs of the benchmark sweep failed")
    wall_anchor = best_time(anchor, repeat, clock=time.perf_counter)
    return [row("sweep.throughput", len(specs) / wall, "runs/s",
                anchor="sequential `aop run` subprocesses", anchor_value=len(specs) / wall_anchor)]
