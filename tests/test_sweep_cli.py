"""`aop sweep`: a sweep end to end, and bad input of each kind refused with exit status 2 before any
run starts, leaving no output file."""

from __future__ import annotations

import os

import pytest

from aop.cli import main
from aop.sweep import read_results

SHORT = ["--set", "duration_s=5"]


def test_a_sweep_writes_its_rows_table_and_plot(tmp_path, capsys):
    out, png = tmp_path / "results.parquet", tmp_path / "sweep.png"
    status = main(["sweep", "tank-test4", "--seeds", "0-1", "--set", "guidance.z0_m=2.5,3.0", *SHORT,
                   "--workers", "2", "--out", str(out), "--table", "--plot", str(png), "--no-progress"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    rows = read_results(out)
    assert [(r["run"], r["seed"], r["set.guidance.z0_m"], r["status"]) for r in rows] == \
        [(0, 0, 2.5, "ok"), (1, 1, 2.5, "ok"), (2, 0, 3.0, "ok"), (3, 1, 3.0, "ok")]
    assert all(r["sim_time_s"] == 5.0 for r in rows)
    assert png.read_bytes()[:4] == b"\x89PNG"
    lines = captured.out.splitlines()
    assert lines[0] == f"4 runs, 0 failed: {out}, {png}"
    assert lines[1].startswith("setting") and lines[3].startswith("z0_m=2.5, duration_s=5")
    assert sorted(os.listdir(tmp_path)) == ["results.parquet", "sweep.png"]


def test_failed_runs_are_noted_and_the_status_is_zero(tmp_path, capsys):
    out = tmp_path / "results.csv"
    status = main(["sweep", "tank-test4", "--seeds", "0", "--set", "navigation.period_s=0.1,0.15", *SHORT,
                   "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 0
    assert [r["status"] for r in read_results(out)] == ["ok", "failed"]
    assert captured.out.startswith("2 runs, 1 failed")
    assert "note: run 1 failed: " in captured.err and "whole multiple" in captured.err


@pytest.fixture
def bad_bed(tmp_path):
    path = tmp_path / "bed.csv"
    path.write_text("x,depth\n0,5\n0,6\n")
    return path


BAD_INPUTS = {
    "seeds": (["--seeds", "5-2"], "error: --seeds: the range '5-2' is empty"),
    "seeds-text": (["--seeds", "many"], "error: --seeds: expected A-B"),
    "set-key": (["--set", "guidance.z0=3"], "<override>: error: guidance.z0: unknown key 'z0'"),
    "set-value": (["--set", "guidance.z0_m=-1,3"], "<override>: error: guidance.z0_m: must be greater than 0"),
    "set-form": (["--set", "guidance.z0_m"], "error: --set: expected KEY=V1,V2,..."),
    "set-twice": (["--set", "guidance.z0_m=3", "--set", "guidance.z0_m=4"], "given twice"),
    "set-seed": (["--set", "seed=1,2"], "error: --set seed: give seeds with --seeds"),
    "terrain-missing": (["--terrain", "{tmp}/none.csv"], "none.csv: error: cannot read the terrain file"),
    "terrain-bad": (["--terrain", "{bed}"], "bed.csv:3: error: x must be strictly increasing"),
    "executor": (["--executor", "slurm"], "error: unknown executor 'slurm'; choose one of local, dask"),
    "scheduler-local": (["--scheduler", "tcp://127.0.0.1:8786"], "error: --scheduler needs --executor dask"),
    "workers": (["--workers", "two"], "error: --workers: expected a positive integer"),
    "workers-zero": (["--workers", "0"], "error: --workers: expected a positive integer"),
    "plot-extension": (["--plot", "{tmp}/sweep.jpg"], "error: --plot {tmp}/sweep.jpg: the plot is a PNG"),
    "plot-folder": (["--plot", "{tmp}/no/sweep.png"], "error: cannot write {tmp}/no/sweep.png"),
    "scenario": (["--scenario-name", "nosuch"], "nosuch: error: unknown scenario name"),
}


@pytest.mark.parametrize("kind", sorted(BAD_INPUTS))
def test_bad_input_exits_2_with_no_output(kind, tmp_path, bad_bed, capsys):
    flags, message = BAD_INPUTS[kind]
    flags = [f.format(tmp=tmp_path, bed=bad_bed) for f in flags]
    scenario = "tank-test4"
    if flags[0] == "--scenario-name":
        scenario, flags = flags[1], flags[2:]
    before = set(os.listdir(tmp_path))
    status = main(["sweep", scenario, "--seeds", "0", *SHORT, "--out", str(tmp_path / "r.csv"), *flags])
    err = capsys.readouterr().err
    assert status == 2
    assert message.format(tmp=tmp_path) in err
    assert all(line.startswith("error: ") or ": error: " in line for line in err.splitlines()), err
    assert "Traceback" not in err
    assert set(os.listdir(tmp_path)) == before, "no output file, not even a temporary one"


@pytest.mark.parametrize("out, message", [
    ("r.xlsx", "unknown results format '.xlsx'; use a .csv or .parquet file"),
    ("results", "unknown results format '(none)'"),
    ("no/r.csv", "error: cannot write {tmp}/no/r.csv: No such file or directory"),
])
def test_bad_out_exits_2(tmp_path, capsys, out, message):
    status = main(["sweep", "tank-test4", "--seeds", "0", *SHORT, "--out", str(tmp_path / out)])
    assert status == 2
    assert message.format(tmp=tmp_path) in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_every_problem_is_reported_at_once(tmp_path, capsys):
    status = main(["sweep", "tank-test4", "--seeds", "5-2", "--set", "guidance.z0=3", "--executor", "slurm",
                   "--out", str(tmp_path / "r.xlsx")])
    err = capsys.readouterr().err.splitlines()
    assert status == 2
    assert err[0] == "error: --seeds: the range '5-2' is empty (2 < 5)"
    assert err[1] == "error: unknown executor 'slurm'; choose one of local, dask"
    assert err[2].startswith(f"error: --out {tmp_path}/r.xlsx: unknown results format '.xlsx'")
    assert err[3].startswith("<override>: error: guidance.z0: unknown key 'z0'; did you mean 'z0_m'?")
    assert len(err) == 4


def test_an_existing_results_file_is_kept_on_bad_input(tmp_path, capsys):
    out = tmp_path / "r.csv"
    out.write_text("older\n")
    assert main(["sweep", "tank-test4", "--seeds", "0", "--set", "guidance.z0_m=-1", "--out", str(out)]) == 2
    assert out.read_text() == "older\n"


def test_an_unreachable_scheduler_exits_2(tmp_path, capsys, monkeypatch):
    from aop.sweep import executors

    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT_S", 0.5)
    out = tmp_path / "r.csv"
    status = main(["sweep", "tank-test4", "--seeds", "0", *SHORT, "--executor", "dask",
                   "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)])
    assert status == 2
    assert "error: --scheduler tcp://127.0.0.1:1: cannot connect to a Dask scheduler" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_progress_bar_shows_runs_done_and_failures():
    import io

    from aop.sweep import SweepProgress

    stream = io.StringIO()
    bar = SweepProgress(stream, "tank-test4 ")
    bar(0, 4, 0)
    bar(3, 4, 1)
    bar.close()
    drawn = stream.getvalue().split("\r")[1:]
    assert drawn[0] == "tank-test4 [" + "." * 30 + "] 0/4 runs"
    assert drawn[1] == "tank-test4 [" + "#" * 22 + "." * 8 + "] 3/4 runs  1 failed\n"


def test_ctrl_c_exits_130_with_no_output(tmp_path, capsys, monkeypatch):
    from aop.sweep import executors

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(executors, "run", interrupted)
    status = main(["sweep", "tank-test4", "--seeds", "0", *SHORT, "--out", str(tmp_path / "r.csv"),
                   "--plot", str(tmp_path / "p.png")])
    assert status == 130
    assert "error: interrupted; no output file was written" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []
