"""Running a plan: the process pool and a Dask LocalCluster give the same rows (wall time aside), in
the plan's order; a failed run is a row with its error and does not stop the sweep."""

from __future__ import annotations

import dataclasses
import os

import pytest

from aop.sweep import WALL_TIME_COLUMNS, SweepError, comparable, plan, run
from aop.sweep import executors
from aop.sweep.worker import execute

SHORT = 20.0   # simulated seconds of tank-test4: a fraction of a second of wall time per run


@pytest.fixture(scope="module")
def four_runs():
    """2 settings x 2 seeds of a short tank-test4."""
    return plan("tank-test4", seeds=[0, 1], settings={"guidance.z0_m": [2.5, 3.0], "duration_s": [SHORT]})


@pytest.fixture(scope="module")
def local_rows(four_runs):
    calls = []
    rows = run(four_runs, executor="local", workers=2, progress=lambda *a: calls.append(a))
    return rows, calls


def test_local_rows_are_in_plan_order_with_every_summary_field(four_runs, local_rows):
    rows, _ = local_rows
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [(r["seed"], r["set.guidance.z0_m"]) for r in rows] == [(0, 2.5), (1, 2.5), (0, 3.0), (1, 3.0)]
    for row in rows:
        assert row["status"] == "ok" and row["error"] is None
        assert row["sim_time_s"] == SHORT and row["scenario"] == "tank-test4"
        assert row["state_time_s.q0"] + row["state_time_s.q1"] + row["state_time_s.q2"] + \
            row["state_time_s.q3"] == pytest.approx(SHORT, abs=0.5)
    assert len({r["trace_sha256"] for r in rows}) == 4, "each seed and setting is a different run"
    # z0 is the reference altitude: the runs hold it
    assert rows[0]["mean_altitude_m"] == pytest.approx(2.5, abs=0.3)
    assert rows[2]["mean_altitude_m"] == pytest.approx(3.0, abs=0.3)


def test_progress_counts_runs_done(local_rows):
    _, calls = local_rows
    assert calls[0] == (0, 4, 0)
    assert calls[1:] == [(1, 4, 0), (2, 4, 0), (3, 4, 0), (4, 4, 0)]


def test_a_pooled_run_equals_the_same_run_in_this_process(four_runs, local_rows):
    rows, _ = local_rows
    here = execute(four_runs[3])
    assert comparable([here]) == comparable([rows[3]])


def test_dask_local_cluster_gives_the_same_rows(four_runs, local_rows):
    rows, _ = local_rows
    dask_rows = run(four_runs, executor="dask", workers=2)
    assert comparable(dask_rows) == comparable(rows)
    assert all(set(WALL_TIME_COLUMNS) <= set(r) for r in dask_rows)


def test_a_scheduler_address_gives_the_same_rows(four_runs, local_rows):
    from distributed import LocalCluster

    rows, _ = local_rows
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        calls = []
        dask_rows = run(four_runs, executor="dask", scheduler=cluster.scheduler_address,
                        progress=lambda *a: calls.append(a))
        assert cluster.workers, "the sweep leaves a cluster it did not start running"
    assert comparable(dask_rows) == comparable(rows)
    assert calls[-1] == (4, 4, 0)


def test_a_failed_run_is_recorded_and_the_sweep_goes_on():
    # 0.15 s passes validation (a positive period) but is no multiple of the carriage's 0.1 s
    # control period: only building that run finds it.
    specs = plan("tank-test4", seeds=[0], settings={"navigation.period_s": [0.1, 0.15, 0.2],
                                                    "duration_s": [5.0]})
    calls = []
    rows = run(specs, executor="local", workers=2, progress=lambda *a: calls.append(a))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    failed = rows[1]
    assert "navigation.period_s: 0.15 s must be a whole multiple of the plant's period" in failed["error"]
    assert "Traceback" not in failed["error"] and "\n" not in failed["error"]
    assert failed["min_clearance_m"] is None and failed["trace_sha256"] is None
    assert rows[2]["sim_time_s"] == 5.0
    assert calls[-1] == (3, 3, 1)


@dataclasses.dataclass(frozen=True)
class DyingSpec(executors.RunSpec):
    """A run whose worker process dies on it (as a crash in a C extension would)."""

    def load(self):
        os._exit(3)


def test_a_worker_that_dies_fails_its_run_not_the_sweep():
    good = plan("tank-test4", seeds=[0], settings={"duration_s": [2.0]})[0]
    dying = DyingSpec(**{f.name: getattr(good, f.name) for f in dataclasses.fields(good)} | {"index": 1})
    rows = run([good, dying], executor="local", workers=1)
    assert [r["run"] for r in rows] == [0, 1]
    assert rows[1]["status"] == "failed" and rows[1]["error"].startswith("the worker failed: ")


def test_unknown_executor_and_bad_worker_counts_are_refused(four_runs):
    with pytest.raises(SweepError, match="unknown executor 'slurm'"):
        run(four_runs, executor="slurm")
    with pytest.raises(SweepError, match="--workers: expected a positive integer"):
        run(four_runs, executor="local", workers=0)
    with pytest.raises(SweepError, match="--scheduler needs --executor dask"):
        run(four_runs, executor="local", scheduler="tcp://127.0.0.1:8786")


def test_an_unreachable_scheduler_is_refused(four_runs, monkeypatch):
    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(SweepError, match="cannot connect to a Dask scheduler"):
        run(four_runs, executor="dask", scheduler="tcp://127.0.0.1:1")


def test_an_empty_plan_gives_no_rows():
    assert run([], executor="local") == []
