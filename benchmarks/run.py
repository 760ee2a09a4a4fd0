"""Run every benchmark, each with its anchor measured in the same run.

    python benchmarks/run.py [--quick] [--json] [--only PREFIX]

Each module benchmarks/bench_*.py exposes `benchmarks(quick: bool) -> list[dict]` returning rows
{name, value, unit, anchor, anchor_value, ratio}; ratio > 1 means ours is better. The anchors
(SimPy, PyCSP, python-agentspeak) come from the `bench` extra: `pip install -e '.[bench]'`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller workloads: the whole run under a minute")
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON array")
    parser.add_argument("--only", default="", help="run only the rows whose name starts with this")
    args = parser.parse_args(argv)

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
    return 0


if __name__ == "__main__":
    sys.exit(main())
