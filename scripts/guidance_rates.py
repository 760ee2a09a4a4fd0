"""Issue 17's vehicle rates of a cooperative sweep, against the committed pursuit runs.

    aop sweep sim-steep-cooperative --seeds 0-19 --terrain 'corpus:vehicle/*-1' --duration course \
        --workers 1 --out coop.csv
    python scripts/guidance_rates.py coop.csv [--pursuit docs/data/experiments.csv] [--seeds 0-4]

Each row of the sweep is one cooperative run; its pursuit pair is the row of `sim-steep-pursuit`
with the same terrain and seed in the pursuit CSV (docs/data/experiments.csv by default: the
pursuit law is not the cooperative pilot's business, so its runs need not be flown again). A pair
without a pursuit row counts in the per-run rates only. Prints, per profile and in total: runs
without collision, altitude p50 within ±25 % of z0, p95 below 2·z0, and over the pairs (smooth
profiles excluded, as docs/experiments.md's steep claims do) larger minimum clearance, fewer pitch
reversals and lower mean altitude ("dives deeper") than pursuit; the median p50 and the share of
time in q3.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("runs", "no collision", "p50 ±25 %", "p95 < 2 z0", "pairs", "clearance >", "reversals <",
           "deeper", "p50 median m", "q3 share")


def _key(row: dict) -> tuple[str, int]:
    return (row["terrain"] or "bundled", int(row["seed"]))


def _number(row: dict, column: str) -> float:
    value = row.get(column) or ""
    return float(value) if value != "" else float("nan")


def rates(cooperative: list[dict], pursuit: dict[tuple[str, int], dict], z0: float
          ) -> dict[str, tuple[Counter, list[float]]]:
    """Per profile: the counts of COLUMNS and the runs' altitude p50s."""
    out: dict[str, tuple[Counter, list[float]]] = defaultdict(lambda: (Counter(), []))
    for row in cooperative:
        terrain, seed = _key(row)
        name = terrain.split("/")[-1]
        counts, p50s = out[name]
        p50, p95 = _number(row, "altitude_p50_m"), _number(row, "altitude_p95_m")
        counts["runs"] += 1
        counts["no collision"] += row["collided"] != "true" and row["status"] == "ok"
        counts["p50 ±25 %"] += 0.75 * z0 <= p50 <= 1.25 * z0
        counts["p95 < 2 z0"] += p95 < 2 * z0
        counts["q3 share"] += _number(row, "state_time_s.q3") / max(_number(row, "sim_time_s"), 1e-9) \
            if row.get("state_time_s.q3") else 0.0
        p50s.append(p50)
        pair = pursuit.get((terrain, seed))
        if pair is None or name.startswith("smooth"):
            continue
        counts["pairs"] += 1
        counts["clearance >"] += _number(row, "min_clearance_m") > _number(pair, "min_clearance_m")
        counts["reversals <"] += int(row["pitch_reversals"]) < int(pair["pitch_reversals"])
        counts["deeper"] += _number(row, "mean_altitude_m") < _number(pair, "mean_altitude_m")
    return out


def table(per_profile: dict[str, tuple[Counter, list[float]]]) -> str:
    """A markdown table: one row per profile and the total."""
    lines = ["| profile | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    total, all_p50 = Counter(), []
    for name in sorted(per_profile):
        counts, p50s = per_profile[name]
        total.update(counts)
        all_p50 += p50s
        lines.append(_row(name, counts, p50s))
    lines.append(_row("**total**", total, all_p50))
    return "\n".join(lines)


def _row(name: str, counts: Counter, p50s: list[float]) -> str:
    n = counts["runs"]
    cells = [str(counts[c]) for c in COLUMNS[:8]]
    cells.append(f"{statistics.median(p50s):.1f}" if p50s else "–")
    cells.append(f"{counts['q3 share'] / n:.2f}" if n else "–")
    return f"| {name} | " + " | ".join(cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", nargs="+", type=Path, help="cooperative sweep CSVs")
    parser.add_argument("--pursuit", type=Path, default=ROOT / "docs" / "data" / "experiments.csv")
    parser.add_argument("--seeds", default=None, help="A-B: only these seeds")
    parser.add_argument("--z0", type=float, default=10.0, help="the reference altitude (m)")
    parser.add_argument("--scenario", default="sim-steep-cooperative",
                        help="the cooperative rows' scenario (the sweeps may hold others)")
    args = parser.parse_args(argv)
    try:
        cooperative = [row for path in args.sweeps for row in csv.DictReader(path.open(encoding="utf-8"))
                       if row["scenario"] == args.scenario]
        pursuit = {_key(r): r for r in csv.DictReader(args.pursuit.open(encoding="utf-8"))
                   if r["scenario"] == "sim-steep-pursuit"}
    except OSError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.seeds:
        try:
            low, _, high = args.seeds.partition("-")
            keep = range(int(low), int(high or low) + 1)
        except ValueError:
            print(f"error: --seeds {args.seeds!r}: expected A-B", file=sys.stderr)
            return 2
        cooperative = [r for r in cooperative if int(r["seed"]) in keep]
    print(table(rates(cooperative, pursuit, args.z0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
