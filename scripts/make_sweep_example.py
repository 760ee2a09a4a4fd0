"""Run the example sweep of docs/sweeps.md and write what it printed into the page.

    python scripts/make_sweep_example.py             # run the sweep, write docs/data/sweep-example.*, the page
    python scripts/make_sweep_example.py --render    # the page's block from the committed docs/data/ only

The example is the command the page shows (COMMAND below), run with `aop sweep` in a temporary folder
on `--workers` processes (default 2). Its rows go to docs/data/sweep-example.csv (the sweep's own CSV,
wall-clock columns included) and its wall time to docs/data/sweep-example.json; the block between
`<!-- generated:example -->` and `<!-- end:example -->` of docs/sweeps.md is the table `--table`
prints, rendered from those rows (`aop.sweep.summary_table`, `format_table`), so a test can check
the page against the committed rows.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "sweeps.md"
ROWS = ROOT / "docs" / "data" / "sweep-example.csv"
TIMING = ROOT / "docs" / "data" / "sweep-example.json"
COMMAND = ["sweep", "sim-steep-cooperative", "--seeds", "0-2", "--set", "guidance.z0_m=8,10",
           "--set", "guidance.lambda_m=15,20", "--out", "steep.csv", "--table", "--plot", "steep.png"]


def render(rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> str:
    """The page's block: the command, how long it took, and what it printed."""
    from aop import sweep

    failed = sum(r["status"] != "ok" for r in rows)
    sim = sum(r["sim_time_s"] or 0.0 for r in rows) / max(len(rows), 1)
    return "\n".join([
        "```", "aop sweep sim-steep-cooperative --seeds 0-2 --set guidance.z0_m=8,10 --set guidance.lambda_m=15,20 \\",
        "          --out steep.csv --table --plot steep.png", "```", "",
        f"On {timing['workers']} worker processes the {len(rows)} runs of {sim:.0f} simulated seconds took "
        f"{timing['wall_s']:.0f} s (`python scripts/make_sweep_example.py`, which also writes this block) and printed:",
        "", "```", f"{len(rows)} runs, {failed} failed: steep.csv, steep.png",
        sweep.format_table(sweep.summary_table(rows)), "```"])


def render_doc(text: str, rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> str:
    pattern = re.compile(r"(<!-- generated:example -->\n).*?(<!-- end:example -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"{DOC.name} has no <!-- generated:example --> ... <!-- end:example --> block")
    return pattern.sub(lambda m: m.group(1) + render(rows, timing) + "\n" + m.group(2), text)


def read() -> tuple[list[dict[str, Any]], dict[str, Any]]:
    from aop import sweep

    return sweep.read_results(ROWS), json.loads(TIMING.read_text(encoding="utf-8"))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--render", action="store_true", help="render the page from docs/data only")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if not args.render:
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "aop", *COMMAND, "--no-progress", "--workers", str(args.workers)],
                           cwd=folder, check=True, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - start
            ROWS.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(folder) / "steep.csv", ROWS)
        TIMING.write_text(json.dumps({"workers": args.workers, "wall_s": round(wall, 1)}, indent=2) + "\n",
                          encoding="utf-8")
    rows, timing = read()
    fresh = render_doc(DOC.read_text(encoding="utf-8"), rows, timing)
    tmp = DOC.with_name(f".{DOC.name}.tmp")
    tmp.write_text(fresh, encoding="utf-8")
    os.replace(tmp, DOC)
    return 0


if __name__ == "__main__":
    sys.exit(main())
