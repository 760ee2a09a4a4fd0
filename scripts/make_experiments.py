"""Measure the paper's claims as rates over seeds and terrains, and generate docs/experiments.md's tables.

    python scripts/make_experiments.py                # run the sweeps, write docs/data/, render the doc
    python scripts/make_experiments.py --render       # render the doc from the committed docs/data/ only
    python scripts/make_experiments.py --check        # exit 1 if the doc's tables are stale w.r.t. the data
    python scripts/make_experiments.py --workers 4    # pool size (default: the machine's cores)

The sweeps (GROUPS below) are plans of the sweep library (`aop.sweep.plan`): the bundled scenarios
over noise seeds 0-19 on their own terrains, and tf1 / pursuit / cooperative and the eight tank tests
over profiles of the terrain corpus, whole courses (`duration_s = "course"`). Each run's row is the
sweep's row (`aop.sweep.results.ok_row`) plus three measures read from the run's true path that the
summary does not hold (`shallowest_m`, `deepest_m`, `plate_clearance_m`, `valley_depth_m`, below). The rows go to
docs/data/experiments.csv; the claims (CLAIMS) are predicates over the rows of one seed on one
terrain, and their rates are rendered between `<!-- generated:NAME -->` and `<!-- end:NAME -->` in
docs/experiments.md. Runs are deterministic per seed, so the CSV is the same on every machine; the
wall time of the last regeneration goes to docs/data/experiments-timing.json.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import io
import json
import math
import multiprocessing
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "experiments.csv"
TIMING = ROOT / "docs" / "data" / "experiments-timing.json"
DOC = ROOT / "docs" / "experiments.md"

SIM = ["sim-smooth-pursuit", "sim-smooth-cooperative", "sim-steep-tf1", "sim-steep-pursuit",
       "sim-steep-cooperative"]
LAWS = ["sim-steep-tf1", "sim-steep-pursuit", "sim-steep-cooperative"]
TANK = [f"tank-test{i}" for i in range(1, 9)]
SEEDS = tuple(range(20))
CORPUS_SEED = 1          # the bundled scenarios' own seed: a corpus run differs from it by the terrain only
VEHICLE_PROFILES = "corpus:vehicle/*-[12]"   # every vehicle kind at 500 m (seed 1) and 1000 m (seed 2)
TANK_PROFILES = "corpus:tank"                # every tank course, 30-60 m
Z0_SIM, Z0_TANK = 10.0, 3.0                  # the bundled scenarios' guidance.z0_m


@dataclass(frozen=True)
class Group:
    """One sweep: `scenarios` × `seeds` × `terrains` (None: each scenario's own terrain)."""

    name: str
    title: str
    scenarios: Sequence[str]
    seeds: Sequence[int]
    terrains: str | None = None
    duration: str | None = None          # "course": fly every terrain to its end


GROUPS = [
    Group("sim", "bundled terrains, seeds 0-19", SIM, SEEDS),
    Group("tank", "bundled tank, seeds 0-19", TANK, SEEDS),
    Group("corpus-vehicle", "corpus, vehicle profiles of 500 and 1000 m, whole courses, seed 1",
          LAWS, (CORPUS_SEED,), VEHICLE_PROFILES, "course"),
    Group("corpus-tank", "corpus, the 12 tank courses, whole courses, seed 1", TANK, (CORPUS_SEED,),
          TANK_PROFILES, "course"),
]
GROUP = {g.name: g for g in GROUPS}

# The CSV's columns: the run's identity, then the summary keys the claims read, then the path measures.
ID_COLUMNS = ["group", "scenario", "seed", "terrain", "status", "error"]
SUMMARY_COLUMNS = ["sim_time_s", "distance_m", "collided", "collision_time_s", "min_clearance_m",
                   "mean_altitude_m", "altitude_p05_m", "altitude_rms_error_m", "pitch_reversals",
                   "max_pitch_deg", "surfaced", "surface_time_s", "course_fraction",
                   "state_time_s.q0", "state_time_s.q1", "state_time_s.q2", "state_time_s.q3",
                   "trace_sha256"]
PATH_COLUMNS = ["shallowest_m", "deepest_m", "plate_clearance_m", "valley_depth_m", "valley_threshold_m"]
COLUMNS = ID_COLUMNS + SUMMARY_COLUMNS + PATH_COLUMNS
_BOOL = {"collided", "surfaced"}
_INT = {"seed", "pitch_reversals"}
_TEXT = {"group", "scenario", "terrain", "status", "error", "trace_sha256"}


# ------------------------------------------------------------------------------------ the runs

def plans(groups: Iterable[Group] = GROUPS) -> list[tuple[str, Any]]:
    """(group name, RunSpec) for every run, in the order of the CSV."""
    from aop import sweep
    from aop.scenario import load

    out = []
    for group in groups:
        for name in group.scenarios:
            scenario = load(name)
            if group.duration is not None:
                scenario = scenario.with_overrides({"duration_s": group.duration})
            terrains = None if group.terrains is None else [group.terrains]
            out.extend((group.name, spec) for spec in sweep.plan(scenario, seeds=group.seeds, terrains=terrains))
    return out


def closest_to_plate(terrain, x, z) -> float | None:
    """The minimum clearance (m) while passing the bundled tank's highest hill plate: from 2 m before
    the plate's foot to 1 m past its top (the plate is the tank generator's first obstacle). None
    for a terrain without obstacles (a CSV)."""
    import numpy as np

    if not terrain.obstacles:
        return None
    plate = terrain.obstacles[0]
    near = (x >= plate[:, 0].min() - 2.0) & (x <= plate[:, 0].max() + 1.0)
    return float(np.min(terrain.clearance(x[near], z[near]))) if near.any() else None


def valley_entry_depth(terrain, x, z, z0: float) -> tuple[float, float] | None:
    """(the deepest z over the bundled tank's valley, the threshold floor − z0), or None for a
    terrain without the tank generator's plate. The valley is the stretch between the low hill and
    the plate's foot where the bed lies more than 0.5 m below the floor; a run that goes deeper than
    floor − z0 there follows the bed down into it."""
    import numpy as np

    if not terrain.obstacles or len(x) == 0:
        return None
    bed = np.interp(x, terrain.profile_x, terrain.profile_depth)
    floor = float(terrain.profile_depth[0])
    plate_foot = float(terrain.profile_x[np.argmax(terrain.profile_depth)])
    dip = (bed > floor + 0.5) & (x > 0.3 * x.max()) & (x <= plate_foot + 1.0)
    if not dip.any():
        return None
    return float(z[dip].max()), floor - z0


def measure(job: tuple[str, Any]) -> dict[str, Any]:
    """Run one spec; its CSV row (the sweep row's columns of COLUMNS plus the path measures)."""
    return _timed(job)[0]


def _timed(job: tuple[str, Any]) -> tuple[dict[str, Any], float]:
    """`measure(job)` and the CPU seconds it took (for the timing note, not for the CSV)."""
    cpu = time.process_time()
    from aop.scenario.runner import run_scenario
    from aop.sweep.results import failed_row, ok_row
    from aop.sweep.worker import error_text

    group, spec = job
    try:
        scenario = spec.load()
        result = run_scenario(scenario)
    except KeyboardInterrupt:
        raise
    except Exception as error:   # a failed run is a row, as in a sweep
        row = failed_row(spec, error_text(error))
        extra: dict[str, Any] = {}
    else:
        row = ok_row(spec, result.summary)
        terrain, traj = result.built.world.terrain, result.trajectory
        x, z = traj["x"], traj["z"]
        valley = valley_entry_depth(terrain, x, z, scenario.guidance.z0_m)
        extra = {"shallowest_m": float(z.min()), "deepest_m": float(z.max()), "plate_clearance_m": closest_to_plate(terrain, x, z),
                 "valley_depth_m": None if valley is None else valley[0],
                 "valley_threshold_m": None if valley is None else valley[1]}
    row = {**row, "group": group, **extra}
    return {key: row.get(key) for key in COLUMNS}, time.process_time() - cpu


def run_all(jobs: Sequence[tuple[str, Any]], workers: int | None,
            progress: Callable[[int, int], None] | None = None) -> tuple[list[dict[str, Any]], list[float]]:
    """Every job's row, in order, on a pool of `workers` processes, and the CPU seconds each took.

    The workers are spawned (not forked: the parent may hold threads), warmed as the sweep's are
    (`aop.sweep.warm`), and find this script's module on the path the parent gives them, so it
    works when the module was loaded from its file (the tests) as well as run as a script. Spawned
    rather than taken from the shared fork server, which another sweep of the same process may have
    started with another path."""
    folder = str(Path(__file__).resolve().parent)
    if folder not in sys.path:
        sys.path.append(folder)
    context = multiprocessing.get_context("spawn")
    # Longest runs first (the whole courses), so the pool does not end on one long run.
    order = sorted(range(len(jobs)), key=lambda i: jobs[i][0].startswith("corpus"), reverse=True)
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    cpu = [0.0] * len(jobs)
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=context,
                             initializer=importlib.import_module, initargs=("aop.sweep.warm",)) as pool:
        for done, (i, (row, seconds)) in enumerate(zip(order, pool.map(_timed, [jobs[i] for i in order]))):
            rows[i], cpu[i] = row, seconds
            if progress is not None:
                progress(done + 1, len(jobs))
    return [row for row in rows if row is not None], cpu


# ------------------------------------------------------------------------------------ the CSV

def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _value(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in _TEXT:
        return text
    if column in _BOOL:
        return text == "true"
    if column in _INT:
        return int(text)
    return float(text)


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in COLUMNS])
    return out.getvalue()


def read_rows(path: Path = DATA) -> list[dict[str, Any]]:
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return [{c: _value(c, r[c]) for c in COLUMNS} for r in reader]


def normalise(row: Mapping[str, Any]) -> dict[str, Any]:
    """A fresh row as it reads back from the CSV (floats exact through repr; ints, bools kept)."""
    return {c: _value(c, _cell(row.get(c))) for c in COLUMNS}


# ------------------------------------------------------------------------------------ the claims

Unit = Mapping[str, Mapping[str, Any]]
"""The rows of one seed on one terrain, by scenario name."""


def units(rows: Iterable[Mapping[str, Any]], group: str) -> list[tuple[tuple[int, str | None], Unit]]:
    """The group's rows by (seed, terrain), each unit's rows by scenario; in the CSV's order."""
    out: dict[tuple[int, str | None], dict[str, Mapping[str, Any]]] = {}
    for row in rows:
        if row["group"] == group:
            out.setdefault((row["seed"], row["terrain"]), {})[row["scenario"]] = row
    return list(out.items())


def kind_of(terrain: str | None) -> str | None:
    """`corpus:vehicle/canyon-1` → `canyon`; None for a bundled terrain."""
    return None if terrain is None else terrain.split("/")[-1].rsplit("-", 1)[0]


def _ok(*rows: Mapping[str, Any]) -> bool:
    return all(r["status"] == "ok" for r in rows)


def _safe(r: Mapping[str, Any], floor: float) -> bool:
    return not r["collided"] and r["min_clearance_m"] >= floor


def _alike(coop: Mapping[str, Any], pursuit: Mapping[str, Any]) -> bool:
    return (_safe(coop, 0.9 * Z0_SIM) and _safe(pursuit, 0.9 * Z0_SIM)
            and abs(coop["mean_altitude_m"] - pursuit["mean_altitude_m"]) <= 0.10 * pursuit["mean_altitude_m"]
            and abs(coop["pitch_reversals"] - pursuit["pitch_reversals"]) <= 3)


def _enters(r: Mapping[str, Any]) -> bool | None:
    if r["valley_depth_m"] is None:
        return None
    return r["valley_depth_m"] > r["valley_threshold_m"]


Check = Callable[[Unit, str | None], list[bool | None]]
"""A claim over one unit: one outcome per comparison it makes (None: not applicable to this unit)."""


@dataclass(frozen=True)
class Claim:
    """A claim of the paper (or our observation), measured on the units of `groups`.

    `check` returns the outcomes of one unit; the claim's rate in a group is the fraction of true
    outcomes among the applicable ones. `expect` says what the tests hold it to: "holds" (every
    outcome true; the default), "bar" (at least `bars[group]` true outcomes over the full plan and
    `fast_bars[group]` over the default test run's subset, seeds 0-1: today's measurements, which
    must not get worse) or "xfail" (not reproduced; the tests state it as holding on every outcome
    and mark that a strict expected failure; `reason` says why).
    """

    key: str
    paper: str
    section: str
    criterion: str
    groups: Sequence[str]
    check: Check
    expect: Mapping[str, str] = field(default_factory=dict)    # group -> holds | bar | xfail
    bars: Mapping[str, int] = field(default_factory=dict)      # group -> fewest true outcomes allowed
    fast_bars: Mapping[str, int] = field(default_factory=dict)  # the same on seeds 0-1 (sim, tank)
    reason: str = ""


def _sim_roles(group: str, smooth: bool) -> tuple[str, str, str]:
    if group == "sim":
        return ("", "sim-smooth-pursuit", "sim-smooth-cooperative") if smooth else tuple(LAWS)
    return tuple(LAWS)


def _steep_only(group: str, terrain: str | None) -> bool:
    return group == "sim" or kind_of(terrain) != "smooth"


def smooth_like_pursuit(u: Unit, terrain: str | None, group: str = "sim") -> list[bool | None]:
    _, pursuit, coop = _sim_roles(group, smooth=True)
    if group != "sim" and kind_of(terrain) != "smooth":
        return [None]
    return [_alike(u[coop], u[pursuit]) if _ok(u[coop], u[pursuit]) else None]


def _steep(compare: Callable[[Mapping, Mapping, Mapping], bool]) -> Callable[..., list[bool | None]]:
    def check(u: Unit, terrain: str | None, group: str = "sim") -> list[bool | None]:
        if not _steep_only(group, terrain):
            return [None]
        tf1, pursuit, coop = (u[s] for s in LAWS)
        return [compare(tf1, pursuit, coop) if _ok(tf1, pursuit, coop) else None]
    return check


def _tank(compare: Callable[[Unit], list[bool]]) -> Callable[..., list[bool | None]]:
    def check(u: Unit, terrain: str | None, group: str = "tank") -> list[bool | None]:
        if not _ok(*(u[s] for s in TANK)):
            return [None]
        return compare(u)
    return check


def _mc(u: Unit, test: int) -> float:
    return u[f"tank-test{test}"]["min_clearance_m"]


def _plate_or_whole(u: Unit, test: int) -> float:
    plate = u[f"tank-test{test}"]["plate_clearance_m"]
    return _mc(u, test) if plate is None else plate


def _valley(test: int, enters: bool) -> Callable[..., list[bool | None]]:
    def check(u: Unit, terrain: str | None, group: str = "tank") -> list[bool | None]:
        r = u[f"tank-test{test}"]
        got = _enters(r) if _ok(r) else None
        return [None if got is None else got == enters]
    return check


def _t(test: int) -> str:
    return f"tank-test{test}"


CLAIMS: list[Claim] = [
    Claim("smooth-like-pursuit", "Smooth terrain: the cooperative guidance flies like velocity pursuit",
          "Figs. 5, 8",
          "neither collides, both keep ≥ 0.9 z0 of clearance, mean altitudes within 10 %, pitch reversals "
          "within 3 (corpus: the smooth profiles)", ["sim", "corpus-vehicle"], smooth_like_pursuit),
    Claim("tf1-flutters", "Steep terrain: the first version flutters", "Fig. 5",
          "tf1's pitch reversals more than twice pursuit's (corpus: every profile but the smooth ones)",
          ["sim", "corpus-vehicle"], _steep(lambda tf1, p, c: tf1["pitch_reversals"] > 2 * p["pitch_reversals"])),
    Claim("safe-distance", "Steep terrain: \"a safe distance from abrupt changes in the terrain was achieved\"",
          "Fig. 8",
          "cooperative: no collision, clearance ≥ 0.5 z0 and more than pursuit's",
          ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: _safe(c, 0.5 * Z0_SIM) and c["min_clearance_m"] > p["min_clearance_m"])),
    Claim("safe-distance-3x", "… by the margin a single run once showed", "Fig. 8",
          "cooperative: no collision and more than 3× pursuit's clearance",
          ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: not c["collided"] and c["min_clearance_m"] > 3 * max(p["min_clearance_m"], 0.0))),
    Claim("flutter-reduced", "Steep terrain: \"the fluttering phenomenon was reduced\"", "Fig. 8",
          "cooperative's pitch reversals fewer than pursuit's", ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: c["pitch_reversals"] < p["pitch_reversals"])),
    Claim("dives-deeper", "Steep terrain: the vehicle \"could usually dive deeper\"", "Fig. 8",
          "cooperative's mean altitude lower than pursuit's", ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: c["mean_altitude_m"] < p["mean_altitude_m"])),
    Claim("avoidance-time", "Steep terrain: the mapper's detections drive the maneuver states (our observation)",
          "§4.3", "cooperative in q3 for more than a quarter of the run; pursuit in q0 only",
          ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: c["state_time_s.q3"] > 0.25 * c["sim_time_s"]
                 and p["state_time_s.q1"] + p["state_time_s.q2"] + p["state_time_s.q3"] == 0.0)),
    Claim("test1-closest", "Test 1 (config. 1, pure TF) ends at an imminent collision", "§7, Fig. 12",
          "test 1's clearance the smallest of the eight tests and < z0/3", ["tank", "corpus-tank"],
          _tank(lambda u: [min(TANK, key=lambda s: u[s]["min_clearance_m"]) == _t(1)
                           and _mc(u, 1) < Z0_TANK / 3])),
    Claim("tests2-3-better", "Tests 2–3 (config. 2, the 45° beam) do better than test 1", "§7, Fig. 13",
          "each of tests 2, 3: no collision, clearance more than test 1's + 0.1 z0", ["tank", "corpus-tank"],
          _tank(lambda u: [not u[_t(i)]["collided"] and _mc(u, i) > _mc(u, 1) + 0.1 * Z0_TANK for i in (2, 3)])),
    Claim("test3-critical", "The 3 m collision limit of test 3 is critical (closer than test 2)", "§7, Fig. 13b",
          "bundled: passing the hill's plate, test 3 more than 0.2 m closer than test 2 and test 1 closer "
          "still; corpus (no plate): test 3's clearance below test 2's", ["tank", "corpus-tank"],
          _tank(lambda u: [_plate_or_whole(u, 3) < _plate_or_whole(u, 2) - 0.2
                           and _plate_or_whole(u, 1) < _plate_or_whole(u, 3)]
                if u[_t(2)]["plate_clearance_m"] is not None else [_mc(u, 3) < _mc(u, 2)])),
    Claim("tests4-6-safe", "Tests 4–6 (cooperative) keep a safe distance", "§7, Fig. 14",
          "each of tests 4, 5, 6: no collision, clearance ≥ 0.4 z0 and more than test 1's + 0.1 z0",
          ["tank", "corpus-tank"],
          _tank(lambda u: [_safe(u[_t(i)], 0.4 * Z0_TANK) and _mc(u, i) > _mc(u, 1) + 0.1 * Z0_TANK
                           for i in (4, 5, 6)])),
    Claim("tests5-6-vs-2-3", "Tests 5–6 do better at collision avoidance than tests 2–3, the same sonar "
          "and limits under pure TF", "§7, Fig. 14 vs 13",
          "test 5 vs 2 and test 6 vs 3: the cooperative run does not collide and its clearance over the "
          "whole run is larger", ["tank", "corpus-tank"],
          _tank(lambda u: [not u[_t(c)]["collided"] and _mc(u, c) > _mc(u, tf) for c, tf in ((5, 2), (6, 3))])),
    Claim("tests5-6-vs-2-3-plate", "… passing the hill's plate", "§7, Fig. 14 vs 13",
          "the same comparison over the stretch of the hill's plate (bundled tank only)", ["tank"],
          _tank(lambda u: [u[_t(c)]["plate_clearance_m"] > u[_t(tf)]["plate_clearance_m"]
                           for c, tf in ((5, 2), (6, 3))])),
    Claim("test5-no-survey", "With survey = collision limit = 5 m (test 5) input 1 cannot occur", "§4.3, Fig. 7",
          "test 5 never in q1 and reaches q3", ["tank", "corpus-tank"],
          _tank(lambda u: [u[_t(5)]["state_time_s.q1"] == 0.0 and u[_t(5)]["state_time_s.q3"] > 0.0])),
    Claim("test6-surveys", "With survey 5 m above collision 3 m (test 6) the pilot surveys", "§4.3, Fig. 7",
          "test 6 in q1 for some time", ["tank", "corpus-tank"],
          _tank(lambda u: [u[_t(6)]["state_time_s.q1"] > 0.0])),
    Claim("test8-no-valley", "Test 8 (fixed beams, 13 m survey) does not enter the valley", "§7, Fig. 16",
          "deepest z over the valley ≤ floor − z0 (bundled tank only)", ["tank"], _valley(8, False)),
    Claim("test6-enters-valley", "… while test 6 (5 m survey) follows the bed into it", "§7, Figs. 14c, 16",
          "deepest z over the valley > floor − z0", ["tank"], _valley(6, True)),
    Claim("test7-enters-valley", "Test 7 (steerable beam, 13 m survey) finds free space and enters the valley",
          "§7, Fig. 15", "deepest z over the valley > floor − z0", ["tank"], _valley(7, True)),
    Claim("test7-clear-of-far-side", "Test 7's steered beam looks over the obstacle, not at the tank's far "
          "side (our check: it once led the carriage through the far side)", "§7, Fig. 6",
          "test 7: no collision, and the path stays at least 0.4 z0 below the far side (z = 0)",
          ["tank", "corpus-tank"],
          _tank(lambda u: [not u[_t(7)]["collided"] and u[_t(7)]["shallowest_m"] >= 0.4 * Z0_TANK])),
]
# How the tests hold each claim (see Claim): every (claim, group) not listed holds on every outcome.
# The bars are the measurements of the version this table was set with (docs/experiments.md): a
# rate may rise past its bar, never fall below it; a bar whose count on seeds 0-1 is 0 is checked
# there as a strict expected failure instead (the claim holding on both seeds would be news).
# (claim, group): ("bar", fewest true outcomes of the full plan, fewest on seeds 0-1) or ("xfail", why)
HOLD: dict[tuple[str, str], tuple] = {
    ("smooth-like-pursuit", "corpus-vehicle"): ("bar", 1, None),
    ("tf1-flutters", "corpus-vehicle"): ("bar", 10, None),
    ("safe-distance", "corpus-vehicle"): ("bar", 12, None),
    ("safe-distance-3x", "corpus-vehicle"): ("bar", 6, None),
    ("flutter-reduced", "corpus-vehicle"): ("bar", 7, None),
    ("dives-deeper", "sim"): ("xfail", "in q3 the cooperative vehicle keeps its LOS reference over the "
                              "highest obstacle until it has passed it, and flies higher than pursuit"),
    ("dives-deeper", "corpus-vehicle"): ("xfail", "as on the bundled steep bed"),
    ("avoidance-time", "corpus-vehicle"): ("bar", 10, None),
    # re-set after the day's merges moved the tank corpus (docs/experiments.md, "Re-set bars"):
    # test 1 now collides on 3 courses instead of 4, so its clearance is less often the smallest,
    # and test 5 passes through q1 on one course
    ("test1-closest", "corpus-tank"): ("bar", 9, None),
    ("test5-no-survey", "corpus-tank"): ("bar", 11, None),
    ("test3-critical", "tank"): ("bar", 19, 2),
    ("test3-critical", "corpus-tank"): ("bar", 10, None),
    ("tests4-6-safe", "corpus-tank"): ("bar", 20, None),
    ("tests5-6-vs-2-3", "tank"): ("bar", 6, 0),
    ("tests5-6-vs-2-3", "corpus-tank"): ("bar", 10, None),
    ("tests5-6-vs-2-3-plate", "tank"): ("xfail", "at the hill's plate the cooperative tests 5-6 pass "
                                        "closer than tests 2-3"),
    ("test7-enters-valley", "tank"): ("bar", 9, 0),
    ("test7-clear-of-far-side", "tank"): ("bar", 19, 2),
    ("test7-clear-of-far-side", "corpus-tank"): ("bar", 11, None),
}


def _held(claim: Claim) -> Claim:
    expect, bars, fast, reasons = {}, {}, {}, []
    for (key, group), how in HOLD.items():
        if key != claim.key:
            continue
        expect[group] = how[0]
        if how[0] == "bar":
            bars[group] = how[1]
            if how[2] is not None:
                fast[group] = how[2]
        else:
            reasons.append(how[1])
    return replace(claim, expect=expect, bars=bars, fast_bars=fast, reason="; ".join(reasons))


CLAIMS = [_held(c) for c in CLAIMS]
CLAIM = {c.key: c for c in CLAIMS}


def outcomes(claim: Claim, group: str, rows: Iterable[Mapping[str, Any]]) -> list[bool]:
    """Every applicable outcome of `claim` over the group's units, in order."""
    out = []
    for (_, terrain), unit in units(rows, group):
        out.extend(o for o in claim.check(unit, terrain, group) if o is not None)
    return out


def rate(claim: Claim, group: str, rows: Iterable[Mapping[str, Any]]) -> tuple[int, int]:
    """(true outcomes, applicable outcomes) of `claim` in `group`."""
    got = outcomes(claim, group, rows)
    return sum(got), len(got)


# ------------------------------------------------------------------------------------ rendering

def _fmt(value: float | None, digits: int = 2) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _median(values: list[float]) -> float | None:
    values = sorted(v for v in values if v is not None)
    if not values:
        return None
    mid = len(values) // 2
    return values[mid] if len(values) % 2 else (values[mid - 1] + values[mid]) / 2


def render_claims(rows: Sequence[Mapping[str, Any]], scale: str) -> str:
    groups = ("sim", "corpus-vehicle") if scale == "vehicle" else ("tank", "corpus-tank")
    head = "| claim (paper) | § / figure | criterion | " + " | ".join(GROUP[g].title for g in groups) + " |"
    lines = [head, "|" + "---|" * (3 + len(groups))]
    for claim in CLAIMS:
        if not any(g in claim.groups for g in groups):
            continue
        cells = []
        for g in groups:
            if g not in claim.groups:
                cells.append("—")
                continue
            k, n = rate(claim, g, rows)
            expect = claim.expect.get(g, "")
            note = {"bar": f" (bar ≥ {claim.bars.get(g, '?')}"
                            + ("; seeds 0–1: xfail" if claim.fast_bars.get(g) == 0 else "") + ")",
                    "xfail": " (xfail)"}.get(expect, "")
            cells.append(f"**{k}/{n}**{note}" if n else "–")
        lines.append(f"| {claim.paper} | {claim.section} | {claim.criterion} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def render_runs(rows: Sequence[Mapping[str, Any]]) -> str:
    """Per group and scenario: runs, failures, collisions, surfacings, medians of the main metrics."""
    lines = ["| runs | scenario | n | failed | collided | surfaced | min cl. (median, min) m | mean alt. (median) m "
             "| pitch rev. (median) | course fraction (median) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for group in GROUPS:
        for name in group.scenarios:
            mine = [r for r in rows if r["group"] == group.name and r["scenario"] == name]
            ok = [r for r in mine if r["status"] == "ok"]
            clear = [r["min_clearance_m"] for r in ok]
            lines.append(
                f"| {group.title} | {name} | {len(mine)} | {len(mine) - len(ok)} | "
                f"{sum(r['collided'] for r in ok)} | {sum(r['surfaced'] for r in ok)} | "
                f"{_fmt(_median(clear))}, {_fmt(min(clear) if clear else None)} | "
                f"{_fmt(_median([r['mean_altitude_m'] for r in ok]))} | "
                f"{_fmt(_median([float(r['pitch_reversals']) for r in ok]), 0)} | "
                f"{_fmt(_median([r['course_fraction'] for r in ok]))} |")
    return "\n".join(lines)


def render_plan(rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> str:
    lines = []
    for group in GROUPS:
        mine = [r for r in rows if r["group"] == group.name]
        sim = sum(r["sim_time_s"] or 0.0 for r in mine)
        terrains = sorted({r["terrain"] for r in mine if r["terrain"]})
        where = f"{len(terrains)} profiles (`{group.terrains}`)" if terrains else "their own terrains"
        lines.append(f"- `{group.name}`: {', '.join(group.scenarios)} × seeds "
                     f"{_seeds(group.seeds)} × {where}: {len(mine)} runs, {sim:.0f} simulated s"
                     + (", whole courses" if group.duration == "course" else ""))
    by_group = ", ".join(f"{name} {cpu:.0f}" for name, cpu in timing["cpu_s_by_group"].items())
    lines.append(f"\nThe last regeneration: {timing['runs']} runs, {timing['cpu_s']:.0f} CPU-seconds of runs "
                 f"({by_group}), {timing['wall_s']:.0f} s of wall time on {timing['workers']} worker processes "
                 f"— on {timing['workers']} idle cores about {timing['cpu_s'] / timing['workers'] / 60:.1f} "
                 "minutes; more when other work shares the cores.")
    return "\n".join(lines)


def _seeds(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}–{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def render_bundled_seed(rows: Sequence[Mapping[str, Any]], seed: int = 1) -> str:
    """The numbers of the bundled runs at the scenarios' own seed: what `aop run NAME` prints."""
    lines = ["| scenario | collided | min cl. m | plate cl. m | mean alt. m | deepest m | pitch rev. | "
             "q0 / q1 / q2 / q3 s |", "|---|---|---|---|---|---|---|---|"]
    for group in ("sim", "tank"):
        for r in rows:
            if r["group"] == group and r["seed"] == seed and r["status"] == "ok":
                states = " / ".join(_fmt(r[f"state_time_s.q{i}"], 1) for i in range(4))
                lines.append(f"| {r['scenario']} | {'yes' if r['collided'] else 'no'} | "
                             f"{_fmt(r['min_clearance_m'])} | {_fmt(r['plate_clearance_m'])} | "
                             f"{_fmt(r['mean_altitude_m'])} | {_fmt(r['deepest_m'], 1)} | "
                             f"{r['pitch_reversals']} | {states} |")
    return "\n".join(lines)


def sections(rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> dict[str, str]:
    return {"plan": render_plan(rows, timing), "claims-vehicle": render_claims(rows, "vehicle"),
            "claims-tank": render_claims(rows, "tank"), "runs": render_runs(rows),
            "seed1": render_bundled_seed(rows)}


def render_doc(text: str, rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> str:
    """`text` with each `<!-- generated:NAME -->`…`<!-- end:NAME -->` block replaced. Raises
    ValueError for a block the doc lacks."""
    for name, body in sections(rows, timing).items():
        pattern = re.compile(rf"(<!-- generated:{name} -->\n).*?(<!-- end:{name} -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"{DOC.name} has no <!-- generated:{name} --> ... <!-- end:{name} --> block")
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def read_timing(path: Path = TIMING) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--render", action="store_true", help="render the doc from docs/data only")
    parser.add_argument("--check", action="store_true", help="exit 1 if the doc is stale w.r.t. docs/data")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    if args.check or args.render:
        rows, timing = read_rows(), read_timing()
        fresh = render_doc(DOC.read_text(encoding="utf-8"), rows, timing)
        if args.check:
            if fresh != DOC.read_text(encoding="utf-8"):
                print(f"{DOC.relative_to(ROOT)} is stale: run python scripts/make_experiments.py --render",
                      file=sys.stderr)
                return 1
            return 0
        _write(DOC, fresh)
        return 0
    jobs = plans()
    workers = args.workers or os.cpu_count() or 1
    start = time.perf_counter()

    def progress(done: int, total: int) -> None:
        print(f"\r{done}/{total} runs, {time.perf_counter() - start:.0f} s", end="", file=sys.stderr, flush=True)

    rows, cpu = run_all(jobs, workers, progress)
    wall = time.perf_counter() - start
    print(file=sys.stderr)
    timing = {"runs": len(rows), "workers": workers, "wall_s": round(wall, 1), "cpu_s": round(sum(cpu), 1),
              "cpu_s_by_group": {g.name: round(sum(c for (name, _), c in zip(jobs, cpu) if name == g.name), 1)
                                 for g in GROUPS}}
    DATA.parent.mkdir(parents=True, exist_ok=True)
    _write(DATA, rows_to_csv(rows))
    _write(TIMING, json.dumps(timing, indent=2) + "\n")
    _write(DOC, render_doc(DOC.read_text(encoding="utf-8"), read_rows(), timing))
    failed = [r for r in rows if r["status"] != "ok"]
    print(f"{len(rows)} runs ({len(failed)} failed) in {wall:.0f} s on {workers} workers: "
          f"{DATA.relative_to(ROOT)}, {DOC.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
