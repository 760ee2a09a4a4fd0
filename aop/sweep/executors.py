"""Run a plan: on this machine's cores (a process pool) or on a Dask cluster.

    from aop.sweep import plan, run
    rows = run(plan(...), executor="local", workers=4)
    rows = run(plan(...), executor="dask")                           # a LocalCluster of processes
    rows = run(plan(...), executor="dask", scheduler="tcp://10.0.0.5:8786")

Each run is deterministic (one seed), so both executors give the same rows but for the wall-clock
columns. Rows come back in the plan's order whatever order the runs finish in. A failed run — even a
worker process that died — is a row with status "failed"; it never stops the sweep.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, Callable, Sequence

from aop.sweep.plan import RunSpec, SweepError
from aop.sweep.results import failed_row
from aop.sweep.worker import error_text, execute, package_version

EXECUTORS = ("local", "dask")

Progress = Callable[[int, int, int], None]
"""`progress(done, total, failed)`: called once before the first run ends and after each run."""

DASK_CONNECT_TIMEOUT_S = 10.0
DASK_WORKERS_TIMEOUT_S = 30.0


def run(plan: Sequence[RunSpec], executor: str = "local", *, scheduler: str | None = None,
        workers: int | None = None, progress: Progress | None = None) -> list[dict[str, Any]]:
    """Run every spec of `plan` and return their rows (aop.sweep.results) in the plan's order.

    `executor="local"`: a process pool (forkserver, else spawn) of `workers` processes (default: the
    machine's cores). `executor="dask"`: with no `scheduler`, a LocalCluster of `workers` processes
    with one thread each, closed afterwards; with `scheduler` (an address such as
    "tcp://host:8786"), that cluster's workers, which must have this version of the package
    installed. Raises SweepError, before any run starts, for an unknown executor, a bad worker
    count, a scheduler that cannot be reached, no workers, or workers with another version.
    """
    problems = check_executor(executor, scheduler, workers)
    if problems:
        raise SweepError(problems)
    total = len(plan)
    rows: list[dict[str, Any] | None] = [None] * total
    done = failed = 0

    def record(position: int, row: dict[str, Any]) -> None:
        nonlocal done, failed
        rows[position] = row
        done += 1
        failed += row["status"] != "ok"
        if progress is not None:
            progress(done, total, failed)

    if progress is not None:
        progress(0, total, 0)
    if total:
        count = workers or os.cpu_count() or 1
        if executor == "local":
            _run_local(plan, count, record)
        else:
            _run_dask(plan, scheduler, count, record)
    return [row for row in rows if row is not None]


def check_executor(executor: str, scheduler: str | None, workers: int | None) -> list[str]:
    """Problems (`error: ...` lines) with an executor choice, found without starting anything."""
    problems = []
    if executor not in EXECUTORS:
        problems.append(f"error: unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        problems.append("error: --scheduler needs --executor dask")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            problems.append(f"error: --workers: expected a positive integer, got {workers!r}")
        elif scheduler is not None:
            problems.append("error: --workers does not apply with --scheduler (the cluster has its own workers)")
    return problems


# -------------------------------------------------------------------------------------------- local

def _context() -> multiprocessing.context.BaseContext:
    """A start method that does not fork a process with threads: forkserver where there is one, its
    server warmed once by aop.sweep.warm (imports, the language's parser), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["aop.sweep.warm"])
        return context
    return multiprocessing.get_context("spawn")


def _run_local(plan: Sequence[RunSpec], workers: int, record: Callable[[int, dict], None]) -> None:
    pool = ProcessPoolExecutor(max_workers=min(workers, len(plan)), mp_context=_context())
    try:
        futures: dict[Future, int] = {pool.submit(execute, spec): i for i, spec in enumerate(plan)}
        for future in as_completed(futures):
            position = futures[future]
            try:
                row = future.result()
            except Exception as error:  # the worker process died (BrokenProcessPool) or could not unpickle
                row = failed_row(plan[position], f"the worker failed: {error_text(error)}")
            record(position, row)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


# --------------------------------------------------------------------------------------------- dask

def _run_dask(plan: Sequence[RunSpec], scheduler: str | None, workers: int,
              record: Callable[[int, dict], None]) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise SweepError(["error: --executor dask needs dask.distributed: pip install 'aop[sweep]'"]) from None
    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as error:
                raise SweepError([f"error: --scheduler {scheduler}: cannot connect to a Dask scheduler "
                                  f"({error_text(error)})"]) from None
        try:
            _check_workers(client, scheduler)
            futures = client.map(execute, list(plan), pure=False)
            positions = {future.key: i for i, future in enumerate(futures)}
            for future in dask_completed(futures):
                position = positions[future.key]
                if future.status == "finished":
                    row = future.result()
                else:  # the task itself failed (a worker died, a result could not be sent)
                    row = failed_row(plan[position], f"the worker failed: {error_text(future.exception())}")
                record(position, row)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _check_workers(client, scheduler: str | None) -> None:
    """Wait for a worker, then refuse workers that lack this version of the package."""
    where = f"the Dask scheduler at {scheduler}" if scheduler else "the Dask LocalCluster"
    try:
        client.wait_for_workers(1, timeout=DASK_WORKERS_TIMEOUT_S)
    except TimeoutError:
        raise SweepError([f"error: no worker joined {where} within {DASK_WORKERS_TIMEOUT_S:g} s; "
                          "start some with: dask worker ADDRESS"]) from None
    try:
        versions = client.run(package_version)
    except Exception as error:
        raise SweepError([f"error: the workers of {where} cannot import aop ({error_text(error)}); "
                          "install the same version of the package on every worker"]) from None
    ours = package_version()
    wrong = sorted(f"{address} has {version}" for address, version in versions.items() if version != ours)
    if wrong:
        raise SweepError([f"error: workers of {where} run another version of aop than ours ({ours}): "
                          + ", ".join(wrong)])
