"""Measure what the echo gating and the grid's sensor model do, on the corpus and in the tank.

    python scripts/measure_echoes.py                       # every group, the scenarios' own mapper mode
    python scripts/measure_echoes.py --mode ideal          # the same with [mapper] mode = "ideal"
    python scripts/measure_echoes.py --groups tank7 --seeds 0-19 --workers 2 --csv rows.csv

Groups: `coop` / `pursuit` — sim-steep-cooperative / sim-steep-pursuit over the 18 vehicle
profiles `corpus:vehicle/*-[12]`, whole courses; `tank7` / `tank8` — tank tests 7 and 8 on the
bundled tank (and `tank4` … `tank6` likewise); `steep` — sim-steep-cooperative on its bundled
terrain (its own duration, the corpus seeds). Prints, per group, the runs, collisions, runs with
time at the surface (and the seconds), the altitude p50 / p95 against z0 (the share of runs with p50
within ±25 % of z0 and p95 below 2·z0), the minimum clearance and the pitch reversals, and for the
bundled tank the runs whose path enters the valley (scripts/make_experiments.py's
`valley_entry_depth`: deeper than floor − z0 over it); `tank6-corpus` / `tank7-corpus` — tests 6
and 7 over the 12 tank courses of the corpus, whole courses. `--terrain SPEC` flies every group
over other terrains instead (whole courses, the corpus seeds), `--mode` and `--set` change the
scenario of every run.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

PROFILES = "corpus:vehicle/*-[12]"
GROUPS = {
    "coop": ("sim-steep-cooperative", PROFILES),
    "pursuit": ("sim-steep-pursuit", PROFILES),
    "steep": ("sim-steep-cooperative", None),
    "tank4": ("tank-test4", None),
    "tank5": ("tank-test5", None),
    "tank6": ("tank-test6", None),
    "tank7": ("tank-test7", None),
    "tank8": ("tank-test8", None),
    "tank6-corpus": ("tank-test6", "corpus:tank"),
    "tank7-corpus": ("tank-test7", "corpus:tank"),
}


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def jobs(groups: list[str], seeds: list[int], tank_seeds: list[int], mode: str | None,
         settings: dict[str, str] | None = None, terrain: str | None = None) -> list[tuple]:
    from aop import sweep
    from aop.scenario import load

    out = []
    for group in groups:
        name, terrains = GROUPS[group]
        terrains = terrain or terrains
        scenario = load(name)
        overrides: dict[str, Any] = {}
        if terrains is not None:
            overrides["duration_s"] = "course"
        if mode is not None:
            overrides["mapper.mode"] = mode
        overrides.update(settings or {})
        if overrides:
            scenario = scenario.with_overrides(overrides)
        tank = name.startswith("tank-")
        plan = sweep.plan(scenario, seeds=tank_seeds if tank and terrains is None else seeds,
                          terrains=None if terrains is None else [terrains])
        out.extend((group, spec) for spec in plan)
    return out


def measure(job: tuple) -> dict[str, Any]:
    from make_experiments import valley_entry_depth

    from aop.scenario.runner import run_scenario

    group, spec = job
    scenario = spec.load()
    result = run_scenario(scenario)
    s = result.summary
    traj = result.trajectory
    valley = valley_entry_depth(result.built.world.terrain, traj["x"], traj["z"], scenario.guidance.z0_m)
    return {"group": group, "seed": spec.seed, "terrain": str(spec.terrain or ""), "z0": scenario.guidance.z0_m,
            "collided": bool(s["collided"]), "min_clearance_m": s["min_clearance_m"],
            "surface_time_s": float(s["surface_time_s"]), "mean_altitude_m": s["mean_altitude_m"],
            "p50": s["altitude_p50_m"], "p95": s["altitude_p95_m"],
            "reversals": s["pitch_reversals"],
            "enters_valley": None if valley is None else bool(valley[0] > valley[1])}


def _read(path: str) -> list[dict[str, Any]]:
    """The rows of a CSV this script wrote, typed again."""
    def value(key: str, text: str) -> Any:
        if key in ("group", "terrain"):
            return text
        if text in ("True", "False"):
            return text == "True"
        return None if text == "" else float(text)
    with open(path, newline="") as f:
        return [{k: value(k, v) for k, v in row.items()} for row in csv.DictReader(f)]


def report(rows: list[dict[str, Any]]) -> None:
    print("| group | runs | collided | surfaced (runs / s) | p50 median | p95 median | p50 within ±25 % z0 "
          "| p95 < 2 z0 | min clearance min / median | pitch reversals min–max | enters valley |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for group in GROUPS:
        g = [r for r in rows if r["group"] == group]
        if not g:
            continue
        n = len(g)
        surf = [r for r in g if r["surface_time_s"] > 0]
        within = sum(abs(r["p50"] - r["z0"]) <= 0.25 * r["z0"] for r in g)
        below = sum(r["p95"] < 2 * r["z0"] for r in g)
        valley = [r["enters_valley"] for r in g if r["enters_valley"] is not None]
        clear = [r["min_clearance_m"] for r in g]
        print(f"| {group} | {n} | {sum(r['collided'] for r in g)} | {len(surf)} / "
              f"{sum(r['surface_time_s'] for r in g):.1f} | {statistics.median(r['p50'] for r in g):.2f} | "
              f"{statistics.median(r['p95'] for r in g):.2f} | {within}/{n} | {below}/{n} | "
              f"{min(clear):.2f} / {statistics.median(clear):.2f} | "
              f"{min(r['reversals'] for r in g):.0f}–{max(r['reversals'] for r in g):.0f} | "
              f"{f'{sum(valley)}/{len(valley)}' if valley else '-'} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--groups", default=",".join(GROUPS), help="comma-separated: " + ", ".join(GROUPS))
    parser.add_argument("--seeds", default="0-2", help="seeds of the corpus groups (A-B)")
    parser.add_argument("--tank-seeds", default="0-19", help="seeds of the tank groups (A-B)")
    parser.add_argument("--mode", default=None, help="override [mapper] mode (ideal, logodds, evidence)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario key for every run (repeatable), e.g. agents.mapper.program=PATH")
    parser.add_argument("--terrain", default=None, metavar="SPEC",
                        help="fly every group over these terrains instead (e.g. 'corpus:tank/*-1'), whole courses")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--csv", default=None, help="also write the rows to this CSV")
    parser.add_argument("--report", default=None, metavar="CSV", help="only print the table of a CSV written before")
    args = parser.parse_args(argv)
    if args.report:
        report(_read(args.report))
        return 0
    groups = [g for g in args.groups.split(",") if g]
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        print(f"error: unknown group(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    from aop.sweep.plan import SweepError, parse_setting

    settings = {}
    for text in args.set:            # read as `aop run --set` reads them: one typed value each
        try:
            key, values = parse_setting(text)
        except SweepError as error:
            print("\n".join(error.problems), file=sys.stderr)
            return 2
        if len(values) != 1:
            print(f"error: --set {key}: one value, got {len(values)}", file=sys.stderr)
            return 2
        settings[key] = values[0]
    plan = jobs(groups, _seeds(args.seeds), _seeds(args.tank_seeds), args.mode, settings,
                args.terrain)
    rows = []
    out = open(args.csv, "w", newline="") if args.csv else None
    writer = None
    try:
        if args.workers > 1:
            pool = ProcessPoolExecutor(args.workers)
            results = pool.map(measure, plan)
        else:
            results = map(measure, plan)
        for row in results:            # each row written as it comes: a long sweep can be read early
            rows.append(row)
            if out is not None:
                if writer is None:
                    writer = csv.DictWriter(out, fieldnames=list(row))
                    writer.writeheader()
                writer.writerow(row)
                out.flush()
    finally:
        if out is not None:
            out.close()
    report(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
