"""The paper's claims (de Barros, Maeda, Miyajima 1995; Figs. 5, 8 and §7) as rates over seeds and
terrains: scripts/make_experiments.py defines each claim (CLAIMS), measures it over its sweeps and
writes docs/experiments.md's tables from docs/data/experiments.csv.

The default run checks every claim on a fixed subset of the page's plan (the script's FAST_GROUPS:
seeds 0 and 1 of the bundled scenarios, of one steep vehicle profile and of one tank course with
walls, 48 runs) against what the script says the tests hold it to: every outcome true, at least the
count bar, at least the issue's rate bar, or a strict expected failure; and that the committed
tables are those the committed rows give. The slow run (`-m slow`) reruns the page's plan for its
rates, a subset of it to compare with the committed rows exactly (runs are deterministic per seed),
and the `--full` plan (every corpus profile, hours) for the rate bars.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import pytest

from aop.agents import guidance
from aop.scenario import bundled_names, load
from aop.scenario.runner import run_scenario

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("make_experiments", ROOT / "scripts" / "make_experiments.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_experiments"] = module     # the pool's workers unpickle its functions by name
    spec.loader.exec_module(module)
    return module


mx = _script()
TANK = mx.TANK
GROUP_NAMES = {g.name for g in mx.GROUPS}


@lru_cache(maxsize=1)
def fast_rows() -> tuple[dict, ...]:
    """The fast subset (FAST_GROUPS): the rows the script writes for those runs."""
    rows, _ = mx.run_all(mx.plans(mx.FAST_GROUPS), workers=2)
    return tuple(rows)


def claim_cases(groups, fast: bool):
    """(claim, group) cases; an xfail claim, a rate bar not met today (unless a count bar holds it on
    the fast subset), or on the fast subset a count bar of 0 there: a strict xfail."""
    cases = []
    for claim in mx.CLAIMS:
        for group in claim.groups:
            if group not in groups or (fast and (claim.key, group) in mx.FAST_NOT_APPLICABLE):
                continue
            expect, marks = claim.expect.get(group), ()
            if expect == "xfail":
                marks = pytest.mark.xfail(strict=True, reason=f"not reproduced: {claim.reason}")
            elif fast and claim.fast_bars.get(group) == 0:
                marks = pytest.mark.xfail(strict=True, reason="holds on some outcomes of the page's plan, on "
                                          "none of the fast subset (docs/experiments.md)")
            elif expect == "rate-xfail" and not (fast and group in claim.fast_bars):
                marks = pytest.mark.xfail(strict=True, reason=f"below the issue's bar "
                                          f"({claim.rate_bars[group]:.0%} of outcomes): {claim.reason}")
            cases.append(pytest.param(claim.key, group, marks=marks, id=f"{claim.key}-{group}"))
    return cases


def check(claim, group: str, got: list[bool], fast: bool) -> None:
    """The claim's outcomes against what the tests hold it to (docs/experiments.md)."""
    assert got, f"{claim.key} has no outcome in {group}"
    expect, k, n = claim.expect.get(group), sum(got), len(got)
    count = (claim.fast_bars if fast else claim.bars).get(group)
    if expect == "bar" and count:
        assert k >= count, f"{claim.key} in {group}: {k}/{n}, the bar is {count}"
    elif expect in ("rate", "rate-xfail") and fast and count:
        assert k >= count, f"{claim.key} in {group}: {k}/{n} on the fast subset, its bar is {count}"
    elif expect in ("rate", "rate-xfail"):
        bar = claim.rate_bars[group]
        assert k >= bar * n, f"{claim.key} in {group}: {k}/{n}, the issue's bar is {bar:.0%}"
    else:   # it holds on every outcome (for an xfail: the paper's claim, expected to fail)
        assert all(got), f"{claim.key} in {group}: {k}/{n}"


# ------------------------------------------------------------------------------ the claims, fast

@pytest.mark.parametrize("key, group", claim_cases(GROUP_NAMES, fast=True))
def test_claim_on_the_fast_subset(key, group):
    claim = mx.CLAIM[key]
    check(claim, group, mx.outcomes(claim, group, fast_rows()), fast=True)


def test_every_claim_says_how_it_is_held():
    for claim in mx.CLAIMS:
        for group in claim.groups:
            expect = claim.expect.get(group, "holds")
            assert expect in ("holds", "bar", "xfail", "rate", "rate-xfail"), (claim.key, group)
            if expect == "bar":
                assert group in claim.bars, (claim.key, group)
                if (claim.key, group) not in mx.FAST_NOT_APPLICABLE:
                    assert group in claim.fast_bars, (claim.key, group)
            if expect in ("rate", "rate-xfail"):
                assert 0.0 < claim.rate_bars[group] <= 1.0, (claim.key, group)
            if expect in ("xfail", "rate-xfail"):
                assert claim.reason, claim.key


def test_the_fast_subset_is_part_of_the_pages_plan():
    page = {(g, s.name, s.seed, s.terrain) for g, s in mx.plans()}
    assert {(g, s.name, s.seed, s.terrain) for g, s in mx.plans(mx.FAST_GROUPS)} <= page


def test_the_path_measures_of_a_surfacing_run_and_of_a_tank_wall():
    """deep_surface_time_s counts only the time at the surface over bed deeper than 2·z0, and
    wall_clearance_m is the distance to a wall, not to the bed (constructed paths)."""
    import numpy as np

    from aop.plants.terrain import Terrain

    sea = Terrain(np.array([0.0, 50.0, 100.0]), np.array([15.0, 15.0, 60.0])).with_ceiling(0.0)
    t = np.arange(0.0, 10.0, 1.0)
    x = np.linspace(0.0, 90.0, 10)             # x = 0..40 over 15 m of bed, 50..90 over deeper
    z = np.zeros(10)                           # at the surface the whole run
    # bed deeper than 20 m from x = 60 on: the intervals starting at x = 60, 70, 80 (x = 90 is the end)
    assert mx.deep_surface_time(sea, t, x, z, z0=10.0) == pytest.approx(3.0)
    assert mx.deep_surface_time(sea, t, x, z + 1.0, z0=10.0) == 0.0            # below the surface
    assert mx.wall_clearance(sea, x, z) is None                                # no tank
    tank = Terrain(np.array([0.0, 10.0, 10.01, 20.0]), np.array([10.0, 10.0, 6.0, 6.0])).with_ceiling(0.0, solid=True)
    xs, zs = np.array([5.0, 9.0]), np.array([8.0, 8.0])
    assert mx.wall_clearance(tank, xs, zs) == pytest.approx(1.0, abs=0.01)     # the step's side, 1 m ahead
    assert mx.wall_clearance(tank, np.array([15.0]), np.array([1.5])) == pytest.approx(1.5)   # the far side


def test_the_feasibility_bound_of_a_run():
    """feasibility_bound: over a flat bed the bound holds z0 (p50 = p95 = z0, no climb); a 28 m wall
    asks for a climb of 28 m / tan 30° ahead of it, longer than the 25 m collision limit; a terrain
    with obstacle polygons (the bundled tank's plate) has no bound (the bound follows the profile)."""
    import math

    import numpy as np

    from aop.plants.terrain import Terrain

    x = np.linspace(0.0, 400.0, 4001)
    flat = Terrain(np.array([0.0, 500.0]), np.array([60.0, 60.0])).with_ceiling(0.0)
    got = mx.feasibility_bound(flat, x, 10.0, math.radians(30.0))
    assert got == {"bound_altitude_p50_m": pytest.approx(10.0), "bound_altitude_p95_m": pytest.approx(10.0),
                   "bound_climb_m": 0.0}
    wall = Terrain(np.array([0.0, 150.0, 151.0, 500.0]), np.array([70.0, 70.0, 42.0, 42.0])).with_ceiling(0.0)
    climb = mx.feasibility_bound(wall, x, 10.0, math.radians(30.0))["bound_climb_m"]
    assert climb == pytest.approx(28.0 / math.tan(math.radians(30.0)), abs=1.0)   # to within the wall's 1 m run
    assert climb > mx.COLLISION_SIM_M
    plate = Terrain(np.array([0.0, 10.0]), np.array([5.0, 5.0]), obstacles=(np.array([[4.0, 5.0], [5.0, 3.0], [6.0, 5.0]]),))
    assert mx.feasibility_bound(plate, x[:100], 3.0, math.radians(30.0)) == dict.fromkeys(mx.BOUND_COLUMNS)


def test_every_false_outcome_of_a_claim_with_reasons_has_one_on_the_fast_subset():
    """Each claim with `why` names one reason per false outcome (issue 17: the reason wherever it
    fails), and none where it holds: the counts match the claim's own outcomes."""
    rows = fast_rows()
    for claim in mx.CLAIMS:
        if claim.why is None:
            continue
        for group in claim.groups:
            for (_, terrain), unit in mx.units(rows, group):
                false = sum(o is False for o in claim.check(unit, terrain, group))
                reasons = [w for w in claim.why(unit, terrain, group) if w is not None]
                assert len(reasons) == false, (claim.key, group, terrain, reasons)
                assert not any("predate" in w for w in reasons), (claim.key, reasons)   # fresh rows have the bound


def test_a_pair_where_the_cooperative_layer_never_acted_is_a_tie():
    """Both runs ≥ 0.95 z0 of clearance and the cooperative one in q0 only: the clearance and the
    reversal comparisons call it a tie; once the cooperative run left q0 they do not."""
    base = {"status": "ok", "collided": False, "sim_time_s": 479.0, "pitch_reversals": 19,
            "state_time_s.q0": 479.0, "state_time_s.q1": 0.0, "state_time_s.q2": 0.0, "state_time_s.q3": 0.0}
    coop, pursuit = {**base, "min_clearance_m": 9.9}, {**base, "min_clearance_m": 9.9}
    tf1 = {**base, "min_clearance_m": 9.0, "pitch_reversals": 40}
    unit = {"sim-steep-tf1": tf1, "sim-steep-pursuit": pursuit, "sim-steep-cooperative": coop}
    terrain = "corpus:vehicle/shelf_break-1"
    for key in ("coop-clearance-vs-pursuit", "flutter-reduced"):
        claim = mx.CLAIM[key]
        assert claim.check(unit, terrain, "corpus-vehicle") == [False]
        assert claim.why(unit, terrain, "corpus-vehicle")[0].startswith("a tie")
    acted = {**coop, "state_time_s.q0": 400.0, "state_time_s.q3": 79.0}
    unit["sim-steep-cooperative"] = acted
    assert not mx.CLAIM["coop-clearance-vs-pursuit"].why(unit, terrain, "corpus-vehicle")[0].startswith("a tie")


def test_the_altitude_reasons_tell_an_infeasible_bed_from_a_high_flight():
    row = {"status": "ok", "altitude_p50_m": 18.0, "altitude_p95_m": 40.0, "bound_altitude_p50_m": 10.0,
           "bound_altitude_p95_m": 25.0, "bound_climb_m": 50.0, "collided": True}
    unit = {"sim-steep-cooperative": row}
    p50, p95 = mx.CLAIM["coop-altitude-p50"], mx.CLAIM["coop-altitude-p95"]
    assert p50.why(unit, None, "corpus-vehicle") == ["the run flew higher than the bound: its p50 above the "
                                                     "bound's by 0.25–1 z0"]
    assert p95.why(unit, None, "corpus-vehicle") == ["infeasible: the bound's p95 ≥ 2 z0"]
    assert p95.feasible(unit, None, "corpus-vehicle") == [None]              # not counted where infeasible
    assert p50.feasible(unit, None, "corpus-vehicle") == [False]
    assert "begun farther ahead than the 25 m" in mx.CLAIM["coop-no-collision"].why(unit, None, "corpus-vehicle")[0]


def test_an_older_csv_without_the_bound_columns_reads_them_as_none(tmp_path):
    """The committed CSV may predate a path measure: its column reads as None, the rest as written."""
    import csv

    rows = mx.read_rows()[:3]
    old = [c for c in mx.COLUMNS if c not in mx.BOUND_COLUMNS]
    lines = list(csv.reader(mx.rows_to_csv(rows).splitlines()))
    keep = [lines[0].index(c) for c in old]
    path = tmp_path / "old.csv"
    with open(path, "w", newline="", encoding="utf-8") as f:
        csv.writer(f, lineterminator="\n").writerows([[line[i] for i in keep] for line in lines])
    back = mx.read_rows(path)
    assert all(r[c] is None for r in back for c in mx.BOUND_COLUMNS)
    assert [{c: r[c] for c in old} for r in back] == [{c: r[c] for c in old} for r in rows]


@pytest.mark.parametrize("name", TANK)
def test_tank_runs_stay_inside_the_tank(name):
    """The tank's far side (z = 0) is a wall (a solid ceiling): no run reaches or passes it."""
    for row in fast_rows():
        if row["scenario"] == name and row["group"] == "tank":
            assert row["status"] == "ok" and not row["collided"]
            assert row["shallowest_m"] > 0.5


# ------------------------------------------------------------------------- the committed tables

def test_the_committed_tables_are_those_of_the_committed_rows():
    """docs/experiments.md's generated blocks, rendered again from docs/data/, byte for byte (run
    `python scripts/make_experiments.py --render` after editing the page's prose or the claims)."""
    text = mx.DOC.read_text(encoding="utf-8")
    assert mx.render_doc(text, mx.read_rows(), mx.read_timing()) == text


def test_the_sweep_example_of_docs_sweeps_is_that_of_its_committed_rows():
    """docs/sweeps.md's example table is what `aop sweep --table` prints for docs/data/sweep-example.csv
    (scripts/make_sweep_example.py runs the sweep and writes both)."""
    spec = importlib.util.spec_from_file_location("make_sweep_example", ROOT / "scripts" / "make_sweep_example.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    text = example.DOC.read_text(encoding="utf-8")
    rows, timing = example.read()
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)
    assert example.render_doc(text, rows, timing) == text


def test_the_committed_rows_are_the_plan_of_the_script():
    """One row per run of the script's plan, in its order, every run finished."""
    rows = mx.read_rows()
    planned = [(group, spec.name, spec.seed, spec.terrain) for group, spec in mx.plans()]
    assert [(r["group"], r["scenario"], r["seed"], r["terrain"]) for r in rows] == planned
    assert all(r["status"] == "ok" for r in rows)


def test_the_full_plan_resumes_where_it_stopped(tmp_path, monkeypatch):
    """`--full` in pieces: `--limit` runs part of the plan and says so (exit 3); the next call runs
    only what is missing and keeps the rows it had, in the plan's order; other inputs start it over."""
    plan = [replace(mx.GROUP["sim"], scenarios=["sim-steep-pursuit", "sim-steep-cooperative"], seeds=(0, 1),
                    duration=1.0)]
    ran: list[tuple[str, int]] = []

    def in_process(jobs, workers, progress=None):      # the pool is the page's (fast_rows); this counts runs
        ran.extend((spec.name, spec.seed) for _, spec in jobs)
        return [mx.measure(job) for job in jobs], [0.5] * len(jobs)

    monkeypatch.setattr(mx, "FULL_GROUPS", plan)
    monkeypatch.setattr(mx, "FULL_DATA", tmp_path / "full.csv")
    monkeypatch.setattr(mx, "FULL_TIMING", tmp_path / "full-timing.json")
    monkeypatch.setattr(mx, "run_all", in_process)
    monkeypatch.setattr(mx, "FULL_PIECE_RUNS", 1)        # a write after every run
    rows, total = mx.collect_full(workers=1, limit=3)
    assert (len(rows), total, len(ran)) == (3, 4, 3)
    assert mx.read_rows(mx.FULL_DATA) == rows
    rows, total = mx.collect_full(workers=1)
    assert len(ran) == 4 and len(rows) == total == 4
    assert [(r["scenario"], r["seed"]) for r in rows] == [(s.name, s.seed) for _, s in mx.plans(plan)]
    assert mx.read_timing(mx.FULL_TIMING)["cpu_s"] == 2.0 and mx.read_timing(mx.FULL_TIMING)["runs"] == 4
    assert mx.collect_full(workers=1)[0] == rows and len(ran) == 4        # nothing left to run
    monkeypatch.setattr(mx, "inputs_fingerprint", lambda: "other inputs")
    assert len(mx.collect_full(workers=1, limit=1)[0]) == 1 and len(ran) == 5


def test_the_csv_reads_back_what_was_written(tmp_path):
    short = replace(mx.GROUP["tank"], scenarios=["tank-test4"], seeds=(3,))
    (group, spec), = mx.plans([short])
    row = mx.measure((group, replace(spec, base={"duration_s": 20.0})))
    assert row["status"] == "ok" and row["deepest_m"] > row["shallowest_m"] > 0.0
    path = tmp_path / "rows.csv"
    path.write_text(mx.rows_to_csv([row]), encoding="utf-8")
    assert path.read_text(encoding="utf-8").splitlines()[0].split(",") == mx.COLUMNS
    assert mx.read_rows(path) == [mx.normalise(row)] == [row]


# ------------------------------------------------------------------------------ the claims, slow

@lru_cache(maxsize=1)
def full_rows() -> tuple[dict, ...]:
    rows, _ = mx.run_all(mx.plans(), workers=None)
    return tuple(rows)


@pytest.mark.slow
@pytest.mark.parametrize("key, group", claim_cases(GROUP_NAMES, fast=False))
def test_claim_full_rate(key, group):
    claim = mx.CLAIM[key]
    check(claim, group, mx.outcomes(claim, group, full_rows()), fast=False)


@lru_cache(maxsize=1)
def full_plan_rows() -> tuple[dict, ...]:
    """The `--full` plan's rows: those docs/data/experiments-full.csv already holds for these inputs
    (`python scripts/make_experiments.py --full [--limit N]`, run in pieces), the rest run now."""
    import os

    rows, total = mx.collect_full(workers=os.cpu_count() or 1)
    assert len(rows) == total
    return tuple(rows)


def _rate_cases():
    return [case for case in claim_cases(GROUP_NAMES, fast=False)
            if mx.CLAIM[case.values[0]].expect.get(case.values[1]) in ("rate", "rate-xfail")]


@pytest.mark.slow
@pytest.mark.parametrize("key, group", _rate_cases())
def test_claim_rate_bar_on_the_full_plan(key, group):
    """`--full`: every corpus profile × seeds 0-19 (hours on two cores, docs/experiments.md): the
    issue's rate bars over all of it."""
    claim = mx.CLAIM[key]
    check(claim, group, mx.outcomes(claim, group, full_plan_rows()), fast=False)


@pytest.mark.slow
def test_a_rerun_gives_the_committed_rows():
    """Every 12th run of the plan (bundled and corpus), run again: the committed row exactly, on the
    columns the committed CSV holds (a path measure added since it was written is compared after
    the next regeneration)."""
    committed = mx.read_rows()
    with open(mx.DATA, encoding="utf-8") as f:
        held = f.readline().strip().split(",")
    jobs = mx.plans()
    picked = list(range(0, len(jobs), 12))
    fresh, _ = mx.run_all([jobs[i] for i in picked], workers=None)
    for i, row in zip(picked, fresh):
        got = {c: v for c, v in mx.normalise(row).items() if c in held}
        assert got == {c: committed[i][c] for c in held}, (i, jobs[i][1].name, jobs[i][1].seed, jobs[i][1].terrain)


# --------------------------------------------------------------------------- one source of truth

@pytest.mark.parametrize("name", [n for n in bundled_names() if n.startswith("sim-")])
def test_simulations_fly_the_derived_guidance_constants(name):
    """The AOP pilot's laws carry guidance.simulation()'s λ, k, K_P, K_D, limits (docs/guidance.md)."""
    laws = run_scenario(load(name).with_overrides({"duration_s": 0.5})).built.pilot.laws
    params, derived = laws.params, guidance.simulation()
    for field in ("z0", "preview", "k_below", "kp", "kd", "survey_range", "collision_range"):
        assert getattr(params, field) == pytest.approx(getattr(derived, field)), field
    assert params.max_pitch_step == pytest.approx(derived.max_pitch_step, rel=1e-5)
    assert laws.speed == 1.0   # the surge speed (m/s) the constants were derived at


@pytest.mark.parametrize("name", TANK)
def test_tank_tests_fly_the_derived_guidance_constants(name):
    params = run_scenario(load(name).with_overrides({"duration_s": 0.5})).built.pilot.laws.params
    derived = guidance.tank()
    for field in ("z0", "preview", "k_below", "kp", "kd"):
        assert getattr(params, field) == pytest.approx(getattr(derived, field)), field


def test_the_claims_use_the_scenarios_reference_altitudes():
    assert load("sim-steep-cooperative").guidance.z0_m == mx.Z0_SIM
    assert load("tank-test4").guidance.z0_m == mx.Z0_TANK


# ------------------------------------------------------------------ test 7: the survey's mechanism

def test_tank_test7_survey_ends_when_enough_free_space_is_reported():
    """§7: "the search for free spaces is activated and finishes as soon as enough free spaces are
    found", and the beam "returns to the original direction after enough free space is reported by
    the mapper": the first survey (q1) ends by input 2 on the mapper's report of free space (z0
    over the reference), the beam is back at 90° within a few samples, and the survey is short —
    shorter than test 8's, whose fixed beams never see over the hill. On the scenario's own seed."""

    events = run_scenario(load("tank-test7"), keep_trace=True).trace.events
    pilot = [e for e in events if e["kind"] == "pilot"]
    first = next(i for i, e in enumerate(pilot) if e["state"] == "q1")
    end = next(i for i in range(first, len(pilot)) if pilot[i]["state"] != "q1")
    assert pilot[end]["symbol"] == 2 and pilot[end]["mapper_free"] is True
    pings = [e["msg"]["content"][1] for e in events
             if e["kind"] == "send" and e["msg"]["from"] == "plant"]
    steered = [p["mount_deg"][1] for p in pings if pilot[first]["t"] <= p["time"] <= pilot[end]["t"] + 2.0]
    assert max(steered) > 95.0                    # the beam did turn up over the obstacle
    after = [p["mount_deg"][1] for p in pings if pilot[end]["t"] + 2.0 < p["time"] < pilot[end]["t"] + 4.0]
    assert after and all(abs(a - 90.0) < 1.0 for a in after)
    rows = {r["scenario"]: r for r in fast_rows() if r["seed"] == 1 and r["group"] == "tank"}
    assert rows["tank-test7"]["state_time_s.q1"] < rows["tank-test8"]["state_time_s.q1"]


def test_the_pages_corpus_subset_is_one_profile_of_every_kind():
    """Nothing picked by its outcome: the page's corpus groups fly the first profile of each kind the
    corpus manifest holds, at each scale."""
    from aop.scenario import corpus

    for name, scale in (("corpus-vehicle", "vehicle"), ("corpus-tank", "tank")):
        terrains = {spec.terrain for group, spec in mx.plans([mx.GROUP[name]])}
        profiles = [corpus.get(t.split(":", 1)[1]) for t in terrains]
        kinds = {p.kind for p in corpus.profiles() if p.scale == scale}
        assert sorted(p.kind for p in profiles) == sorted(kinds)
        assert {p.seed for p in profiles} == {1}
