"""A sweep over terrains: --terrain with several files, a glob or the bundled corpus runs guidance ×
terrains × seeds with the terrain as a column; --set terrain.seed varies a generated terrain;
--duration sets every run's length."""

from __future__ import annotations

import os

import numpy as np
import pytest

from aop.cli import main
from aop.plants.terrain_kinds import make
from aop.scenario import corpus, load
from aop.scenario.build import make_terrain
from aop.sweep import plan, read_results
from aop.sweep.plan import SweepError
from aop.sweep.worker import execute


def test_a_sweep_runs_guidance_x_corpus_terrains_x_seeds(tmp_path, capsys):
    out = tmp_path / "r.csv"
    status = main(["sweep", "sim-steep-cooperative", "--seeds", "0-1", "--set", "guidance.mode=tf1,cooperative",
                   "--terrain", "corpus:vehicle/canyon-1", "corpus:vehicle/stairs-[12]", "--duration", "3",
                   "--workers", "2", "--out", str(out), "--no-progress"])
    assert status == 0, capsys.readouterr().err
    rows = read_results(out)
    terrains = ["corpus:vehicle/canyon-1", "corpus:vehicle/stairs-1", "corpus:vehicle/stairs-2"]
    assert [(r["set.guidance.mode"], r["seed"], r["terrain"]) for r in rows] == \
        [(mode, seed, t) for mode in ("tf1", "cooperative") for seed in (0, 1) for t in terrains]
    assert all(r["status"] == "ok" and r["sim_time_s"] == 3.0 for r in rows)
    # Different beds give different runs: the terrain really is the profile named.
    assert len({r["trace_sha256"] for r in rows if r["seed"] == 0 and r["set.guidance.mode"] == "tf1"}) == 3


def test_several_files_and_a_glob_expand_in_order(tmp_path, capsys):
    for name, seed in (("b.csv", 1), ("a.csv", 2), ("c.csv", 3)):
        make("smooth", seed, length=500.0).to_csv(tmp_path / name)
    specs = plan(load("sim-steep-cooperative"), seeds=[0],
                 terrains=[str(tmp_path / "c.csv"), str(tmp_path / "[ab].csv")])
    assert [s.terrain for s in specs] == [str(tmp_path / n) for n in ("c.csv", "a.csv", "b.csv")]
    assert all(s.terrain_path == s.terrain for s in specs)


def test_a_corpus_terrain_is_found_where_the_run_loads():
    (spec,) = plan(load("tank-test4"), seeds=[0], terrains=["corpus:tank/tank_walls-2"])
    assert spec.overrides()["terrain.csv"] == str(corpus.path("tank/tank_walls-2"))
    moved = type(spec)(**{**spec.__dict__, "terrain_path": "/elsewhere/tank_walls-2.csv"})
    assert moved.overrides()["terrain.csv"] == str(corpus.path("tank/tank_walls-2"))
    bed = make_terrain(moved.load(), np.random.SeedSequence(0))
    assert bed.profile_depth.tolist() == corpus.load("tank/tank_walls-2").profile_depth.tolist()


def test_terrain_seed_varies_a_generated_terrain():
    specs = plan(load("sim-steep-cooperative"), seeds=[0], settings={"terrain.seed": [1, 2, 3],
                                                                     "duration_s": [2.0]})
    beds = [make_terrain(s.load(), np.random.SeedSequence(0)).profile_depth for s in specs]
    assert not np.array_equal(beds[0], beds[1]) and not np.array_equal(beds[1], beds[2])
    assert beds[1].tolist() == make_terrain(load("sim-steep-cooperative").with_overrides(
        {"terrain.seed": 2}), np.random.SeedSequence(9)).profile_depth.tolist()
    rows = [execute(s) for s in specs]
    assert [r["set.terrain.seed"] for r in rows] == [1, 2, 3] and all(r["status"] == "ok" for r in rows)
    assert len({r["trace_sha256"] for r in rows}) == 3


@pytest.mark.parametrize("argv, message", [
    (["--terrain", "corpus:vehicle/nope-*"], "error: --terrain corpus:vehicle/nope-* matches no corpus profile"),
    (["--terrain", "NODIR/*.csv"], "error: --terrain NODIR/*.csv: the pattern matches no file"),
    (["--terrain", "corpus:vehicle/steep-1", "--set", "terrain.seed=1,2"],
     "error: --set terrain.seed: does not apply with --terrain"),
    (["--duration", "-4"], "error: --duration: expected a positive number of seconds or 'course', got '-4'"),
    (["--duration", "5", "--set", "duration_s=4"], "error: --duration and --set duration_s: give one of them"),
])
def test_bad_terrain_and_duration_flags_exit_2_with_no_output(tmp_path, capsys, argv, message):
    out = tmp_path / "r.csv"
    assert main(["sweep", "sim-steep-cooperative", "--seeds", "0", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_duration_applies_to_every_run(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["sweep", "tank-test4", "--seeds", "0-1", "--duration", "2.5", "--out", str(out),
                 "--no-progress"]) == 0
    rows = read_results(out)
    assert [r["sim_time_s"] for r in rows] == [2.5, 2.5] and "set.duration_s" not in rows[0]


def test_plan_reports_a_bad_corpus_pattern():
    with pytest.raises(SweepError, match="matches no corpus profile"):
        plan(load("tank-test4"), seeds=[0], terrains=["corpus:tank/zzz"])
