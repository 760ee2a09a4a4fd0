"""Measure `aop verify` on the shipped examples and a token ring of 3-6 agents; print the Markdown
table of docs/verification.md (schedules explored with and without reduction, time, memory).

    .venv/bin/python scripts/make_verification_table.py [--max-runs N] [--quick]

Each search runs in its own process so that its peak memory (max RSS) is its own. A search
without reduction is cut at --max-runs (default 2000) runs; the table says so ("≥ N, cut").
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

EXAMPLES = [  # (label, system, horizon s or None for the duration, properties)
    ("shop", "examples/shop/shop.toml", None, None),
    ("shop, first 6 s", "examples/shop/shop.toml", 6.0, None),
    ("printer (interp)", "examples/interp/printer.toml", None, None),
    ("airline", "examples/airline/airline.toml", None, None),
    ("store, seeded bug", "examples/verify/store.toml", None, "examples/verify/store.props"),
    ("store, fixed", "examples/verify/store_fixed.toml", None, "examples/verify/store_fixed.props"),
]
RING_HORIZON_S = 4.0
MODES = [("none", False, False), ("POR", True, False), ("POR + hash", True, True)]


def ring_system(n: int, folder: Path) -> Path:
    """A token ring of n agents, one a transputer, linked in a ring: ring0 starts the token, each
    agent passes what it is given to the next one."""
    names = [f"ring{i}" for i in range(n)]
    parts = []
    for i, name in enumerate(names):
        others = ", ".join(x for x in names if x != name)
        nxt, prev = names[(i + 1) % n], names[(i - 1) % n]
        start = ("beliefs:\n    B(start)\n\n" if i == 0 else "")
        rules = [f"    COMMIT(INFORM({prev}, token), true, ({nxt}, INFORM({nxt}, token)))"]
        if i == 0:
            rules.append(f"    COMMIT(true, B(start) and not B(started), ({name}, kick))")
        macro = (f"\nmacro kick:\n    DO BELIEVE(started) THEN DO INFORM({nxt}, token)\n" if i == 0 else "")
        parts.append(f"extern agent {others}\n\nagent {name} period 1 s\n\n{start}rules:\n" + "\n".join(rules) + "\n" + macro)
    (folder / f"ring{n}.aop").write_text("\n\n".join(parts))
    processors = ", ".join(f"t{i} = {{}}" for i in range(n))
    links = ", ".join(f'["t{i}", "t{(i + 1) % n}"]' for i in range(n))
    agents = "\n".join(f'[agents.{name}]\ntransputer = "t{i}"\n' for i, name in enumerate(names))
    toml = (f'kind = "system"\nname = "ring{n}"\nduration = "{RING_HORIZON_S} s"\nprograms = ["ring{n}.aop"]\n\n'
            f"{agents}\n[network]\nprocessors = {{ {processors} }}\nlinks = [{links}]\n")
    path = folder / f"ring{n}.toml"
    path.write_text(toml)
    return path


def worker(system: str, until: float | None, props: str | None, por: bool, hashing: bool, max_runs: int) -> None:
    from aop.scenario.system_schema import load_system
    from aop.verify.explore import Explorer
    from aop.verify.properties import load_properties

    scenario = load_system(system)
    report = Explorer(scenario, load_properties(props) if props else [], until=until, max_runs=max_runs,
                      por=por, hashing=hashing).explore()
    print(json.dumps(report.summary()))


def measure(system: str, until: float | None, props: str | None, por: bool, hashing: bool, max_runs: int) -> dict:
    args = [sys.executable, __file__, "--worker", system, str(until), str(props), str(por), str(hashing), str(max_runs)]
    out = subprocess.run(args, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-runs", type=int, default=2000)
    parser.add_argument("--quick", action="store_true", help="rings of 3 and 4 only")
    parser.add_argument("--worker", nargs=6, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        system, until, props, por, hashing, max_runs = args.worker
        worker(system, None if until == "None" else float(until), None if props == "None" else props,
               por == "True", hashing == "True", int(max_runs))
        return 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        systems = list(EXAMPLES) + [(f"token ring, {n} agents", str(ring_system(n, Path(tmp))), None, None)
                                    for n in ((3, 4) if args.quick else (3, 4, 5, 6))]
        for label, system, until, props in systems:
            cells = []
            for mode, por, hashing in MODES:
                r = measure(system, until, props, por, hashing, args.max_runs)
                runs = f"{r['runs']}" if r["complete"] or r["violation"] else f"≥ {r['runs']}, cut"
                verdict = ("violated" if r["violation"] else "verified" if r["complete"] else "-")
                cells.append((mode, runs, r, verdict))
            horizon = cells[0][2]["horizon_s"]
            best = cells[-1][2]
            rows.append(f"| {label} | {horizon:g} | " + " | ".join(c[1] for c in cells)
                        + f" | {best['states_hashed']} | {cells[-1][3]} | "
                        + " | ".join(f"{c[2]['wall_s']:.2f}" for c in cells)
                        + f" | {max(c[2]['peak_rss_mb'] for c in cells):.0f} |")
    print("| system | horizon (s) | runs, no reduction | runs, POR | runs, POR + hash | states hashed | verdict "
          "| time none (s) | time POR (s) | time POR + hash (s) | peak RSS (MB) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"\nSearches without reduction are cut at {args.max_runs} runs. Verdict: of the search with both "
          "reductions (deadlock, runaway and the properties file where one is given).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
