"""The bundled terrain corpus: at least 30 profiles of every kind, vehicle courses 500-2000 m and tank
courses 30-60 m, each leaving room for z0; the committed files (and docs/terrain.md's tables) are
exactly what scripts/make_corpus.py generates."""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

import pytest

from aop.plants import terrain_kinds
from aop.plants.terrain import Terrain
from aop.scenario import corpus

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("make_corpus", ROOT / "scripts" / "make_corpus.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_corpus_covers_every_kind_with_several_seeds_and_the_stated_lengths():
    profiles = corpus.profiles()
    assert len(profiles) >= 30
    for kind in terrain_kinds.names():
        assert sum(p.kind == kind for p in profiles) >= 3, kind
    for p in profiles:
        bed = corpus.load(p.name)
        length = bed.x_range[1] - bed.x_range[0]
        assert length == p.length_m
        assert (500.0 <= length <= 2000.0) if p.scale == "vehicle" else (30.0 <= length <= 60.0)
        assert bed.profile_depth.min() == p.min_depth_m >= terrain_kinds.ROOM[p.scale].min_depth_m
        assert hashlib.sha256(p.path.read_bytes()).hexdigest() == p.sha256
        assert p.path.parent.name == p.scale == terrain_kinds.KINDS[p.kind].scale


def test_each_profile_is_what_its_manifest_entry_makes():
    for p in corpus.profiles():
        made = terrain_kinds.make(p.kind, p.seed, **p.params)
        read = Terrain.from_csv(p.path)
        assert made.profile_x.tolist() == read.profile_x.tolist()
        assert made.profile_depth.tolist() == read.profile_depth.tolist()


def test_the_committed_corpus_and_tables_equal_a_fresh_generation():
    assert _script().differences() == []


def test_a_changed_file_is_caught(tmp_path):
    script = _script()
    copy = tmp_path / "corpus"
    script.write_corpus(copy)
    doc = tmp_path / "terrain.md"
    doc.write_text((ROOT / "docs" / "terrain.md").read_text(encoding="utf-8"), encoding="utf-8")
    assert script.differences(copy, doc) == []
    victim = copy / "vehicle" / "canyon-1.csv"
    victim.write_text(victim.read_text().replace("40.", "41.", 1))
    (copy / "tank" / "extra.csv").write_text("x,depth\n0,10\n1,10\n")
    problems = script.differences(copy, doc)
    assert len(problems) == 2 and "canyon-1.csv: differs" in problems[0] and "extra.csv" in problems[1]


def test_selecting_and_expanding_corpus_references():
    assert corpus.names("tank") == [p.name for p in corpus.select("tank")]
    assert corpus.expand("corpus:vehicle/steep-*") == [f"corpus:vehicle/steep-{s}" for s in range(1, 5)]
    assert len(corpus.expand("corpus:all")) == len(corpus.profiles())
    assert corpus.resolve("corpus:tank/tank-1") == corpus.folder() / "tank" / "tank-1.csv"
    with pytest.raises(corpus.CorpusError, match="matches no corpus profile"):
        corpus.select("vehicle/nope-*")
    with pytest.raises(corpus.CorpusError, match="no corpus profile"):
        corpus.load("vehicle/nope-1")
