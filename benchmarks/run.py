"""Run every benchmark, each with its anchor measured in the same run.

    python benchmarks/run.py [--quick] [--json] [--only PREFIX] [--write DOC]

Each module benchmarks/bench_*.py exposes `benchmarks(quick: bool) -> list[dict]` returning rows
{name, value, unit, anchor, anchor_value, ratio}; ratio > 1 means ours is better. The anchors
(SimPy, PyCSP, python-agentspeak) come from the `bench` extra: `pip install -e '.[bench]'`.
`--write DOC` also puts the rows, with the bar each one is held to (BARS), in DOC's `benchmarks`
block (docs/performance.md).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

# The bar each row is held to (the speed issue's table): ("ratio" or "value", least value).
BARS = {"closed_loop.realtime_factor": ("ratio", 0.6),
        "interpreter.counting": ("ratio", 4.0),
        "interpreter.counting_10k": ("ratio", 4.0),
        "interpreter.token_ring": ("value", 50_000.0),
        "kernel.timers": ("ratio", 1.5)}


def markdown(rows: list[dict], quick: bool) -> str:
    """The rows as a Markdown table with each row's bar and whether this run meets it."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [f"benchmarks/run.py{' --quick' if quick else ''}: CPU time of the benchmark process "
             f"(sweep.throughput: wall time, its runs are subprocesses), best of the repeats, "
             f"each row beside its anchor in the same run; the machine's load average was {load:.1f} "
             f"when the table was written ({os.cpu_count()} cores): on a loaded machine the values "
             f"fall and the ratios scatter.", "",
             "| row | ours | unit | anchor | anchor value | ratio | bar | met |",
             "|---|---:|---|---|---:|---:|---|---|"]
    for r in rows:
        bar = BARS.get(r["name"])
        if bar is None:
            bar_text, met = "-", "-"
        else:
            what, least = bar
            got = r["ratio"] if what == "ratio" else r["value"]
            bar_text = f"{what} >= {least:g}"
            met = "-" if got is None else ("yes" if got >= least else "no")
        ratio = "-" if r.get("ratio") is None else f"{r['ratio']:.2f}"
        anchor_value = "-" if r.get("anchor_value") is None else f"{r['anchor_value']:.4g}"
        lines.append(f"| `{r['name']}` | {r['value']:.4g} | {r['unit']} | {r.get('anchor') or '-'} | "
                     f"{anchor_value} | {ratio} | {bar_text} | {met} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller workloads: the whole run under a minute")
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON array")
    parser.add_argument("--only", default="", help="run only the rows whose name starts with this")
    parser.add_argument("--write", metavar="DOC", help="also write the rows in DOC's benchmarks block")
    args = parser.parse_args(argv)
    if args.write and not Path(args.write).is_file():
        print(f"error: --write {args.write}: no such file", file=sys.stderr)
        return 2

    sys.path.insert(0, str(HERE))
    from common import format_header, format_row

    rows: list[dict] = []
    if not args.json:
        print(format_header(), flush=True)
    for path in sorted(HERE.glob("bench_*.py")):
        module = importlib.import_module(path.stem)
        for r in module.benchmarks(args.quick):
            if r["name"].startswith(args.only):
                rows.append(r)
                if not args.json:
                    print(format_row(r), flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))
    if args.write:
        from cost_model import write_block
        write_block(args.write, "benchmarks", markdown(rows, args.quick))
    return 0


if __name__ == "__main__":
    sys.exit(main())
