"""Running scenarios: determinism, the trace hash, overrides, outputs, collisions, every bundled one."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from aop.scenario import bundled_names, load
from aop.scenario.runner import SUMMARY_KEYS, TRACE_KINDS, run_scenario


def short(name: str, seconds: float = 8.0, **overrides):
    return load(name).with_overrides({"duration_s": seconds, **overrides})


def test_same_seed_gives_byte_identical_traces_and_the_hash_is_the_files(tmp_path):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    ra = run_scenario(short("sim-steep-cooperative", 12), trace_path=a)
    rb = run_scenario(short("sim-steep-cooperative", 12), trace_path=b)
    assert a.read_bytes() == b.read_bytes() and a.stat().st_size > 0
    assert ra.summary["trace_sha256"] == hashlib.sha256(a.read_bytes()).hexdigest()
    assert rb.summary["trace_sha256"] == ra.summary["trace_sha256"]


def test_hash_is_computed_without_a_trace_file():
    with_file = run_scenario(short("tank-test5", 6))
    assert with_file.summary["trace_sha256"] == run_scenario(short("tank-test5", 6)).summary["trace_sha256"]


def test_different_seeds_give_different_traces():
    one = run_scenario(short("tank-test4", 6, seed=1)).summary["trace_sha256"]
    two = run_scenario(short("tank-test4", 6, seed=2)).summary["trace_sha256"]
    assert one != two


def test_summary_has_every_design_key_and_is_json(tmp_path):
    path = tmp_path / "s.json"
    result = run_scenario(short("tank-test6", 5), summary_path=path)
    data = json.loads(path.read_text())
    assert list(data) == list(SUMMARY_KEYS)
    assert data["scenario"] == "tank-test6" and data["sim_time_s"] == pytest.approx(5.0)
    assert data["messages"] > 0 and data["faults"] == [] and data["collided"] is False
    assert sum(data["state_time_s"].values()) == pytest.approx(5.0)
    assert data == json.loads(json.dumps(result.summary))


def test_trace_holds_agent_level_kinds_with_sorted_keys_and_samples_at_the_guidance_period(tmp_path):
    path = tmp_path / "t.jsonl"
    run_scenario(short("sim-smooth-cooperative", 4), trace_path=path)
    lines = path.read_bytes().splitlines()
    events = [json.loads(line) for line in lines]
    assert {e["kind"] for e in events} <= TRACE_KINDS
    assert all(list(e) == sorted(e) for e in events)
    assert [e["seq"] for e in events] == list(range(len(events)))
    samples = [e["t"] for e in events if e["kind"] == "sample"]
    assert np.allclose(np.diff(samples), 0.4)
    assert "wall" not in path.read_text()


def test_duration_and_seed_overrides_are_honoured():
    result = run_scenario(short("tank-test2", 3.0, seed=9))
    assert result.summary["sim_time_s"] == pytest.approx(3.0) and result.summary["seed"] == 9
    assert result.trajectory["t"][-1] == pytest.approx(3.0)


def test_flat_csv_terrain_replaces_the_generator(tmp_path):
    csv = tmp_path / "flat.csv"
    csv.write_text("x,depth\n-100,70\n2000,70\n")
    base = short("sim-steep-pursuit", 40)
    flat = base.with_overrides({"terrain.csv": str(csv)})
    steep_run, flat_run = run_scenario(base), run_scenario(flat)
    assert not np.allclose(steep_run.trajectory["z"], flat_run.trajectory["z"])
    assert flat_run.summary["mean_altitude_m"] == pytest.approx(base.guidance.z0_m, abs=0.5)
    assert flat_run.trajectory["z"][0] == pytest.approx(70.0 - base.plant.altitude_m)


def test_a_collision_ends_the_run_as_a_result(tmp_path):
    csv = tmp_path / "wall.csv"    # a near-vertical 45 m wall 30 m ahead: no law can climb it
    csv.write_text("x,depth\n-100,60\n30,60\n30.01,5\n500,5\n")
    result = run_scenario(load("sim-steep-tf1").with_overrides({"terrain.csv": str(csv), "duration_s": 60}))
    s = result.summary
    assert s["collided"] is True and 0 < s["collision_time_s"] <= s["sim_time_s"] < 60
    assert result.trajectory["x"][-1] < 31


def test_interrupted_run_leaves_no_output_file(tmp_path):
    def interrupt(sim_time, duration, wall):
        if sim_time >= 2:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        run_scenario(short("tank-test1", 10), trace_path=tmp_path / "t.jsonl",
                     summary_path=tmp_path / "s.json", progress=interrupt)
    assert list(tmp_path.iterdir()) == []


def test_failed_build_keeps_an_older_output(tmp_path):
    old = tmp_path / "t.jsonl"
    old.write_text("older run\n")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,depth\n0,1\n")
    with pytest.raises(Exception):
        run_scenario(short("tank-test1", 2, **{"terrain.csv": str(bad)}), trace_path=old)
    assert old.read_text() == "older run\n" and sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "t.jsonl"]


def test_pilot_commands_cross_the_link_to_the_plant_transputer():
    result = run_scenario(short("sim-steep-cooperative", 6))
    links = result.built.kernel.link_utilisation()
    assert links["pilot_t->io"] > 0 and links["io->sonar_t"] > 0


@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_scenario_runs_briefly(name):
    result = run_scenario(short(name, 6))
    assert result.summary["sim_time_s"] == pytest.approx(6.0)
    assert result.summary["messages"] > 10 and result.summary["deadline_misses"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_names())
def test_every_bundled_scenario_runs_to_its_end(name):
    scenario = load(name)
    result = run_scenario(scenario)
    s = result.summary
    assert s["collided"] or s["sim_time_s"] == pytest.approx(scenario.duration_s)
