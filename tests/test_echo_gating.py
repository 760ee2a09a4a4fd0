"""Echoes that are not the bed: the range gate's geometry, the operator's classification, and the
sonar program's rejection in a running system (agents/sonar.aop, agents/sonar.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aop.agents.sonar import BED, SIDE, SURFACE, SonarEnvironment, classify
from aop.plants.sonar import SonarArray, SpecularMissModel, Transducer, ceiling_range
from aop.plants.terrain import Terrain
from aop.scenario import load
from aop.scenario.build import SonarData
from aop.scenario.runner import run_scenario

NEVER_MISS = SpecularMissModel(half_loss_incidence_deg=1000.0, width_deg=1.0)


def test_ceiling_range_is_the_steepest_climbing_ray_s_distance_to_the_plane():
    h, w = 10.0, math.radians(5.0)
    assert ceiling_range(h, math.pi, w) == pytest.approx(h)                        # straight up
    assert ceiling_range(h, math.radians(100.0), w) == pytest.approx(h / math.cos(math.radians(75.0)))
    assert ceiling_range(h, math.radians(90.0), w) == pytest.approx(h / math.sin(w))  # level: upper edge
    assert ceiling_range(h, -math.pi, w) == pytest.approx(h)                       # wrapped angles
    assert np.isinf(ceiling_range(h, 0.0, w))                                      # looking down
    assert np.isinf(ceiling_range(h, math.radians(80.0), w))                       # no ray climbs


def _ping(terrain: Terrain, z: float, pitch_deg: float, angles=(0.0, 30.0, 60.0, 90.0), max_range=50.0):
    """A noise-free ping of the sounder model, as the driver INFORMs it (estimate = truth)."""
    array = SonarArray(tuple(Transducer(f"b{i}", a, 5.0, max_range, 0.0) for i, a in enumerate(angles)), 7,
                       NEVER_MISS)
    pitch = math.radians(pitch_deg)
    reading = array.ping(terrain, (0.0, z), pitch, np.random.default_rng(0))
    return SonarData(0.0, tuple(reading.ranges.tolist()), tuple(bool(e) for e in reading.echo),
                     tuple(float(a) for a in angles), (max_range,) * len(angles), 0.0, z, pitch, 0.0, 0.0)


def _env(kind: str, ceiling: float | None, beams: int = 4) -> SonarEnvironment:
    return SonarEnvironment(kind, ceiling, np.radians([5.0] * beams), 0.05, math.radians(0.2), 0.05)


def test_a_pitched_up_forward_beam_hearing_the_sea_surface_is_classed_surface():
    sea = Terrain(np.array([-500.0, 500.0]), np.array([200.0, 200.0]), ceiling=0.0)
    data = _ping(sea, z=6.0, pitch_deg=15.0)
    assert data.echo[3] and data.ranges[3] < 50.0        # the sounder model does hear the surface
    classes, gates = classify(_env("surface", 0.0), data)
    assert classes == (BED, BED, BED, SURFACE)
    assert data.ranges[3] >= gates[3]
    assert all(math.isinf(g) for g in gates[:2])         # the downward beams can never meet it


def test_a_bed_echo_nearer_than_the_gate_stays_the_bed():
    # a block rising 12 m ahead: the forward echo comes from its face, short of the surface's range
    block = np.array([[12.0, 30.0], [20.0, 30.0], [20.0, 2.0], [12.0, 2.0]])
    sea = Terrain(np.array([-500.0, 500.0]), np.array([30.0, 30.0]), obstacles=(block,), ceiling=0.0)
    data = _ping(sea, z=6.0, pitch_deg=15.0)
    classes, gates = classify(_env("surface", 0.0), data)
    assert data.ranges[3] == pytest.approx(12.0, abs=0.5) and data.ranges[3] < gates[3]
    assert classes[3] == BED


def test_the_tank_s_far_side_heard_by_the_upward_beam_is_classed_side():
    tank = Terrain(np.array([-50.0, 50.0]), np.array([10.0, 10.0]), ceiling=0.0, ceiling_solid=True)
    data = _ping(tank, z=7.0, pitch_deg=0.0, angles=(90.0, 0.0, 180.0), max_range=20.0)
    classes, _ = classify(_env("solid", 0.0, beams=3), data)
    assert data.echo[2] and data.ranges[2] == pytest.approx(7.0, abs=0.05)
    assert classes == (BED, BED, SIDE)


def test_without_a_known_ceiling_nothing_is_rejected():
    sea = Terrain(np.array([-500.0, 500.0]), np.array([200.0, 200.0]), ceiling=0.0)
    data = _ping(sea, z=6.0, pitch_deg=15.0)
    assert classify(_env("surface", None), data)[0] == (BED,) * 4
    assert classify(None, data)[0] == (BED,) * 4


def test_the_sonar_program_passes_the_far_side_on_as_no_echo_and_the_map_keeps_it_out(tmp_path):
    """Tank test 4's upward sounder (configuration 1) always hears the tank's far side: the plant's
    ping keeps the echo, the data the operator INFORMs to the pilot and the mapper have none there,
    and the mapper's grid holds no occupied cell at the side (eq. 20 would mark its arc there)."""
    scenario = load("tank-test4").with_overrides({"duration_s": 3.0})
    path = tmp_path / "t.jsonl"
    result = run_scenario(scenario, trace_path=path)
    events = [json.loads(line) for line in path.read_text().splitlines()]
    sends = [e["msg"] for e in events if e["kind"] == "send"]
    pings = [m["content"][1] for m in sends if m["to"] == "sonar"]
    passed = [m["content"][1] for m in sends if m["from"] == "sonar" and isinstance(m["content"][1], dict)]
    up = list(scenario.sonar.beams_deg).index(180.0)
    down = list(scenario.sonar.beams_deg).index(0.0)
    assert pings and all(p["echo"][up] for p in pings)
    assert passed and not any(d["echo"][up] for d in passed)
    assert all(d["echo"][down] for d in passed)              # the bed's echoes go through
    side = [e["value"] for e in events if e["kind"] == "belief" and e.get("fact") == "echoes.side"]
    assert side and side[-1] == 1.0
    grid = result.built.environments["mapper"].grid
    rows = np.nonzero((grid.states() == 2).any(axis=1))[0]
    _, z_top = grid.center_of(rows.min(), 0)
    assert rows.size and z_top > 1.0                         # nothing mapped at the side (z = 0)
