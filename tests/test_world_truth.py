"""The world tells the truth (issue 13): for tf1, pursuit and cooperative guidance, on the bundled
steep bed, on a shoal that forces the vehicle to the surface, on a tank course read from CSV and on
the terrain corpus, the summary's keys are recomputed here from the run's own samples, the trace's
samples are those samples, no sample lies above the sea surface or inside a wall, and the keys never
contradict each other. The default run flies a few corpus profiles for a short time; the slow run
(`-m slow`) flies every profile of the corpus to its end under each law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.scenario import corpus, load
from aop.scenario.metrics import contradictions
from aop.scenario.runner import run_scenario

# A shoal 8 m deep: a vehicle asked to fly 10 m above the bed cannot, and must meet the surface.
SHOAL = "x,depth\n0,20\n80,20\n120,8\n160,8\n200,20\n300,20\n"
# A tank-scale course from CSV with a hill reaching 1.5 m from the tank's far side (z = 0): a
# carriage at 3 m above the bed is driven at the wall, which must stop it as a collision.
TANK_HILL = "x,depth\n0,10\n8,10\n12,1.5\n16,1.5\n20,10\n30,10\n"

# The laws under test at each scale: (scenario, guidance.mode override or None). The tank has no
# pursuit scenario; tank-test1's tf1 setting flown with the pursuit law stands for it.
LAWS = {"vehicle": [("sim-steep-tf1", None), ("sim-steep-pursuit", None), ("sim-steep-cooperative", None)],
        "tank": [("tank-test1", None), ("tank-test1", "pursuit"), ("tank-test4", None)]}

# (scenario, terrain: None for its own, CSV text, or a corpus reference; duration; guidance mode)
CASES = [
    ("sim-steep-tf1", None, 150.0, None),
    ("sim-steep-pursuit", None, 150.0, None),
    ("sim-steep-cooperative", None, 150.0, None),
    ("sim-steep-tf1", SHOAL, "course", None),
    ("sim-steep-pursuit", SHOAL, "course", None),
    ("sim-steep-cooperative", SHOAL, "course", None),
    ("tank-test1", TANK_HILL, "course", None),
    # A few corpus profiles, briefly: a cliff, a shelf climbed onto, tank walls and tank hills.
    ("sim-steep-cooperative", "corpus:vehicle/escarpment-1", 200.0, None),
    ("sim-steep-pursuit", "corpus:vehicle/shelf_break-2", 200.0, None),
    ("sim-steep-tf1", "corpus:vehicle/stairs-1", 200.0, None),
    ("tank-test4", "corpus:tank/tank_walls-1", "course", None),
    ("tank-test1", "corpus:tank/tank_hills-1", 60.0, "pursuit"),
]

# Every profile of the corpus under each law of its scale, flown to its end (slow).
CORPUS_CASES = [(name, f"corpus:{profile.name}", "course", mode)
                for profile in corpus.profiles() for name, mode in LAWS[profile.scale]]


def fly(case, folder):
    """(scenario, result with its trace) of one case."""
    name, terrain, duration, mode = case
    overrides = {"duration_s": duration}
    if mode is not None:
        overrides["guidance.mode"] = mode
    if terrain is not None and corpus.is_reference(terrain):
        overrides["terrain.csv"] = str(corpus.resolve(terrain))
    elif terrain is not None:
        path = folder / f"{abs(hash(terrain))}.csv"
        path.write_text(terrain)
        overrides["terrain.csv"] = str(path)
    scenario = load(name).with_overrides(overrides)
    return scenario, run_scenario(scenario, keep_trace=True)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("terrains")
    return {case: fly(case, folder) for case in CASES}


def case_id(case):
    name, terrain, _, mode = case
    where = ("bundled" if terrain is None else terrain[len("corpus:"):] if corpus.is_reference(terrain)
             else "shoal" if terrain is SHOAL else "tankhill")
    return f"{name}{'-' + mode if mode else ''}-{where}"


def case_ids():
    return [case_id(case) for case in CASES]


@pytest.mark.parametrize("case", CASES, ids=case_ids())
def test_summary_keys_recomputed_from_the_samples(runs, case):
    check_summary(*runs[case])


@pytest.mark.parametrize("case", CASES, ids=case_ids())
def test_the_trace_holds_the_same_world(runs, case):
    check_trace(*runs[case])


@pytest.mark.slow
@pytest.mark.parametrize("case", CORPUS_CASES, ids=[case_id(c) for c in CORPUS_CASES])
def test_every_corpus_profile_under_every_law_tells_the_truth(case, tmp_path):
    scenario, result = fly(case, tmp_path)
    check_summary(scenario, result)
    check_trace(scenario, result)
    assert result.summary["collided"] or result.summary["course_fraction"] > 0.9   # flown to its end


def check_summary(scenario, result):
    """The summary's keys, recomputed from the run's true samples, and the world's bounds."""
    s, traj, terrain = result.summary, result.trajectory, result.built.terrain
    t, x, z, pitch = traj["t"], traj["x"], traj["z"], traj["pitch"]
    hull = scenario.plant.hull_radius_m
    surface = terrain.ceiling if not terrain.ceiling_solid else None

    # no sample above the sea surface, none inside the bed, an obstacle or a wall
    if surface is not None:
        assert z.min() >= surface
    assert not terrain.is_solid(x, z).any()

    held = z <= surface if surface is not None else np.zeros(z.shape, bool)
    assert s["surfaced"] == bool(held.any())
    assert s["surface_time_s"] == pytest.approx(float(np.diff(t)[held[:-1]].sum()), abs=1e-9)
    altitude = terrain.altitude(x, z)
    water = ~held & (altitude > 0)
    assert [s["altitude_p05_m"], s["altitude_p50_m"], s["altitude_p95_m"]] == pytest.approx(
        np.percentile(altitude[water], [5, 50, 95]).tolist(), abs=1e-12)
    assert s["max_pitch_deg"] == pytest.approx(math.degrees(np.abs(pitch).max()), abs=1e-12)
    first, last = terrain.profile_x[0], terrain.profile_x[-1]
    covered = (min(x.max(), last) - max(x.min(), first)) / (last - first)
    assert s["course_fraction"] == pytest.approx(covered, abs=1e-12)
    clearance = terrain.clearance(x, z)
    assert s["min_clearance_m"] == pytest.approx(clearance.min(), abs=1e-12)
    assert s["collided"] == bool((clearance <= hull).any())
    assert contradictions(s, hull_radius_m=hull, max_pitch_deg_limit=90.0,
                          course_length_m=last - first) == []


def check_trace(scenario, result):
    """The trace's samples are the plant's states, inside the world; its surface events add up."""
    s, traj, terrain = result.summary, result.trajectory, result.built.terrain
    events = result.trace.events
    samples = [e for e in events if e["kind"] == "sample"]
    assert len(samples) > 10
    index = np.searchsorted(traj["t"], [e["t"] for e in samples] , side="right") - 1
    for event, i in zip(samples, index):   # each traced sample is the plant's state at its time
        assert (event["x"], event["z"]) == pytest.approx((traj["x"][i], traj["z"][i]), abs=2e-6)
    sx = np.array([e["x"] for e in samples])
    sz = np.array([e["z"] for e in samples])
    assert not terrain.is_solid(sx, sz).any()
    if not terrain.ceiling_solid:
        assert sz.min() >= terrain.ceiling
    assert max(abs(e["pitch_deg"]) for e in samples) <= s["max_pitch_deg"] + 1e-5
    # the surface events alternate reached / left and add up to the summary's time at the surface
    surfacing = [e for e in events if e["kind"] == "surface"]
    assert [e["change"] for e in surfacing] == ["reached", "left"] * (len(surfacing) // 2) + \
        ["reached"] * (len(surfacing) % 2)
    arrivals = [e["time"] for e in surfacing if e["change"] == "reached"]
    departures = [e["time"] for e in surfacing if e["change"] == "left"] + [s["sim_time_s"]]
    assert sum(b - a for a, b in zip(arrivals, departures)) == pytest.approx(s["surface_time_s"], abs=1e-5)
    assert s["surfaced"] == bool(surfacing)


def test_the_shoal_makes_every_law_surface_and_reports_it(runs):
    for name in ("sim-steep-tf1", "sim-steep-pursuit", "sim-steep-cooperative"):
        _, result = runs[(name, SHOAL, "course", None)]
        s = result.summary
        assert s["surfaced"] and s["surface_time_s"] > 10.0
        assert result.trajectory["z"].min() == 0.0          # at the surface, never above it
        assert s["course_fraction"] > 0.9                   # the course was flown to its end


def test_a_csv_tank_course_keeps_the_walls(runs):
    _, result = runs[("tank-test1", TANK_HILL, "course", None)]
    s, terrain = result.summary, result.built.terrain
    assert terrain.ceiling_solid and terrain.ceiling == 0.0
    assert s["collided"] and not s["surfaced"]
    assert s["min_clearance_m"] <= 0.3
    assert result.trajectory["z"].min() > 0.0               # stopped at the wall, not through it
