"""Scaling tables for docs/performance.md: the closed loop against simulated duration, the
interpreter against the number of agents, messages against the ring size.

    python benchmarks/scaling.py [--quick] [--markdown]

Each point runs in its own Python process, so its peak resident memory (ru_maxrss) is its own; times
are CPU seconds of that process (the other jobs of a loaded machine do not count), best of two
(one for the closed loop, whose points are long).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def point(kind: str, size: float) -> dict:
    """Measure one point in this process: CPU seconds of the work and peak RSS in MiB."""
    sys.path.insert(0, str(HERE))
    if kind == "closed_loop":
        from aop.scenario import load
        from aop.scenario.runner import run_scenario
        scenario = load("sim-steep-cooperative").with_overrides({"duration_s": float(size)})
        start = time.process_time()
        summary = run_scenario(scenario).summary
        work = {"sim_time_s": summary["sim_time_s"]}
    elif kind == "agents":
        import bench_interpreter
        start = time.process_time()
        counts = bench_interpreter.run_counting(int(size))
        assert counts == [5] * int(size)
        work = {"ticks": 6 * int(size)}    # ticks at t = 0 … 5 s
    elif kind == "ring":
        import bench_interpreter
        passes = 4000
        start = time.process_time()
        assert bench_interpreter.run_ring(int(size), passes) == passes
        work = {"messages": passes}
    else:
        raise ValueError(kind)
    seconds = time.process_time() - start
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"kind": kind, "size": size, "cpu_s": seconds, "peak_rss_mib": rss, **work}


def measure(kind: str, size: float, repeat: int = 2) -> dict:
    """Best of `repeat` fresh processes."""
    results = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, "--point", kind, str(size)], check=True,
                             capture_output=True, text=True).stdout
        results.append(json.loads(out))
    return min(results, key=lambda r: r["cpu_s"])


def tables(quick: bool) -> dict:
    durations = [300, 600, 1200] if quick else [300, 900, 1800, 3600]
    agents = [100, 1000, 3000] if quick else [100, 1000, 3000, 10000]
    rings = [50, 500, 2000]
    return {"closed_loop": [measure("closed_loop", d, repeat=1) for d in durations],
            "agents": [measure("agents", n) for n in agents],
            "ring": [measure("ring", n) for n in rings]}


def markdown(t: dict) -> str:
    lines = ["Closed loop (sim-steep-cooperative) against simulated duration:", "",
             "| simulated s | CPU s | CPU ms per simulated s | peak RSS MiB |", "|---:|---:|---:|---:|"]
    for r in t["closed_loop"]:
        lines.append(f"| {r['sim_time_s']:.0f} | {r['cpu_s']:.2f} | {1e3 * r['cpu_s'] / r['sim_time_s']:.1f} | "
                     f"{r['peak_rss_mib']:.0f} |")
    lines += ["", "Interpreter (the counting agents, 6 ticks each, build included) against the number of agents:",
              "", "| agents | CPU s | µs per agent tick | peak RSS MiB |", "|---:|---:|---:|---:|"]
    for r in t["agents"]:
        lines.append(f"| {r['size']:.0f} | {r['cpu_s']:.2f} | {1e6 * r['cpu_s'] / r['ticks']:.0f} | "
                     f"{r['peak_rss_mib']:.0f} |")
    lines += ["", "Token ring (4000 INFORMs passed on, 4 transputers, build included) against the ring size:",
              "", "| agents | CPU s | messages / CPU s | peak RSS MiB |", "|---:|---:|---:|---:|"]
    for r in t["ring"]:
        lines.append(f"| {r['size']:.0f} | {r['cpu_s']:.2f} | {r['messages'] / r['cpu_s']:.0f} | "
                     f"{r['peak_rss_mib']:.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer and smaller points")
    parser.add_argument("--markdown", action="store_true", help="print the docs/performance.md tables")
    parser.add_argument("--write", metavar="DOC", help="replace the scaling block of DOC with the tables")
    parser.add_argument("--point", nargs=2, metavar=("KIND", "SIZE"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.point:
        print(json.dumps(point(args.point[0], float(args.point[1]))))
        return 0
    t = tables(args.quick)
    if args.write:
        sys.path.insert(0, str(HERE))
        from cost_model import write_block
        write_block(args.write, "scaling", markdown(t))
    print(markdown(t) if args.markdown or args.write else json.dumps(t, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
