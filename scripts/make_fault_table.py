"""Make the fault table of docs/faults.md: each fault the vehicle must survive × each bundled scenario.

    python scripts/make_fault_table.py            # run everything, rewrite the table in docs/faults.md
    python scripts/make_fault_table.py --check    # run everything, exit 1 if the committed table differs
    python scripts/make_fault_table.py --jobs 1   # worker processes (default: the machine's cores)
    python scripts/make_fault_table.py --corpus-only   # rerun the corpus rows, keep the bundled tables

Every cell is a fresh full-length run of a bundled scenario (its own duration and seed) through the
library (`run_scenario`) with the fault injected: the same seed gives the same run, so the table is
the same on every machine and with any number of workers. It lies between the two marker lines in
docs/faults.md; nothing else there is touched.

A third table runs the same faults on a declared subset of the terrain corpus (CORPUS_ROWS): the
cooperative vehicle and tank test 4 (issue 18's two scenarios) over profiles nobody tuned on, at the scenario's own seed, each course flown to its end (`duration_s = "course"`). The
cost of the last regeneration is written under the tables (`cost_note`).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "faults.md"
BEGIN = "<!-- fault-table: begin (scripts/make_fault_table.py writes this part) -->"
END = "<!-- fault-table: end -->"

# (column label, fault specs): issue 18's findings 8 and 9, and the fault-free run for reference. A
# dropout loses the beam's readings flagged invalid (the transducer's built-in test); a miss loses
# its echoes with the readings still valid, which reads like open water (docs/faults.md).
FAULTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("none", ()),
    ("late first ping", ("delay:plant->sonar:0.01",)),
    ("pings lost", ("drop:plant->sonar:0.5",)),
    ("pilot killed", ("kill:pilot@30",)),
    ("sonar op. killed", ("kill:sonar@30",)),
    ("sonar→pilot lost", ("drop:sonar->pilot:1",)),
    ("beam 0 stuck", ("sonar:0:stuck@30",)),
    ("beam 0 dropout", ("sonar:0:dropout:1",)),
    ("beam 0 miss", ("sonar:0:miss:1",)),
    ("beam 90 stuck", ("sonar:90:stuck@30",)),
    ("beam 90 dropout", ("sonar:90:dropout:1",)),
    ("beam 90 miss", ("sonar:90:miss:1",)),
    ("combined", ("kill:mapper@10", "delay:sonar->pilot:1", "sonar:0:dropout:0.5")),
)

# The same faults with the safety layer turned off (no watchdog, a pilot that never finds its data
# stale) on the two scenarios where issue 18 found the collisions: what the layer changes.
UNGUARDED_SCENARIOS = ("sim-steep-cooperative", "tank-test4")
UNGUARDED = {"plant.watchdog_s": 0.0, "agents.pilot.stale_s": 0.0}

# (scenario, corpus profile): the corpus rows. Issue 18's two scenarios: the cooperative vehicle over
# the 500 m profile of each vehicle kind with abrupt changes (steep, escarpment, canyon: issue 18's
# collisions were on the steep bed, and these are the kinds that bed stands for), tank test 4 over
# the 30 m course of every tank kind. Kinds chosen by their shape, not by their outcome; the other
# vehicle kinds would add some 2.5 CPU-minutes.
CORPUS_VEHICLE_KINDS = ("steep", "escarpment", "canyon")
CORPUS_ROWS: tuple[tuple[str, str], ...] = tuple(
    [("sim-steep-cooperative", f"vehicle/{kind}-1") for kind in CORPUS_VEHICLE_KINDS]
    + [("tank-test4", f"tank/{kind}-1") for kind in ("tank", "tank_hills", "tank_walls")])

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


def measure(scenario: str, faults: tuple[str, ...], guarded: bool = True, terrain: str | None = None) -> Cell:
    """Run `scenario` full length with `faults` (with the safety layer, or without it) and return its
    Cell; with `terrain` (a corpus profile, `vehicle/steep-1`) over that profile to its end."""
    from aop.scenario import corpus, load
    from aop.scenario.runner import run_scenario

    loaded = load(scenario) if guarded else load(scenario).with_overrides(UNGUARDED)
    if terrain is not None:
        loaded = loaded.with_overrides({"terrain.csv": str(corpus.path(terrain)), "duration_s": "course"})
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


CORPUS_TITLE = "On the terrain corpus (the scenario over the profile, seed 1, the whole course):"
Job = tuple   # (scenario, fault column, guarded) or (scenario, fault column, guarded, corpus profile)


def _measure(job: Job) -> tuple[Job, Cell, float]:
    start = time.process_time()
    scenario, column, guarded, *terrain = job
    cell = measure(scenario, FAULTS[column][1], guarded, terrain[0] if terrain else None)
    return job, cell, time.process_time() - start


def work_list() -> list[Job]:
    """Every cell of the three tables: the bundled scenarios, unguarded, the corpus rows."""
    work: list[Job] = [(s, c, True) for s in SCENARIOS for c in range(len(FAULTS))]
    work += [(s, c, False) for s in UNGUARDED_SCENARIOS for c in range(1, len(FAULTS))]
    work += [(s, c, True, t) for s, t in CORPUS_ROWS for c in range(len(FAULTS))]
    return work


def measure_all(jobs: int | None = None, corpus_only: bool = False) -> tuple[dict[Job, Cell], dict[str, float]]:
    """Every cell (or the corpus rows' only), run in `jobs` worker processes, and the CPU-seconds
    of the runs: bundled, corpus."""
    work = [job for job in work_list() if len(job) == 4 or not corpus_only]
    if jobs == 1:
        done = [_measure(job) for job in work]
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
            done = list(pool.map(_measure, work))
    cpu = {"bundled": sum(s for job, _, s in done if len(job) == 3),
           "corpus": sum(s for job, _, s in done if len(job) == 4)}
    return {job: cell for job, cell, _ in done}, cpu


def render(cells: dict[Job, Cell]) -> str:
    """The markdown tables (between the markers): with the safety layer, its tally, without it, and
    the corpus rows with their tally."""
    return render_bundled(cells) + "\n\n" + render_corpus(cells)


def render_bundled(cells: dict[Job, Cell]) -> str:
    """The bundled scenarios' tables: with the safety layer, its tally, without it."""
    header = "| scenario | " + " | ".join(label for label, _ in FAULTS) + " |"
    lines = [header, "|---|" + "---|" * len(FAULTS)]
    for scenario in SCENARIOS:
        lines.append(f"| {scenario} | " + " | ".join(cells[(scenario, c, True)].render()
                                                   for c in range(len(FAULTS))) + " |")
    faulty = [cell for (s, c, guarded, *t), cell in cells.items() if c > 0 and guarded and not t]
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


def render_corpus(cells: dict[Job, Cell]) -> str:
    """The corpus rows' table and its tally."""
    lines = [CORPUS_TITLE, ""]
    lines.append("| scenario | profile | " + " | ".join(label for label, _ in FAULTS) + " |")
    lines.append("|---|---|" + "---|" * len(FAULTS))
    for scenario, terrain in CORPUS_ROWS:
        lines.append(f"| {scenario} | {terrain} | " + " | ".join(cells[(scenario, c, True, terrain)].render()
                                                                for c in range(len(FAULTS))) + " |")
    corpus_faulty = [cells[(s, c, True, t)] for s, t in CORPUS_ROWS for c in range(1, len(FAULTS))]
    corpus_clean = sum(not cells[(s, 0, True, t)].collided for s, t in CORPUS_ROWS)
    lines.append("")
    lines.append(f"{sum(not cell.collided for cell in corpus_faulty)} of {len(corpus_faulty)} faulty corpus runs "
                 f"survived without collision ({corpus_clean} of {len(CORPUS_ROWS)} fault-free).")
    return "\n".join(lines)


def cost_note(cpu: dict[str, float], wall_s: float, jobs: int, corpus_only: bool = False) -> str:
    """The last regeneration's cost, written under the tables."""
    workers = f"{jobs} worker process{'es' if jobs != 1 else ''}"
    corpus_runs = sum(len(job) == 4 for job in work_list())
    if corpus_only:
        return (f"The last regeneration (`--corpus-only`): the {corpus_runs} corpus runs, {cpu['corpus']:.0f} "
                f"CPU-seconds, {wall_s:.0f} s of wall time on {workers} — on 2 idle cores about "
                f"{cpu['corpus'] / 2 / 60:.1f} minutes; the bundled tables ({len(work_list()) - corpus_runs} runs) "
                "kept from the regeneration before.")
    return (f"The last regeneration: {len(work_list())} runs, {cpu['bundled']:.0f} CPU-seconds for the bundled "
            f"tables and {cpu['corpus']:.0f} for the corpus rows, {wall_s:.0f} s of wall time on {workers} "
            f"— on 2 idle cores about {(cpu['bundled'] + cpu['corpus']) / 2 / 60:.1f} minutes.")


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
    parser.add_argument("--corpus-only", action="store_true",
                        help="rerun the corpus rows only; keep the committed bundled tables (which --check verifies)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    args = parser.parse_args(argv)
    if args.check and args.corpus_only:
        parser.error("--check reruns every cell; it does not combine with --corpus-only")
    jobs = args.jobs or os.cpu_count() or 1
    start = time.perf_counter()
    cells, cpu = measure_all(jobs, corpus_only=args.corpus_only)
    document = DOC.read_text(encoding="utf-8")
    if args.corpus_only:
        kept = tables_of(committed_table(document)).split("\n\n" + CORPUS_TITLE)[0]
        table = kept + "\n\n" + render_corpus(cells)
        note = cost_note(cpu, time.perf_counter() - start, jobs, corpus_only=True)
    else:
        table = render(cells)
        note = cost_note(cpu, time.perf_counter() - start, jobs)
    if args.check:
        if tables_of(committed_table(document)) != table:
            print("error: the fault table in docs/faults.md is stale; run scripts/make_fault_table.py",
                  file=sys.stderr)
            return 1
        return 0
    DOC.write_text(splice(document, table + "\n\n" + note), encoding="utf-8")
    print(table)
    return 0


def tables_of(committed: str) -> str:
    """The committed text between the markers without its cost note (which no rerun reproduces)."""
    lines = committed.splitlines()
    while lines and (lines[-1].startswith("The last regeneration:") or not lines[-1].strip()):
        lines.pop()
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
