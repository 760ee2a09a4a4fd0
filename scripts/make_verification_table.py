"""Measure `aop verify` on the shipped examples, a token ring of 3-6 agents and the sonar-pilot-mapper
vehicle with message loss; print the Markdown table of docs/verification.md (schedules explored with
each reduction, time, memory).

    .venv/bin/python scripts/make_verification_table.py [--max-runs N] [--vehicle-max-runs N] [--quick]

Each search runs in its own process so that its peak memory (max RSS) is its own. A search is cut at
--max-runs (default 2000) runs, a vehicle's at --vehicle-max-runs (default 200: a vehicle run costs
about ten times an agent system's); the table says so ("≥ N, cut").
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
VEHICLE = [  # (label, bundled scenario, horizon s, properties, fault)
    ("sonar-pilot-mapper, sonar->mapper lossy", "sim-smooth-cooperative", 0.45, "examples/verify/auv.props",
     "drop:sonar->mapper:0.5"),
    ("sonar-pilot-mapper, sonar->pilot lossy", "sim-smooth-cooperative", 0.9, "examples/verify/auv.props",
     "drop:sonar->pilot:0.5"),
]
RING_HORIZON_S = 4.0
MODES = [  # (column, static footprint reduction, state hashing, dynamic reduction with sleep sets)
    ("none", False, False, False), ("POR", True, False, False), ("POR + hash", True, True, False),
    ("DPOR", False, False, True), ("DPOR + hash", False, True, True)]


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


def worker(system: str, until: float | None, props: str | None, por: bool, hashing: bool, dpor: bool,
           fault: str | None, max_runs: int) -> None:
    from aop.scenario import load
    from aop.scenario.system_schema import is_system_scenario, load_system
    from aop.verify.explore import Explorer
    from aop.verify.properties import load_properties

    scenario = load_system(system) if Path(system).is_file() and is_system_scenario(system) else load(system)
    report = Explorer(scenario, load_properties(props) if props else [], until=until, max_runs=max_runs,
                      por=por, hashing=hashing, dpor=dpor, faults=(fault,) if fault else ()).explore()
    print(json.dumps(report.summary()))


def measure(system: str, until: float | None, props: str | None, por: bool, hashing: bool, dpor: bool,
            fault: str | None, max_runs: int) -> dict:
    args = [sys.executable, __file__, "--worker", system, str(until), str(props), str(por), str(hashing), str(dpor),
            str(fault), str(max_runs)]
    out = subprocess.run(args, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--max-runs", type=int, default=2000)
    parser.add_argument("--vehicle-max-runs", type=int, default=200)
    parser.add_argument("--quick", action="store_true", help="rings of 3 and 4 only, no vehicle")
    parser.add_argument("--worker", nargs=8, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        system, until, props, por, hashing, dpor, fault, max_runs = args.worker
        worker(system, None if until == "None" else float(until), None if props == "None" else props,
               por == "True", hashing == "True", dpor == "True", None if fault == "None" else fault, int(max_runs))
        return 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        systems = [(*e, None, args.max_runs) for e in EXAMPLES]
        systems += [(f"token ring, {n} agents", str(ring_system(n, Path(tmp))), None, None, None, args.max_runs)
                    for n in ((3, 4) if args.quick else (3, 4, 5, 6))]
        if not args.quick:
            systems += [(*v, args.vehicle_max_runs) for v in VEHICLE]
        for label, system, until, props, fault, max_runs in systems:
            cells = []
            for mode, por, hashing, dpor in MODES:
                r = measure(system, until, props, por, hashing, dpor, fault, max_runs)
                runs = f"{r['runs']}" if r["complete"] else f"≥ {r['runs']}, cut"
                verdict = ("violated" if r["violation"] else "verified" if r["complete"] else "-")
                cells.append((mode, runs, r, verdict))
            horizon = cells[0][2]["horizon_s"]
            verdicts = {c[3] for c in cells if c[3] != "-"}
            verdict = "/".join(sorted(verdicts)) if verdicts else "-"
            rows.append(f"| {label} | {horizon:g} | " + " | ".join(c[1] for c in cells)
                        + f" | {verdict} | "
                        + " | ".join(f"{c[2]['wall_s']:.2f}" for c in cells)
                        + f" | {max(c[2]['peak_rss_mb'] for c in cells):.0f} |")
    names = [m[0] for m in MODES]
    print("| system | horizon (s) | " + " | ".join(f"runs, {n}" for n in names) + " | verdict | "
          + " | ".join(f"time {n} (s)" for n in names) + " | peak RSS (MB) |")
    print("|" + "---|" * (4 + 2 * len(names)))
    print("\n".join(rows))
    print(f"\nSearches are cut at {args.max_runs} runs (the vehicle's at {args.vehicle_max_runs}). A search that "
          "finds a violation still explores the rest, for the shortest counterexample. Verdict: of the "
          "searches that finished or found a violation (deadlock, runaway and the properties file where "
          "one is given).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
