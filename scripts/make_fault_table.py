"""Make the fault table of docs/faults.md: each fault the vehicle must survive × each bundled scenario.

    python scripts/make_fault_table.py            # run everything, rewrite the table in docs/faults.md
    python scripts/make_fault_table.py --check    # run everything, exit 1 if the committed table differs
    python scripts/make_fault_table.py --jobs 1   # worker processes (default: the machine's cores)

Every cell is a fresh full-length run of a bundled scenario (its own duration and seed) through the
library (`run_scenario`) with the fault injected: the same seed gives the same run, so the table is
the same on every machine and with any number of workers. It lies between the two marker lines in
docs/faults.md; nothing else there is touched. It takes about two and a half minutes on two
idle cores (some 4 CPU-minutes: 163 runs).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "faults.md"
BEGIN = "<!-- fault-table: begin (scripts/make_fault_table.py writes this part) -->"
END = "<!-- fault-table: end -->"

# (column label, fault specs): issue 18's findings 8 and 9, and the fault-free run for reference.
FAULTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("none", ()),
    ("late first ping", ("delay:plant->sonar:0.01",)),
    ("pings lost", ("drop:plant->sonar:0.5",)),
    ("pilot killed", ("kill:pilot@30",)),
    ("sonar op. killed", ("kill:sonar@30",)),
    ("sonar→pilot lost", ("drop:sonar->pilot:1",)),
    ("beam 0 stuck", ("sonar:0:stuck@30",)),
    ("beam 0 dropout", ("sonar:0:dropout:1",)),
    ("beam 90 stuck", ("sonar:90:stuck@30",)),
    ("beam 90 dropout", ("sonar:90:dropout:1",)),
    ("combined", ("kill:mapper@10", "delay:sonar->pilot:1", "sonar:0:dropout:0.5")),
)

# The same faults with the safety layer turned off (no watchdog, a pilot that never finds its data
# stale) on the two scenarios where issue 18 found the collisions: what the layer changes.
UNGUARDED_SCENARIOS = ("sim-steep-cooperative", "tank-test4")
UNGUARDED = {"plant.watchdog_s": 0.0, "agents.pilot.stale_s": 0.0}

SCENARIOS = ("sim-smooth-pursuit", "sim-smooth-cooperative", "sim-steep-tf1", "sim-steep-pursuit",
             "sim-steep-cooperative", "tank-test1", "tank-test2", "tank-test3", "tank-test4",
             "tank-test5", "tank-test6", "tank-test7", "tank-test8")


@dataclass(frozen=True)
class Cell:
    """One run's outcome: collided (and when), the minimum clearance (m), and which safety layer acted:
    the plant's watchdog fired (W) and/or the pilot believed its sonar data stale (E, it emerged)."""

    collided: bool
    collision_time_s: float | None
    min_clearance_m: float
    watchdog: bool
    emerged: bool

    def render(self) -> str:
        marks = ("W" if self.watchdog else "") + ("E" if self.emerged else "")
        text = (f"**collided {self.collision_time_s:.1f} s**" if self.collided
                else f"{self.min_clearance_m:.2f}")
        return f"{text} {marks}".strip()


def measure(scenario: str, faults: tuple[str, ...], guarded: bool = True) -> Cell:
    """Run `scenario` full length with `faults` (with the safety layer, or without it) and return its Cell."""
    from aop.scenario import load
    from aop.scenario.runner import run_scenario

    loaded = load(scenario) if guarded else load(scenario).with_overrides(UNGUARDED)
    result = run_scenario(loaded, faults=[f for f in faults if applies(f, loaded)])
    summary, built = result.summary, result.built
    watchdog = built.world.watchdog
    pilot = built.pilot
    return Cell(bool(summary["collided"]), summary["collision_time_s"], float(summary["min_clearance_m"]),
                watchdog is not None and watchdog.fired is not None,
                pilot is not None and any(reason != "fresh" for _, reason in pilot.stale_log))


def applies(spec: str, scenario) -> bool:
    """Whether `spec` names only agents the scenario has (tf1 and pursuit runs have no mapper to kill)."""
    from aop.scenario.faults import parse_fault

    fault = parse_fault(spec)
    return all(name is None or name == "plant" or name in scenario.agents
               for name in (fault.agent, fault.sender, fault.receiver))


def _measure(job: tuple[str, int, bool]) -> tuple[tuple[str, int, bool], Cell]:
    scenario, column, guarded = job
    return job, measure(scenario, FAULTS[column][1], guarded)


def measure_all(jobs: int | None = None) -> dict[tuple[str, int, bool], Cell]:
    """Every (scenario, fault column, guarded) cell, run in `jobs` worker processes."""
    work = [(s, c, True) for s in SCENARIOS for c in range(len(FAULTS))]
    work += [(s, c, False) for s in UNGUARDED_SCENARIOS for c in range(1, len(FAULTS))]
    if jobs == 1:
        return dict(_measure(job) for job in work)
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        return dict(pool.map(_measure, work))


def render(cells: dict[tuple[str, int, bool], Cell]) -> str:
    """The markdown tables (between the markers): with the safety layer, its tally, without it."""
    header = "| scenario | " + " | ".join(label for label, _ in FAULTS) + " |"
    lines = [header, "|---|" + "---|" * len(FAULTS)]
    for scenario in SCENARIOS:
        lines.append(f"| {scenario} | " + " | ".join(cells[(scenario, c, True)].render()
                                                   for c in range(len(FAULTS))) + " |")
    faulty = [cell for (s, c, guarded), cell in cells.items() if c > 0 and guarded]
    survived = sum(not cell.collided for cell in faulty)
    lines.append("")
    clean = sum(not cells[(s, 0, True)].collided for s in SCENARIOS)
    lines.append(f"{survived} of {len(faulty)} faulty runs survived without collision "
                 f"({clean} of {len(SCENARIOS)} fault-free).")
    lines.append("")
    lines.append("Without the safety layer (`plant.watchdog_s = 0`, `agents.pilot.stale_s = 0`):")
    lines.append("")
    lines.append("| scenario | " + " | ".join(label for label, _ in FAULTS[1:]) + " |")
    lines.append("|---|" + "---|" * (len(FAULTS) - 1))
    for scenario in UNGUARDED_SCENARIOS:
        lines.append(f"| {scenario} | " + " | ".join(cells[(scenario, c, False)].render()
                                                   for c in range(1, len(FAULTS))) + " |")
    return "\n".join(lines)


def splice(document: str, table: str) -> str:
    """`document` with the text between the markers replaced by `table`."""
    start, end = document.index(BEGIN) + len(BEGIN), document.index(END)
    return document[:start] + "\n" + table + "\n" + document[end:]


def committed_table(document: str | None = None) -> str:
    """The table now in docs/faults.md (between the markers)."""
    document = DOC.read_text(encoding="utf-8") if document is None else document
    return document[document.index(BEGIN) + len(BEGIN):document.index(END)].strip("\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/faults.md's table is stale")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    args = parser.parse_args(argv)
    table = render(measure_all(args.jobs or os.cpu_count()))
    document = DOC.read_text(encoding="utf-8")
    if args.check:
        if committed_table(document) != table:
            print("error: the fault table in docs/faults.md is stale; run scripts/make_fault_table.py",
                  file=sys.stderr)
            return 1
        return 0
    DOC.write_text(splice(document, table), encoding="utf-8")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
