"""The rows' files (CSV and Parquet round trips, atomic writes) and the summary table's numbers on
constructed rows."""

from __future__ import annotations

import math
import os

import pytest

from aop.sweep import (SweepError, comparable, format_table, plan, read_results, summary_table,
                       write_results)
from aop.sweep import results
from aop.sweep.results import failed_row, ok_row


def _summary(seed: int, clearance: float, collided: bool, states: dict[str, float]) -> dict:
    return {"scenario": "tank-test4", "seed": seed, "sim_time_s": 20.0, "wall_time_s": 0.125,
            "realtime_factor": 160.0, "distance_m": 4.0, "collided": collided,
            "collision_time_s": 12.5 if collided else None, "min_clearance_m": clearance,
            "mean_altitude_m": 3.0 + seed / 10, "altitude_rms_error_m": 0.1 * seed,
            "pitch_reversals": seed, "messages": 151, "deadline_misses": 0, "state_time_s": states,
            "faults": [], "trace_sha256": "0123456789" * 6 + "abcd"}


@pytest.fixture
def constructed_rows():
    specs = plan("tank-test4", seeds=[0, 1, 2], settings={"guidance.z0_m": [2, 3.5],
                                                          "guidance.mode": ["cooperative"]})
    rows = []
    for spec in specs:
        if spec.index == 4:
            rows.append(failed_row(spec, "x.toml:3: error: navigation.period_s: not a multiple"))
        else:
            rows.append(ok_row(spec, _summary(spec.seed, 1.0 + spec.index, spec.index == 1,
                                              {"q0": 15.0, "q3": 5.0} if spec.seed else {"q0": 20.0})))
    return rows


def test_rows_flatten_the_summary(constructed_rows):
    row = constructed_rows[1]
    assert row["set.guidance.z0_m"] == 2 and row["set.guidance.mode"] == "cooperative"
    assert (row["state_time_s.q0"], row["state_time_s.q1"], row["state_time_s.q3"]) == (15.0, 0.0, 5.0)
    assert row["faults"] == "[]" and row["collided"] is True and row["status"] == "ok"
    assert list(row)[:8] == ["run", "scenario", "seed", "terrain", "set.guidance.z0_m", "set.guidance.mode",
                             "status", "error"]
    failed = constructed_rows[4]
    assert failed["status"] == "failed" and failed["min_clearance_m"] is None
    assert set(failed) == set(row), "failed rows have the same columns"


def test_summary_keys_added_later_are_kept_flat(constructed_rows):
    spec = plan("tank-test4", seeds=[0])[0]
    summary = _summary(0, 1.0, False, {"q0": 20.0}) | {"cpu": {"pilot_t": 0.25}, "events": [1, 2]}
    row = ok_row(spec, summary)
    assert (row["cpu.pilot_t"], row["events"]) == (0.25, "[1, 2]")


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_results_round_trip(tmp_path, constructed_rows, suffix):
    path = write_results(constructed_rows, tmp_path / f"results{suffix}")
    back = read_results(path)
    assert back == constructed_rows
    assert [type(v) for v in back[1].values()] == [type(v) for v in constructed_rows[1].values()] \
        or suffix == ".parquet"   # Parquet stores the mixed int/float setting as one float column
    assert os.listdir(tmp_path) == [f"results{suffix}"], "no temporary file left"


def test_csv_floats_are_written_exactly(tmp_path, constructed_rows):
    constructed_rows[0]["min_clearance_m"] = 0.1 + 0.2
    back = read_results(write_results(constructed_rows, tmp_path / "r.csv"))
    assert back[0]["min_clearance_m"] == 0.1 + 0.2


def test_a_failed_write_keeps_the_older_file(tmp_path, constructed_rows, monkeypatch):
    path = tmp_path / "results.csv"
    path.write_text("older\n")

    def broken(rows, target):
        target.write_text("partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(results, "_write_csv", broken)
    with pytest.raises(OSError):
        write_results(constructed_rows, path)
    assert path.read_text() == "older\n"
    assert os.listdir(tmp_path) == ["results.csv"]


def test_bad_extensions_and_folders_are_refused(tmp_path, constructed_rows):
    with pytest.raises(SweepError, match="use a .csv or .parquet file"):
        write_results(constructed_rows, tmp_path / "results.xlsx")
    with pytest.raises(OSError) as caught:
        write_results(constructed_rows, tmp_path / "missing" / "results.csv")
    assert caught.value.filename == str(tmp_path / "missing" / "results.csv")


def test_comparable_drops_only_the_wall_clock_columns(constructed_rows):
    slim = comparable(constructed_rows)
    assert set(constructed_rows[0]) - set(slim[0]) == {"wall_time_s", "realtime_factor"}


# ------------------------------------------------------------------------------------------ table

def test_summary_table_numbers(constructed_rows):
    table = summary_table(constructed_rows)
    assert [s.settings for s in table] == [{"guidance.z0_m": 2, "guidance.mode": "cooperative"},
                                           {"guidance.z0_m": 3.5, "guidance.mode": "cooperative"}]
    first, second = table
    assert (first.runs, first.failed, second.runs, second.failed) == (3, 0, 3, 1)
    # first: runs 0, 1, 2 (clearance 1, 2, 3; run 1 collided; seeds 0, 1, 2)
    assert first.metrics["collided"].mean == pytest.approx(1 / 3)
    assert first.metrics["collided"].std == pytest.approx(math.sqrt(1 / 3))   # sample std of 0, 1, 0
    assert first.metrics["min_clearance_m"].mean == pytest.approx(2.0)
    assert first.metrics["min_clearance_m"].std == pytest.approx(1.0)
    assert first.metrics["mean_altitude_m"].mean == pytest.approx(3.1)
    assert first.metrics["pitch_reversals"].mean == pytest.approx(1.0)
    assert first.metrics["realtime_factor"].std == pytest.approx(0.0)
    # second: run 4 failed, so runs 3 (seed 0, clearance 4) and 5 (seed 2, clearance 6)
    assert second.metrics["min_clearance_m"].n == 2
    assert second.metrics["min_clearance_m"].mean == pytest.approx(5.0)
    assert second.metrics["min_clearance_m"].std == pytest.approx(math.sqrt(2.0))
    assert second.metrics["altitude_rms_error_m"].mean == pytest.approx(0.1)
    assert second.metrics["collided"].mean == 0.0


def test_single_runs_and_all_failed_groups(constructed_rows):
    rows = [constructed_rows[0], constructed_rows[4]]
    table = summary_table(rows)
    assert table[0].metrics["min_clearance_m"].std is None and table[0].metrics["min_clearance_m"].n == 1
    assert table[1].metrics["min_clearance_m"].mean is None and table[1].failed == 1


def test_missing_metric_values_are_left_out(constructed_rows):
    constructed_rows[1]["realtime_factor"] = None    # an infinite factor is written as null
    assert summary_table(constructed_rows)[0].metrics["realtime_factor"].n == 2


def test_format_table(constructed_rows):
    text = format_table(summary_table(constructed_rows))
    lines = text.splitlines()
    assert lines[0].split()[:4] == ["setting", "runs", "failed", "collided"]
    assert lines[2].startswith("z0_m=2, mode=cooperative")
    assert "2.000 ± 1.000" in lines[2] and "0.33 ± 0.58" in lines[2]
    assert "5.000 ± 1.414" in lines[3]
    assert lines[-1].startswith("* wall-clock dependent")


def test_plot_summary_writes_a_png(tmp_path, constructed_rows):
    from aop.sweep import plot_summary

    path = plot_summary(summary_table(constructed_rows), tmp_path / "sweep.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.listdir(tmp_path) == ["sweep.png"]


def test_the_world_keys_are_columns_and_surfaced_is_a_rate():
    specs = plan("tank-test4", seeds=[0, 1, 2])
    world = [{"surfaced": s == 1, "surface_time_s": 12.0 if s == 1 else 0.0, "altitude_p05_m": 2.0 + s,
              "altitude_p50_m": 3.0, "altitude_p95_m": 4.0, "max_pitch_deg": 10.0 * s,
              "course_fraction": 0.5} for s in range(3)]
    rows = [ok_row(spec, _summary(spec.seed, 1.0, False, {"q0": 20.0}) | extra)
            for spec, extra in zip(specs, world)]
    assert all(rows[1][k] == v for k, v in world[1].items())
    [line] = summary_table(rows)
    assert line.metrics["surfaced"].mean == pytest.approx(1 / 3)
    assert line.metrics["max_pitch_deg"].mean == pytest.approx(10.0)
    assert line.metrics["surface_time_s"].mean == pytest.approx(4.0)
    assert line.metrics["course_fraction"].mean == pytest.approx(0.5)
    header = format_table([line]).splitlines()[0]
    for heading in ("surfaced rate", "altitude_p05_m", "max_pitch_deg", "surface_time_s", "course_fraction"):
        assert heading in header
    old = ok_row(specs[0], _summary(0, 1.0, False, {"q0": 20.0}))    # a summary without the keys
    assert old["surfaced"] is None and old["course_fraction"] is None
