"""Measure the paper's claims as rates over seeds and terrains, and generate docs/experiments.md's tables.

    python scripts/make_experiments.py                # run the sweeps, write docs/data/, render the doc
    python scripts/make_experiments.py --render       # render the doc from the committed docs/data/ only
    python scripts/make_experiments.py --check        # exit 1 if the doc's tables are stale w.r.t. the data
    python scripts/make_experiments.py --workers 4    # pool size (default: the machine's cores)
    python scripts/make_experiments.py --full         # every corpus profile × seeds 0-19 (hours)
    python scripts/make_experiments.py --full --limit 500   # the same in pieces (resumes; exit 3 until done)

The sweeps (GROUPS below) are plans of the sweep library (`aop.sweep.plan`): the bundled scenarios
over noise seeds 0-19 on their own terrains, and tf1 / pursuit / cooperative and the eight tank tests
over a declared subset of the terrain corpus (one profile of every kind, seeds 0-19), whole courses
(`duration_s = "course"`); `--full` runs every corpus profile at seeds 0-19 instead (FULL_GROUPS)
into docs/data/experiments-full.csv, resuming from the rows it holds for the same inputs
(`collect_full`). Each run's row is the sweep's row (`aop.sweep.results.ok_row`)
plus measures read from the run's true path that the summary does not hold (PATH_COLUMNS, below).
The rows go to docs/data/experiments.csv; the claims (CLAIMS) are predicates over the rows of one
seed on one terrain, and their rates are rendered between `<!-- generated:NAME -->` and
`<!-- end:NAME -->` in docs/experiments.md. Runs are deterministic per seed, so the CSV is the same
on every machine; the wall time of the last regeneration goes to docs/data/experiments-timing.json.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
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
# The page's corpus subset: every kind of the corpus manifest once, its first (shortest) profile —
# the 500 m vehicle courses and the 30 m tank courses — at seeds 0-19, whole courses: breadth over
# kinds first. What one more seed costs is on the page (render_plan); every profile at seeds 0-19
# is the `--full` plan (FULL_GROUPS).
CORPUS_SEEDS = tuple(range(20))
VEHICLE_PROFILES = "corpus:vehicle/*-1"
TANK_PROFILES = "corpus:tank/*-1"
Z0_SIM, Z0_TANK = 10.0, 3.0                  # the bundled scenarios' guidance.z0_m
COLLISION_SIM_M = 25.0                       # the simulations' limit_collision_m (§4.3's 25 m)
STEEP_WALL_DEG = 60.0                        # a bed segment steeper than this is a wall (wall contact)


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
    Group("corpus-vehicle", "corpus, one 500 m profile of each vehicle kind, whole courses, seeds 0-19",
          LAWS, CORPUS_SEEDS, VEHICLE_PROFILES, "course"),
    Group("corpus-tank", "corpus, one 30 m course of each tank kind, whole courses, seeds 0-19", TANK, CORPUS_SEEDS,
          TANK_PROFILES, "course"),
]
# `--full`: every profile of the corpus at every seed (the page's plan is its declared subset).
FULL_GROUPS = GROUPS[:2] + [
    replace(GROUPS[2], title="corpus, every vehicle profile, whole courses, seeds 0-19", seeds=SEEDS,
            terrains="corpus:vehicle"),
    replace(GROUPS[3], title="corpus, every tank course, whole courses, seeds 0-19", seeds=SEEDS,
            terrains="corpus:tank"),
]
# The default test run's fixed subset (tests/test_experiments.py): seeds 0-1 of the bundled plans and
# of one profile of each scale (a steep vehicle bed, a tank course with walls); rows of the page's plan.
FAST_SEEDS = (0, 1)
FAST_GROUPS = [replace(GROUPS[0], seeds=FAST_SEEDS), replace(GROUPS[1], seeds=FAST_SEEDS),
               replace(GROUPS[2], seeds=FAST_SEEDS, terrains="corpus:vehicle/steep-1"),
               replace(GROUPS[3], seeds=FAST_SEEDS, terrains="corpus:tank/tank_walls-1")]
FULL_DATA = ROOT / "docs" / "data" / "experiments-full.csv"
FULL_TIMING = ROOT / "docs" / "data" / "experiments-full-timing.json"
GROUP = {g.name: g for g in GROUPS}

# The CSV's columns: the run's identity, then the summary keys the claims read, then the path measures.
ID_COLUMNS = ["group", "scenario", "seed", "terrain", "status", "error"]
SUMMARY_COLUMNS = ["sim_time_s", "distance_m", "collided", "collision_time_s", "min_clearance_m",
                   "mean_altitude_m", "altitude_p05_m", "altitude_p50_m", "altitude_p95_m",
                   "altitude_rms_error_m", "pitch_reversals", "hull_radius_m",
                   "max_pitch_deg", "surfaced", "surface_time_s", "course_fraction",
                   "state_time_s.q0", "state_time_s.q1", "state_time_s.q2", "state_time_s.q3",
                   "trace_sha256"]
PATH_COLUMNS = ["shallowest_m", "deepest_m", "plate_clearance_m", "valley_depth_m", "valley_threshold_m",
                "deep_surface_time_s", "wall_clearance_m", "bound_altitude_p50_m", "bound_altitude_p95_m",
                "bound_climb_m"]
BOUND_COLUMNS = PATH_COLUMNS[-3:]             # the feasibility bound's (`feasibility_bound`)
COLUMNS = ID_COLUMNS + SUMMARY_COLUMNS + PATH_COLUMNS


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


def deep_surface_time(terrain, t, x, z, z0: float) -> float | None:
    """Seconds spent at the sea surface over bed deeper than 2·z0 (issue 17: where the bed is that
    deep a vehicle holding z0 has no reason to be at the surface), or None without a sea surface
    (the tank). The intervals [t_i, t_i+1] that start at a sample at the surface (z ≤ the surface's
    depth, exactly as `surface_time_s`, docs/metrics.md) with the bed under x_i deeper than 2·z0."""
    import numpy as np

    surface = terrain.surface
    if surface is None or len(t) < 2:
        return None if surface is None else 0.0
    counted = (z[:-1] <= surface) & (np.asarray(terrain.bed_depth(x[:-1])) > 2.0 * z0)
    return float(np.sum(np.diff(t)[counted]))


def wall_segments(terrain):
    """The tank's walls as segments (S, 2, 2): the bed's segments steeper than STEEP_WALL_DEG (the
    sides of walls and plates in a profile) and every obstacle polygon's edges. The solid ceiling
    (the tank's far side) is a wall too, handled by `wall_clearance` on its own."""
    import numpy as np

    bed = np.stack((np.column_stack((terrain.profile_x[:-1], terrain.profile_depth[:-1])),
                    np.column_stack((terrain.profile_x[1:], terrain.profile_depth[1:]))), axis=1)
    parts = [bed[terrain.slopes_deg() > STEEP_WALL_DEG]]
    for polygon in terrain.obstacles:
        parts.append(np.stack((polygon, np.roll(polygon, -1, axis=0)), axis=1))
    return np.concatenate(parts) if parts else np.zeros((0, 2, 2))


def wall_clearance(terrain, x, z) -> float | None:
    """The smallest Euclidean distance (m) from the true path to a wall of the tank (`wall_segments`
    and the solid ceiling), or None for a terrain without a solid ceiling (not a tank). A run makes
    **wall contact** when this is at most the plant's hull radius: it touched a wall, not the bed."""
    import numpy as np

    from aop.plants.geometry import point_segment_distance

    if not terrain.ceiling_solid or len(x) == 0:
        return None
    d = point_segment_distance(np.column_stack((x, z)), wall_segments(terrain))
    return float(min(d.min(), np.min(np.abs(z - terrain.ceiling))))


def feasibility_bound(terrain, x, z0: float, max_pitch_rad: float) -> dict[str, float | None]:
    """The feasibility bound of the altitude claims over the run's samples `x` (docs/metrics.md,
    `aop.scenario.feasible`): the altitude p50 and p95 of the deepest path that keeps z0 above the
    bed with its slope within tan γmax, and its longest climb at that slope. γmax is the pilot's pitch
    command limit (`GuidanceParams.pitch_limit`: 30° for the vehicle; for the carriage atan(v_max /
    U), its path slope exactly): the autopilot holds the pitch a little under the command (26.6° at
    most on the bundled runs), so no run of this guidance flies a steeper path for long and the bound
    is what the best such vehicle could do. The path is clamped to the ceiling (the sea surface or
    the tank's far side). None for a terrain with obstacle polygons (the bundled tank's plate: the
    bound follows the profile only)."""
    from aop.scenario.feasible import bound_percentiles, longest_climb

    if terrain.obstacles or len(x) == 0:
        return dict.fromkeys(BOUND_COLUMNS)
    slope = math.tan(max_pitch_rad)
    args = (terrain.profile_x, terrain.profile_depth, x, z0, slope, terrain.ceiling)
    p50, p95 = bound_percentiles(*args)
    return {"bound_altitude_p50_m": p50, "bound_altitude_p95_m": p95, "bound_climb_m": longest_climb(*args)}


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
        z0 = scenario.guidance.z0_m
        valley = valley_entry_depth(terrain, x, z, z0)
        extra = {"shallowest_m": float(z.min()), "deepest_m": float(z.max()), "plate_clearance_m": closest_to_plate(terrain, x, z),
                 "valley_depth_m": None if valley is None else valley[0],
                 "valley_threshold_m": None if valley is None else valley[1],
                 "deep_surface_time_s": deep_surface_time(terrain, traj["t"], x, z, z0),
                 "wall_clearance_m": wall_clearance(terrain, x, z)}
        pilot = result.built.pilot
        if pilot is not None:
            extra.update(feasibility_bound(terrain, x, z0, pilot.laws.params.pitch_limit))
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

# The cells are the sweep's (`aop.sweep.results.to_cell` / `from_cell`: repr floats, true/false,
# JSON lists), so a row reads back exactly; the group's name is text as the sweep's own text columns.
def _text_columns() -> frozenset[str]:
    from aop.sweep.results import TEXT_COLUMNS

    return TEXT_COLUMNS | {"group"}


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    from aop.sweep.results import to_cell

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([to_cell(row.get(c)) for c in COLUMNS])
    return out.getvalue()


def read_rows(path: Path = DATA) -> list[dict[str, Any]]:
    """The rows of a CSV written by `rows_to_csv`. A column of COLUMNS the file lacks (a CSV written
    before that path measure existed) reads as None in every row, so an older CSV still renders."""
    from aop.sweep.results import from_cell

    text = _text_columns()
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        return [{c: from_cell(c, r.get(c) or "", text) for c in COLUMNS} for r in reader]


def normalise(row: Mapping[str, Any]) -> dict[str, Any]:
    """A fresh row as it reads back from the CSV (floats exact through repr; ints, bools kept)."""
    from aop.sweep.results import from_cell, to_cell

    text = _text_columns()
    return {c: from_cell(c, to_cell(row.get(c)), text) for c in COLUMNS}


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
    `fast_bars[group]` over the default test run's subset, FAST_GROUPS: today's measurements, which
    must not get worse), "xfail" (not reproduced; the tests state it as holding on every outcome
    and mark that a strict expected failure; `reason` says why), or an issue's bar as a rate: "rate"
    (at least `rate_bars[group]` of the outcomes true, met today) or "rate-xfail" (the same bar, not
    met today: a strict expected failure that flips when the guidance reaches it). `why`, when
    given, names the reason of each false outcome (the page counts them). `feasible`, when given,
    is `check` restricted to the units where the feasibility bound itself meets the claim's bar
    (docs/metrics.md): reported beside the rate, never in place of it.
    """

    key: str
    paper: str
    section: str
    criterion: str
    groups: Sequence[str]
    check: Check
    expect: Mapping[str, str] = field(default_factory=dict)    # group -> holds | bar | xfail
    bars: Mapping[str, int] = field(default_factory=dict)      # group -> fewest true outcomes allowed
    fast_bars: Mapping[str, int] = field(default_factory=dict)  # the same on FAST_GROUPS
    reason: str = ""
    rate_bars: Mapping[str, float] = field(default_factory=dict)  # group -> least fraction of true outcomes
    why: Callable[..., list[str | None]] | None = None          # the reason of each false outcome
    feasible: Check | None = None         # the outcomes on the units where the feasibility bound meets the bar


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
        if not all(s in u for s in LAWS):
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


COOPERATIVE = ["sim-smooth-cooperative", "sim-steep-cooperative"]
TANK_COOPERATIVE = [4, 5, 6, 7, 8]            # the tank tests flown with the cooperative guidance


def _each_cooperative(predicate: Callable[[Mapping[str, Any]], bool]) -> Callable[..., list[bool | None]]:
    """One outcome per cooperative run of the unit (the bundled smooth and steep ones; on the corpus
    sim-steep-cooperative over the profile)."""
    def check(u: Unit, terrain: str | None, group: str = "sim") -> list[bool | None]:
        return [predicate(u[s]) if _ok(u[s]) else None for s in COOPERATIVE if s in u]
    return check


def _wall_contact(r: Mapping[str, Any]) -> bool:
    return r["wall_clearance_m"] is not None and r["wall_clearance_m"] <= r["hull_radius_m"]


def _each_tank_cooperative(u: Unit, terrain: str | None, group: str = "tank") -> list[bool | None]:
    return [None if not _ok(u[_t(i)]) or u[_t(i)]["wall_clearance_m"] is None else not _wall_contact(u[_t(i)])
            for i in TANK_COOPERATIVE if _t(i) in u]


def _deeper_why(u: Unit, terrain: str | None, group: str = "sim") -> list[str | None]:
    """Why the cooperative run was not lower than pursuit on this unit (None where it was)."""
    if not _steep_only(group, terrain) or not all(s in u for s in LAWS) or not _ok(*(u[s] for s in LAWS)):
        return [None]
    p, c = u["sim-steep-pursuit"], u["sim-steep-cooperative"]
    if c["mean_altitude_m"] < p["mean_altitude_m"]:
        return [None]
    if c["collided"] or c["surfaced"]:
        return ["the cooperative run collided or reached the surface"]
    if p["collided"]:
        return ["pursuit collided (its low mean altitude ended in the bed)"]
    if c["state_time_s.q3"] > 0.25 * c["sim_time_s"]:
        return ["the cooperative run spent more than a quarter of it in q3 (collision avoidance), "
                "climbing to z0 over the highest obstacle"]
    return ["the cooperative run flew higher with less than a quarter of it in q3 (q0 to q2: terrain "
            "following and the survey)"]


def _tests56_why(u: Unit, terrain: str | None, group: str = "tank") -> list[str | None]:
    """Why test 5 (6) did not clear more than test 2 (3): where each run came closest."""
    if not _ok(*(u[s] for s in TANK)):
        return [None]
    out: list[str | None] = []
    for c, tf in ((5, 2), (6, 3)):
        rc, rtf = u[_t(c)], u[_t(tf)]
        if not rc["collided"] and rc["min_clearance_m"] > rtf["min_clearance_m"]:
            out.append(None)
        elif rc["collided"]:
            out.append("the cooperative run collided")
        elif _at_wall(rc) and _at_wall(rtf):
            out.append("both came closest at a wall (a side or the far side), where neither limit acts")
        elif _at_wall(rc):
            out.append("the cooperative run came closest at a wall, the pure-TF run at the bed")
        else:
            out.append("the cooperative run came closest at the bed (not at a wall)")
    return out


def _at_wall(r: Mapping[str, Any]) -> bool:
    """The run's closest approach was to a wall (its wall clearance is its minimum clearance)."""
    return r["wall_clearance_m"] is not None and r["wall_clearance_m"] - r["min_clearance_m"] < 0.01



def _tie(c: Mapping[str, Any], p: Mapping[str, Any]) -> bool:
    """The cooperative layer never acted: the cooperative run stayed in q0 (terrain following, the
    law pursuit flies) and both runs kept at least 0.95 z0 of clearance, so the pair compares two
    flights of one law (shelf_break-1)."""
    return (c["state_time_s.q1"] + c["state_time_s.q2"] + c["state_time_s.q3"] == 0.0
            and not c["collided"] and not p["collided"]
            and min(c["min_clearance_m"], p["min_clearance_m"]) >= 0.95 * Z0_SIM)


def _pair_why(claim: str, reason: Callable[[Mapping[str, Any], Mapping[str, Any]], str]) -> Callable[..., list[str | None]]:
    """A `why` of the claim `claim` over the (pursuit, cooperative) pair of a steep unit:
    `reason(coop, pursuit)` where the claim's outcome is false (it is called only there)."""
    def why(u: Unit, terrain: str | None, group: str = "sim") -> list[str | None]:
        if not _steep_only(group, terrain) or not all(s in u for s in LAWS) or not _ok(*(u[s] for s in LAWS)):
            return [None]
        outcome = CLAIM[claim].check(u, terrain, group)[0]
        if outcome is None or outcome:
            return [None]
        return [reason(u["sim-steep-cooperative"], u["sim-steep-pursuit"])]
    return why


def _clearance_reason(c: Mapping[str, Any], p: Mapping[str, Any]) -> str:
    if _tie(c, p):
        return "a tie: the cooperative layer never acted (q0 only, both ≥ 0.95 z0 of clearance)"
    if c["collided"] and p["collided"]:
        return "both collided"
    if c["collided"]:
        return "the cooperative run collided, pursuit did not"
    return "the cooperative run passed closer to the bed than pursuit"


def _reversals_reason(c: Mapping[str, Any], p: Mapping[str, Any]) -> str:
    if _tie(c, p):
        return "a tie: the cooperative layer never acted (q0 only, both ≥ 0.95 z0 of clearance)"
    if p["collided"] and not c["collided"]:
        return "pursuit collided: its count covers a shorter run"
    layer = c["state_time_s.q1"] + c["state_time_s.q2"] + c["state_time_s.q3"]
    if layer > 0.25 * c["sim_time_s"]:
        return "more reversals, the cooperative layer acting (q1–q3) for more than a quarter of the run"
    return "more reversals, the cooperative layer acting (q1–q3) for less than a quarter of the run"


def _cooperative_why(claim: str, reason: Callable[[Mapping[str, Any]], str]) -> Callable[..., list[str | None]]:
    """A `why` of the claim `claim` over each cooperative run of the unit: `reason(row)` where its
    outcome is false."""
    def why(u: Unit, terrain: str | None, group: str = "sim") -> list[str | None]:
        runs = [s for s in COOPERATIVE if s in u]
        got = CLAIM[claim].check(u, terrain, group)
        return [None if o is None or o else reason(u[s]) for s, o in zip(runs, got)]
    return why


def _collision_reason(r: Mapping[str, Any]) -> str:
    climb = r["bound_climb_m"]
    if climb is None:
        return "collided (the rows predate the feasibility bound)"
    if climb > COLLISION_SIM_M:
        return ("collided on a stretch that asks for a climb at γmax begun farther ahead than the 25 m "
                "collision limit (the bound's longest climb)")
    return "collided on a stretch where every climb of the bound begins within the 25 m collision limit"


def _above_bound(r: Mapping[str, Any], key: str, bound: float) -> str:
    by = (r[f"altitude_{key}_m"] - bound) / Z0_SIM
    band = "less than 0.25 z0" if by < 0.25 else "0.25–1 z0" if by < 1.0 else "z0 or more"
    return f"the run flew higher than the bound: its {key} above the bound's by {band}"


def _p50_reason(r: Mapping[str, Any]) -> str:
    bound = r["bound_altitude_p50_m"]
    if bound is None:
        return "the rows predate the feasibility bound"
    if abs(bound - Z0_SIM) > 0.25 * Z0_SIM:
        return "infeasible: the bound's p50 is outside ±25 % of z0"
    if r["altitude_p50_m"] < 0.75 * Z0_SIM:
        return "the run flew lower than 0.75 z0 where the bound holds it"
    return _above_bound(r, "p50", bound)


def _p95_reason(r: Mapping[str, Any]) -> str:
    bound = r["bound_altitude_p95_m"]
    if bound is None:
        return "the rows predate the feasibility bound"
    if bound >= 2 * Z0_SIM:
        return "infeasible: the bound's p95 ≥ 2 z0"
    return _above_bound(r, "p95", bound)


def _p50_holds(r: Mapping[str, Any]) -> bool:
    return r["altitude_p50_m"] is not None and abs(r["altitude_p50_m"] - Z0_SIM) <= 0.25 * Z0_SIM


def _p95_holds(r: Mapping[str, Any]) -> bool:
    return r["altitude_p95_m"] is not None and r["altitude_p95_m"] < 2 * Z0_SIM


def _feasible_p50(r: Mapping[str, Any]) -> bool:
    return r["bound_altitude_p50_m"] is not None and abs(r["bound_altitude_p50_m"] - Z0_SIM) <= 0.25 * Z0_SIM


def _feasible_p95(r: Mapping[str, Any]) -> bool:
    return r["bound_altitude_p95_m"] is not None and r["bound_altitude_p95_m"] < 2 * Z0_SIM


def _each_feasible(feasible: Callable[[Mapping[str, Any]], bool],
                   predicate: Callable[[Mapping[str, Any]], bool]) -> Check:
    """`_each_cooperative(predicate)` on the cooperative runs whose bound meets the bar (`feasible`)."""
    def check(u: Unit, terrain: str | None, group: str = "sim") -> list[bool | None]:
        return [predicate(u[s]) if _ok(u[s]) and feasible(u[s]) else None for s in COOPERATIVE if s in u]
    return check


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
    Claim("flutter-reduced", "Steep terrain: \"the fluttering phenomenon was reduced\" (issue 17: on 80 % of "
          "the pairs)", "Fig. 8",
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
    # issue 17's bars for the cooperative guidance ("Cooperative guidance that holds on terrain it has never seen")
    Claim("coop-no-collision", "Cooperative guidance: no collision (issue 17)", "§4.3",
          "each cooperative run: no collision", ["sim", "corpus-vehicle"],
          _each_cooperative(lambda r: not r["collided"])),
    Claim("coop-no-deep-surface", "… no time at the surface wherever the bed is deeper than 2·z0 (issue 17)",
          "§4.3", "each cooperative run: 0 s at the surface over bed deeper than 2·z0 (`deep_surface_time_s`)",
          ["sim", "corpus-vehicle"], _each_cooperative(lambda r: r["deep_surface_time_s"] == 0.0)),
    Claim("coop-altitude-p50", "… altitude p50 within ±25 % of z0 (issue 17)", "§4.3",
          "each cooperative run: altitude p50 within 0.75 z0 … 1.25 z0", ["sim", "corpus-vehicle"],
          _each_cooperative(_p50_holds), feasible=_each_feasible(_feasible_p50, _p50_holds)),
    Claim("coop-altitude-p95", "… altitude p95 below 2·z0 (issue 17)", "§4.3",
          "each cooperative run: altitude p95 < 2 z0", ["sim", "corpus-vehicle"],
          _each_cooperative(_p95_holds), feasible=_each_feasible(_feasible_p95, _p95_holds)),
    Claim("coop-clearance-vs-pursuit", "Cooperative against pursuit: larger minimum clearance (issue 17)",
          "Fig. 8", "each (pursuit, cooperative) pair on one terrain and seed: the cooperative run's minimum "
          "clearance is larger (corpus: every profile but the smooth one)", ["sim", "corpus-vehicle"],
          _steep(lambda tf1, p, c: c["min_clearance_m"] > p["min_clearance_m"])),
    Claim("tank-no-wall-contact", "Cooperative guidance in the tank: no wall contact (issue 17)", "§7",
          "each of tests 4–8: the path never within the hull radius of a wall (a bed segment steeper than "
          "60°, a plate, the far side)", ["tank", "corpus-tank"], _each_tank_cooperative),
]
# How the tests hold each claim (see Claim): every (claim, group) not listed holds on every outcome.
# The count bars are the measurements of the version this table was set with (docs/experiments.md):
# a count may rise past its bar, never fall below it; a bar whose count on the fast subset is 0 is
# checked there as a strict expected failure instead (the claim holding there would be news). The
# rate bars are issue 17's: met today ("rate") or not yet ("rate-xfail", strict).
# (claim, group): ("bar", fewest true outcomes of the page's plan, fewest on FAST_GROUPS),
#                 ("xfail", why), ("rate", least fraction, fewest on FAST_GROUPS or None: the fraction),
#                 ("rate-xfail", least fraction, fewest on FAST_GROUPS or None: the fraction, strict xfail, why)
HOLD: dict[tuple[str, str], tuple] = {
    ("smooth-like-pursuit", "sim"): ("bar", 17, 2),   # today 17/20, fast 2/2 (20/20 before issue 17's guidance rules: mean altitude 10.05-10.15 % above pursuit's)
    ("smooth-like-pursuit", "corpus-vehicle"): ("bar", 20, None),   # today 20/20, fast 0/0
    ("tf1-flutters", "corpus-vehicle"): ("bar", 80, 0),   # today 80/160, fast 0/2
    ("safe-distance", "corpus-vehicle"): ("bar", 107, 2),   # today 107/160, fast 2/2 (119 before issue 17's guidance rules: steep-1 7/20, was 20/20)
    ("safe-distance-3x", "corpus-vehicle"): ("bar", 42, 2),   # today 42/160, fast 2/2
    ("flutter-reduced", "sim"): ("rate", 0.8, None),   # today 20/20, fast 2/2
    ("flutter-reduced", "corpus-vehicle"): ("rate-xfail", 0.8, 2, "below issue 17's bar today (docs/experiments.md)"),   # today 10/16, fast 2/2
    ("dives-deeper", "sim"): ("xfail", 'in q3 the cooperative vehicle keeps its LOS reference over the highest obstacle until it has passed it, and flies higher than pursuit'),   # today 0/20, fast 0/2
    ("dives-deeper", "corpus-vehicle"): ("xfail", 'as on the bundled steep bed'),   # today 1/16, fast 0/2
    ("avoidance-time", "corpus-vehicle"): ("bar", 93, 1),   # today 93/160, fast 1/2
    ("test1-closest", "corpus-tank"): ("bar", 60, 2),   # today 60/60, fast 2/2
    ("test3-critical", "tank"): ("bar", 17, 2),   # today 17/20, fast 2/2 (19/20 before the beam limits moved to their beams)
    ("test3-critical", "corpus-tank"): ("bar", 29, 0),   # today 29/60, fast 0/2
    ("tests4-6-safe", "corpus-tank"): ("bar", 140, 4),   # today 140/180, fast 4/6
    ("tests5-6-vs-2-3", "tank"): ("rate-xfail", 1.0, None, '§7 states it of both pairs; on the bundled tank every test comes closest at the vertical wall'),   # today 6/40, fast 0/4
    ("tests5-6-vs-2-3", "corpus-tank"): ("rate-xfail", 1.0, 4, '§7 states it of both pairs'),   # today 10/12, fast 4/4
    ("tests5-6-vs-2-3-plate", "tank"): ("xfail", "at the hill's plate the cooperative tests 5-6 pass closer than tests 2-3"),   # today 0/40, fast 0/4
    ("test5-no-survey", "corpus-tank"): ("bar", 60, 2),   # today 60/60, fast 2/2
    ("test7-enters-valley", "tank"): ("rate", 0.9, None),   # today 20/20, fast 2/2
    ("test7-clear-of-far-side", "tank"): ("bar", 19, 2),   # today 19/20, fast 2/2
    ("test7-clear-of-far-side", "corpus-tank"): ("bar", 59, 2),   # today 59/60, fast 2/2
    ("coop-no-collision", "sim"): ("rate", 1.0, None),   # today 40/40, fast 4/4
    ("coop-no-collision", "corpus-vehicle"): ("rate", 1.0, None),   # today 180/180, fast 2/2
    ("coop-no-deep-surface", "sim"): ("rate", 1.0, None),   # today 40/40, fast 4/4
    ("coop-no-deep-surface", "corpus-vehicle"): ("rate", 1.0, None),   # today 180/180, fast 2/2
    ("coop-altitude-p50", "sim"): ("rate-xfail", 1.0, None, "below issue 17's bar today (docs/experiments.md)"),   # today 20/40, fast 2/4
    ("coop-altitude-p50", "corpus-vehicle"): ("rate-xfail", 1.0, None, "below issue 17's bar today (docs/experiments.md)"),   # today 8/18, fast 0/2
    ("coop-altitude-p95", "sim"): ("rate-xfail", 1.0, None, "below issue 17's bar today (docs/experiments.md)"),   # today 20/40, fast 2/4
    ("coop-altitude-p95", "corpus-vehicle"): ("rate-xfail", 1.0, None, "below issue 17's bar today (docs/experiments.md)"),   # today 9/18, fast 0/2
    ("coop-clearance-vs-pursuit", "sim"): ("rate", 0.9, None),   # today 20/20, fast 2/2
    ("coop-clearance-vs-pursuit", "corpus-vehicle"): ("rate-xfail", 0.9, 2, "below issue 17's bar today (docs/experiments.md)"),   # today 13/16, fast 2/2
    ("tank-no-wall-contact", "tank"): ("rate", 1.0, None),   # today 100/100, fast 10/10
    ("tank-no-wall-contact", "corpus-tank"): ("rate", 1.0, None),   # today 30/30, fast 10/10
}
# Claims with no outcome on the fast subset (its one vehicle profile is not smooth): not asserted there.
FAST_NOT_APPLICABLE = {("smooth-like-pursuit", "corpus-vehicle")}
WHY = {"dives-deeper": _deeper_why, "tests5-6-vs-2-3": _tests56_why,
       "coop-no-collision": _cooperative_why("coop-no-collision", _collision_reason),
       "coop-altitude-p50": _cooperative_why("coop-altitude-p50", _p50_reason),
       "coop-altitude-p95": _cooperative_why("coop-altitude-p95", _p95_reason),
       "coop-clearance-vs-pursuit": _pair_why("coop-clearance-vs-pursuit", _clearance_reason),
       "flutter-reduced": _pair_why("flutter-reduced", _reversals_reason)}


def _held(claim: Claim) -> Claim:
    expect, bars, fast, rates, reasons = {}, {}, {}, {}, []
    for (key, group), how in HOLD.items():
        if key != claim.key:
            continue
        expect[group] = how[0]
        if how[0] == "bar":
            bars[group] = how[1]
            if how[2] is not None:
                fast[group] = how[2]
        elif how[0] in ("rate", "rate-xfail"):
            rates[group] = how[1]
            if how[2] is not None:
                fast[group] = how[2]
            if how[0] == "rate-xfail":
                reasons.append(how[3])
        else:
            reasons.append(how[1])
    return replace(claim, expect=expect, bars=bars, fast_bars=fast, rate_bars=rates,
                   reason="; ".join(reasons), why=WHY.get(claim.key))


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


def render_claims(rows: Sequence[Mapping[str, Any]], scale: str, plan: Sequence[Group] = GROUPS) -> str:
    groups = ("sim", "corpus-vehicle") if scale == "vehicle" else ("tank", "corpus-tank")
    titles = {g.name: g.title for g in plan}
    head = "| claim (paper) | § / figure | criterion | " + " | ".join(titles[g] for g in groups) + " |"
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
            pct = f"{claim.rate_bars.get(g, 0.0):.0%}".replace("%", " %")
            note = {"bar": f" (bar ≥ {claim.bars.get(g, '?')}"
                            + ("; fast subset: xfail" if claim.fast_bars.get(g) == 0 else "") + ")",
                    "xfail": " (xfail)",
                    "rate": f" (bar {pct})",
                    "rate-xfail": f" (bar {pct}: xfail)"}.get(expect, "")
            cells.append((f"**{k}/{n}**{note}" if n else "–") + _feasible_note(claim, g, rows))
        lines.append(f"| {claim.paper} | {claim.section} | {claim.criterion} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _has_bound(rows: Iterable[Mapping[str, Any]], group: str) -> bool:
    """Whether the group's rows hold the feasibility bound (a CSV written before it does not)."""
    return any(r["group"] == group and r["bound_altitude_p50_m"] is not None for r in rows)


def _feasible_note(claim: Claim, group: str, rows: Sequence[Mapping[str, Any]]) -> str:
    """"; where the bound meets the bar: k/n" for a claim with a feasibility restriction."""
    if claim.feasible is None or not _has_bound(rows, group):
        return ""
    got = [o for (_, terrain), unit in units(rows, group) for o in claim.feasible(unit, terrain, group)
           if o is not None]
    return f"; where the bound meets the bar: {sum(got)}/{len(got)}"


def render_bound(rows: Sequence[Mapping[str, Any]], plan: Sequence[Group] = GROUPS) -> str:
    """Per vehicle profile (the bundled terrains by their cooperative scenario) and over its
    cooperative runs: the feasibility bound's altitude percentiles and longest climb, how many runs'
    bounds meet the p50 and p95 bars, the runs' own percentiles and the claims' counts."""
    lines = ["| runs | profile | n | bound p50 (median) m | bound p95 (median, max) m | bound's longest climb "
             "(max) m | bound meets p50 / p95 bar | cooperative p50 (median) m | cooperative p95 (median) m "
             "| p50 claim | p95 claim |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for group in plan:
        if group.name not in ("sim", "corpus-vehicle"):
            continue
        profiles: dict[str, list[Mapping[str, Any]]] = {}
        for r in rows:
            if r["group"] == group.name and r["scenario"] in COOPERATIVE and r["status"] == "ok":
                name = r["terrain"].split("/", 1)[1] if r["terrain"] else f"{r['scenario']} (its own)"
                profiles.setdefault(name, []).append(r)
        for name, mine in profiles.items():
            b50 = [r["bound_altitude_p50_m"] for r in mine if r["bound_altitude_p50_m"] is not None]
            b95 = [r["bound_altitude_p95_m"] for r in mine if r["bound_altitude_p95_m"] is not None]
            climb = [r["bound_climb_m"] for r in mine if r["bound_climb_m"] is not None]
            meets = (f"{sum(map(_feasible_p50, mine))} / {sum(map(_feasible_p95, mine))}" if b50 else "–")
            lines.append(
                f"| {group.title} | {name} | {len(mine)} | {_fmt(_median(b50))} | "
                f"{_fmt(_median(b95))}, {_fmt(max(b95) if b95 else None)} | {_fmt(max(climb) if climb else None, 1)} | "
                f"{meets} | {_fmt(_median([r['altitude_p50_m'] for r in mine]))} | "
                f"{_fmt(_median([r['altitude_p95_m'] for r in mine]))} | "
                f"{sum(map(_p50_holds, mine))}/{len(mine)} | {sum(map(_p95_holds, mine))}/{len(mine)} |")
    return "\n".join(lines)


def render_reasons(rows: Sequence[Mapping[str, Any]], plan: Sequence[Group] = GROUPS) -> str:
    """For each claim with a `why`: per group, how many outcomes failed for each reason."""
    lines = ["| claim | runs | true / outcomes | why it fails (outcomes) |", "|---|---|---|---|"]
    for claim in CLAIMS:
        if claim.why is None:
            continue
        for group in plan:
            if group.name not in claim.groups:
                continue
            counts: dict[str, int] = {}
            for (_, terrain), unit in units(rows, group.name):
                for why in claim.why(unit, terrain, group.name):
                    if why is not None:
                        counts[why] = counts.get(why, 0) + 1
            k, n = rate(claim, group.name, rows)
            text = "; ".join(f"{why}: {c}" for why, c in sorted(counts.items(), key=lambda kv: -kv[1])) or "–"
            lines.append(f"| {claim.paper} | {group.title} | {k}/{n} | {text} |")
    return "\n".join(lines)


def render_measures(rows: Sequence[Mapping[str, Any]], plan: Sequence[Group] = GROUPS) -> str:
    """Per group and scenario the issue-17 path measures: surface time over deep bed, altitude
    percentiles, wall clearance (tank)."""
    lines = ["| runs | scenario | n | surface s over bed > 2 z0 (total; runs) | altitude p50 (median) m "
             "| altitude p95 (median, max) m | wall cl. (median, min) m | wall contacts |",
             "|---|---|---|---|---|---|---|---|"]
    for group in plan:
        for name in group.scenarios:
            ok = [r for r in rows if r["group"] == group.name and r["scenario"] == name and r["status"] == "ok"]
            deep = [r["deep_surface_time_s"] for r in ok if r["deep_surface_time_s"] is not None]
            wall = [r["wall_clearance_m"] for r in ok if r["wall_clearance_m"] is not None]
            p95 = [r["altitude_p95_m"] for r in ok if r["altitude_p95_m"] is not None]
            lines.append(
                f"| {group.title} | {name} | {len(ok)} | "
                + (f"{sum(deep):.1f}; {sum(d > 0 for d in deep)}" if deep else "–") + " | "
                f"{_fmt(_median([r['altitude_p50_m'] for r in ok]))} | "
                f"{_fmt(_median(p95))}, {_fmt(max(p95) if p95 else None)} | "
                f"{_fmt(_median(wall))}, {_fmt(min(wall) if wall else None)} | "
                + (str(sum(_wall_contact(r) for r in ok)) if wall else "–") + " |")
    return "\n".join(lines)


def render_runs(rows: Sequence[Mapping[str, Any]], plan: Sequence[Group] = GROUPS) -> str:
    """Per group and scenario: runs, failures, collisions, surfacings, medians of the main metrics."""
    lines = ["| runs | scenario | n | failed | collided | surfaced | min cl. (median, min) m | mean alt. (median) m "
             "| pitch rev. (median) | course fraction (median) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for group in plan:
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
        where = (f"{len(terrains)} profiles (`{group.terrains}`: "
                 + ", ".join(t.split("/", 1)[1] for t in terrains) + ")") if terrains else "their own terrains"
        lines.append(f"- `{group.name}`: {', '.join(group.scenarios)} × seeds "
                     f"{_seeds(group.seeds)} × {where}: {len(mine)} runs, {sim:.0f} simulated s"
                     + (", whole courses" if group.duration == "course" else ""))
    by_group = ", ".join(f"{name} {cpu:.0f}" for name, cpu in timing["cpu_s_by_group"].items())
    lines.append(f"\nThe last regeneration: {timing['runs']} runs, {timing['cpu_s']:.0f} CPU-seconds of runs "
                 f"({by_group}), {timing['wall_s']:.0f} s of wall time on {timing['workers']} worker processes "
                 f"— on {timing['workers']} idle cores about {timing['cpu_s'] / timing['workers'] / 60:.1f} "
                 "minutes; more when other work shares the cores.")
    per_seed = {g.name: timing["cpu_s_by_group"].get(g.name, 0.0) / len(g.seeds) for g in GROUPS if g.terrains}
    lines.append("\nOne more seed on the corpus subset: about " + " and ".join(
        f"{cpu:.0f} CPU-seconds ({name})" for name, cpu in per_seed.items())
        + f" — about {sum(per_seed.values()) / 2 / 60:.1f} minutes on 2 idle cores.")
    runs, cpu = full_plan_cost(rows, timing)
    lines.append(f"\nThe `--full` plan (every corpus profile × seeds 0–19, and the bundled groups as above): "
                 f"{runs} runs, about {cpu:.0f} CPU-seconds — on 2 idle cores about {cpu / 2 / 3600:.1f} "
                 "hours (estimated from this regeneration's CPU-seconds per metre of course, group by group).")
    return "\n".join(lines)


def full_plan_cost(rows: Sequence[Mapping[str, Any]], timing: Mapping[str, Any]) -> tuple[int, float]:
    """(runs, estimated CPU-seconds) of the `--full` plan: each corpus group's CPU-seconds per metre
    of course flown in the page's plan, times the metres of the full plan; the bundled groups as measured."""
    from aop.scenario import corpus

    runs, cpu = 0, 0.0
    for page, full in zip(GROUPS, FULL_GROUPS):
        spent = timing["cpu_s_by_group"].get(page.name, 0.0)
        per_plan = len(page.scenarios) * len(page.seeds)
        if page.terrains is None:
            runs += per_plan
            cpu += spent
            continue
        flown = sum(corpus.get(r["terrain"].split(":", 1)[1]).length_m for r in rows if r["group"] == page.name)
        metres = sum(p.length_m for p in corpus.select(full.terrains.split(":", 1)[1]))
        full_runs = len(full.scenarios) * len(full.seeds) * len(corpus.select(full.terrains.split(":", 1)[1]))
        runs += full_runs
        cpu += spent / flown * metres * len(full.scenarios) * len(full.seeds) if flown else 0.0
    return runs, cpu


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
            "claims-tank": render_claims(rows, "tank"), "reasons": render_reasons(rows),
            "bound": render_bound(rows),
            "measures": render_measures(rows), "runs": render_runs(rows), "seed1": render_bundled_seed(rows)}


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
    parser.add_argument("--full", action="store_true",
                        help="run every corpus profile × seeds 0-19 (hours): docs/data/experiments-full.csv "
                             "and the claims' rates on stdout; the page keeps its declared subset")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--limit", type=int, default=None, metavar="N",
                        help="with --full: run at most N of the runs not yet in docs/data/experiments-full.csv, "
                             "then stop (run again to go on)")
    args = parser.parse_args(argv)
    if args.limit is not None and args.limit < 1:
        parser.error(f"--limit must be a positive number of runs, got {args.limit}")
    if args.full and (args.check or args.render):
        parser.error("--full runs the full plan; it does not combine with --check or --render")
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
    workers = args.workers or os.cpu_count() or 1
    if args.full:
        return run_full(workers, args.limit)
    if args.limit is not None:
        parser.error("--limit pieces the --full plan; the page's plan is run whole")
    plan = GROUPS
    jobs = plans(plan)
    start = time.perf_counter()

    def progress(done: int, total: int) -> None:
        print(f"\r{done}/{total} runs, {time.perf_counter() - start:.0f} s", end="", file=sys.stderr, flush=True)

    rows, cpu = run_all(jobs, workers, progress)
    wall = time.perf_counter() - start
    print(file=sys.stderr)
    timing = {"runs": len(rows), "workers": workers, "wall_s": round(wall, 1), "cpu_s": round(sum(cpu), 1),
              "cpu_s_by_group": {g.name: round(sum(c for (name, _), c in zip(jobs, cpu) if name == g.name), 1)
                                 for g in plan}}
    failed = [r for r in rows if r["status"] != "ok"]
    DATA.parent.mkdir(parents=True, exist_ok=True)
    _write(DATA, rows_to_csv(rows))
    _write(TIMING, json.dumps(timing, indent=2) + "\n")
    _write(DOC, render_doc(DOC.read_text(encoding="utf-8"), read_rows(), timing))
    print(f"{len(rows)} runs ({len(failed)} failed) in {wall:.0f} s on {workers} workers: "
          f"{DATA.relative_to(ROOT)}, {DOC.relative_to(ROOT)}", file=sys.stderr)
    return 0


def rate_verdicts(rows: Sequence[Mapping[str, Any]]) -> list[tuple[Claim, str, int, int]]:
    """(claim, group, true outcomes, outcomes) of every claim held to an issue's rate bar."""
    return [(c, g, *rate(c, g, rows)) for c in CLAIMS for g in c.groups if c.expect.get(g) in ("rate", "rate-xfail")]


# ------------------------------------------------------------------------------------ --full, in pieces

FULL_PIECE_RUNS = 20          # runs per worker between two writes of the full CSV (an interrupt loses at most these)


def inputs_fingerprint() -> str:
    """The sha256 of everything a row depends on: the package's files (aop/, agents/, plants/: the
    code, the grammar, the bundled scenarios, the corpus) and this script. Runs are deterministic
    per seed, so a row of the full CSV written under the same fingerprint is the row a rerun gives."""
    digest = hashlib.sha256()
    files = sorted(p for folder in ("aop", "agents", "plants") for p in (ROOT / folder).rglob("*")
                   if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")
    for path in [*files, Path(__file__).resolve()]:
        digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _row_key(group: str, scenario: str, seed: int, terrain: str | None) -> tuple[str, str, int, str | None]:
    return group, scenario, seed, terrain


def collect_full(workers: int, limit: int | None = None) -> tuple[list[dict[str, Any]], int]:
    """The rows of the full plan in docs/data/experiments-full.csv after running what is missing
    (at most `limit` runs), and the plan's number of runs. Rows already in the CSV written under
    the same `inputs_fingerprint` are kept and not run again (other inputs start it over); the rest
    run in pieces of FULL_PIECE_RUNS per worker, the CSV (in the plan's order) and its timing
    written after each piece, so an interrupted or `--limit`ed run goes on where it stopped."""
    plan, jobs, key = FULL_GROUPS, plans(FULL_GROUPS), inputs_fingerprint()
    done: dict[tuple, dict[str, Any]] = {}
    timing: dict[str, Any] = {"runs": 0, "workers": workers, "wall_s": 0.0, "cpu_s": 0.0,
                              "cpu_s_by_group": {g.name: 0.0 for g in plan}, "inputs_sha256": key}
    if FULL_DATA.exists() and FULL_TIMING.exists():
        previous = read_timing(FULL_TIMING)
        if previous.get("inputs_sha256") == key:
            done = {_row_key(r["group"], r["scenario"], r["seed"], r["terrain"]): r for r in read_rows(FULL_DATA)}
            timing.update({k: previous[k] for k in ("wall_s", "cpu_s", "cpu_s_by_group") if k in previous})
            print(f"{FULL_DATA.name}: {len(done)} rows of these inputs kept", file=sys.stderr)
        else:
            print(f"{FULL_DATA.name} was written from other inputs: starting over", file=sys.stderr)
    order = [_row_key(g, s.name, s.seed, s.terrain) for g, s in jobs]
    pending = [job for job, k in zip(jobs, order) if k not in done]
    if limit is not None:
        pending = pending[:limit]
    start, piece = time.perf_counter(), FULL_PIECE_RUNS * workers
    FULL_DATA.parent.mkdir(parents=True, exist_ok=True)
    for first in range(0, len(pending), piece):
        chunk = pending[first:first + piece]

        def progress(n: int, total: int) -> None:
            print(f"\r{first + n}/{len(pending)} runs, {time.perf_counter() - start:.0f} s", end="",
                  file=sys.stderr, flush=True)

        began = time.perf_counter()
        rows, cpu = run_all(chunk, workers, progress)
        timing["wall_s"] = round(timing["wall_s"] + time.perf_counter() - began, 1)
        for (group, _), row, seconds in zip(chunk, rows, cpu):
            done[_row_key(group, row["scenario"], row["seed"], row["terrain"])] = row
            timing["cpu_s_by_group"][group] = round(timing["cpu_s_by_group"].get(group, 0.0) + seconds, 1)
        timing["cpu_s"] = round(sum(timing["cpu_s_by_group"].values()), 1)
        timing["runs"] = sum(k in done for k in order)
        _write(FULL_DATA, rows_to_csv([done[k] for k in order if k in done]))
        _write(FULL_TIMING, json.dumps(timing, indent=2) + "\n")
    if pending:
        print(file=sys.stderr)
    return [done[k] for k in order if k in done], len(jobs)


def run_full(workers: int, limit: int | None = None) -> int:
    """`--full`: `collect_full`, then the claims' tables on stdout once every run is done. Exit 0
    (every run done, every met rate bar still met), 1 (a bar fell or a run failed), 3 (runs still
    to do: run it again)."""
    plan = FULL_GROUPS
    rows, total = collect_full(workers, limit)
    if len(rows) < total:
        print(f"{len(rows)}/{total} runs of the full plan in {FULL_DATA.relative_to(ROOT)}: run "
              "python scripts/make_experiments.py --full again to go on", file=sys.stderr)
        return 3
    print("\n\n".join([render_claims(rows, "vehicle", plan), render_claims(rows, "tank", plan),
                       render_reasons(rows, plan), render_bound(rows, plan), render_measures(rows, plan),
                       render_runs(rows, plan)]))
    below = [f"{c.key} in {g}: {k}/{n}, the bar is {c.rate_bars[g]:.0%}" for c, g, k, n in rate_verdicts(rows)
             if c.expect[g] == "rate" and k < c.rate_bars[g] * n]
    for line in below:
        print(f"below its bar: {line}", file=sys.stderr)
    failed = [r for r in rows if r["status"] != "ok"]
    print(f"{len(rows)} runs ({len(failed)} failed): {FULL_DATA.relative_to(ROOT)}", file=sys.stderr)
    return 1 if below or failed else 0


if __name__ == "__main__":
    sys.exit(main())
