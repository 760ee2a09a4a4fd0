"""`aop terrain make|kinds|corpus`: a profile written as a terrain CSV that reads back to what the
Python API makes; bad input refused with `error:` lines, exit 2 and no file."""

from __future__ import annotations

import os

import pytest

from aop.cli import main
from aop.plants.terrain import Terrain
from aop.plants.terrain_kinds import make


def test_make_writes_the_profile_the_python_api_makes(tmp_path, capsys):
    out = tmp_path / "bed.csv"
    status = main(["terrain", "make", "escarpment", "--seed", "7", "--out", str(out),
                   "--set", "n_cliffs=2", "--set", "height=10,20", "--set", "rising=false"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    bed = Terrain.from_csv(out)
    expected = make("escarpment", 7, n_cliffs=2, height=(10.0, 20.0), rising=False)
    assert bed.profile_depth.tolist() == expected.profile_depth.tolist()
    assert captured.out.startswith(f"wrote {out}: escarpment seed 7, 1000 m, ")
    assert out.read_text().splitlines()[0] == "x,depth"
    assert os.listdir(tmp_path) == ["bed.csv"]


@pytest.mark.parametrize("argv, messages", [
    (["nope", "--seed", "1"], ["error: unknown terrain kind 'nope'"]),
    (["canyon", "--seed", "-1"], ["error: --seed: expected an integer >= 0, got '-1'"]),
    (["canyon", "--seed", "1", "--set", "bogus=2", "--set", "n_canyons=x", "--set", "incision=9,3"],
     ["error: canyon: unknown parameter 'bogus'", "error: --set n_canyons must be an integer, got 'x'",
      "error: canyon: incision must be MIN,MAX with MIN <= MAX, got 9,3"]),
    (["canyon", "--seed", "1", "--set", "n_canyons"], ["error: --set: expected PARAM=VALUE"]),
    (["canyon", "--seed", "1", "--set", "n_canyons=1", "--set", "n_canyons=2"],
     ["error: --set n_canyons: given twice"]),
    (["seamount", "--seed", "1", "--set", "base_depth=50"],
     ["error: seamount: the bed could rise to -22 m depth (base_depth - height max - base_relief), "
      "shallower than the 15 m that leaves room for z0 = 10 m plus 5 m"]),
])
def test_bad_input_exits_2_with_no_file(tmp_path, capsys, argv, messages):
    out = tmp_path / "bed.csv"
    assert main(["terrain", "make", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for message in messages:
        assert message in err
    assert all(line.startswith("error: ") for line in err.splitlines())
    assert os.listdir(tmp_path) == []


def test_bad_output_and_missing_flags_exit_2(tmp_path, capsys):
    existing = tmp_path / "old.csv"
    existing.write_text("x,depth\n0,10\n1,10\n")
    assert main(["terrain", "make", "canyon", "--seed", "1", "--out", str(tmp_path / "bed.txt")]) == 2
    assert "give a .csv file" in capsys.readouterr().err
    assert main(["terrain", "make", "canyon", "--seed", "1", "--out", str(tmp_path / "no" / "b.csv")]) == 2
    assert "error: cannot write" in capsys.readouterr().err
    assert main(["terrain", "make", "canyon", "--out", str(existing)]) == 2
    assert "--seed" in capsys.readouterr().err
    assert main(["terrain", "make", "canyon", "--seed", "1", "--set", "length=-3", "--out", str(existing)]) == 2
    assert existing.read_text() == "x,depth\n0,10\n1,10\n"        # an older file survives bad input
    assert main(["terrain"]) == 2
    assert "give a command: make, kinds or corpus" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["old.csv"]


def test_kinds_and_corpus_list(capsys):
    assert main(["terrain", "kinds"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("canyon") and "tank_walls   tank" in out
    assert main(["terrain", "kinds", "fractal"]) == 0
    out = capsys.readouterr().out
    assert "hurst=0.7 (0, 1): Hurst exponent" in out and "Voss (1985)" in out
    assert main(["terrain", "corpus", "tank/tank_walls-*"]) == 0
    assert [line.split()[0] for line in capsys.readouterr().out.splitlines()] == \
        [f"corpus:tank/tank_walls-{s}" for s in range(1, 5)]
    assert main(["terrain", "corpus", "none"]) == 2
    assert main(["terrain", "kinds", "none"]) == 2
