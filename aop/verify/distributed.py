"""`aop verify --executor dask`: the static search's open subtrees explored on Dask workers.

The coordinator runs the depth-first search (aop.verify.explore) until SPLIT_PER_WORKER open
prefixes per worker are on its stack, then hands each prefix to a worker, which explores the subtree
below it with its own Explorer and its own table of states seen (states are not shared between
workers, so some are explored by more than one: more runs, the same verdict). The budget of
--max-runs is shared out evenly. The shortest counterexample of all is kept; its decisions come
back, and the coordinator replays it for the files. The dynamic reduction (--reduction dpor) is
not split: its backtrack sets are learnt from runs of other subtrees, so it runs on this machine.

A worker rebuilds the system from the same inputs (the scenario file or bundled name, the .aop
files, the properties file, the faults), never from pickled interpreter state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from .explore import Explorer, Report, RunOutcome
from .monitor import Violation

SPLIT_PER_WORKER = 4


@dataclass(frozen=True)
class SearchSpec:
    """What a worker needs to rebuild the search: the inputs as the command line named them."""

    files: tuple[str, ...]
    seed: int | None
    bindings: tuple[str, ...]
    faults: tuple[str, ...]
    properties_file: str | None
    until: float | None
    por: bool
    hashing: bool


def build_explorer(spec: SearchSpec, max_runs: int | None = None) -> Explorer:
    """The Explorer of `spec` (the same loading as `aop verify`'s, in a worker process)."""
    import argparse

    from aop.cli_verify import load_search

    args = argparse.Namespace(files=list(spec.files), seed=spec.seed, bindings=list(spec.bindings) or None,
                              fault=list(spec.faults) or None, properties=spec.properties_file)
    scenario, properties = load_search(args)
    return Explorer(scenario, properties, until=spec.until, max_runs=max_runs, por=spec.por,
                    hashing=spec.hashing, faults=spec.faults)


def explore_subtree(spec: SearchSpec, prefix: list[int], max_runs: int | None) -> dict:
    """Run in a worker: the search below `prefix`; plain data back."""
    explorer = build_explorer(spec, max_runs)
    report = explorer.explore(roots=[prefix])
    cx = report.counterexample
    return {"runs": report.runs, "pruned": report.pruned, "decisions": report.decisions,
            "max_depth": report.max_depth, "states": report.states, "complete": report.complete,
            "violations": report.violations, "peak_rss_mb": report.peak_rss_mb,
            "counterexample": None if cx is None else {
                "decisions": cx.decisions, "end_time": cx.end_time,
                "violation": (cx.violation.kind, cx.violation.time, cx.violation.message)}}


def explore_on_dask(spec: SearchSpec, explorer: Explorer, workers: int, scheduler: str | None = None) -> Report:
    """The search of `explorer` (built from `spec`), its open subtrees on a Dask cluster: a
    LocalCluster of `workers` processes, or the one at `scheduler`."""
    import logging

    from dask.distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)     # the cluster's own chatter
    start = time.perf_counter()
    report = explorer.explore(split=SPLIT_PER_WORKER * workers)
    prefixes = explorer.open_prefixes
    if not prefixes:
        return report
    budget = None
    if explorer.max_runs is not None:
        left = max(explorer.max_runs - report.runs, 0)
        budget = max(left // len(prefixes), 1)
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        with Client(cluster if cluster is not None else scheduler) as client:
            futures = client.map(explore_subtree, [spec] * len(prefixes), prefixes, [budget] * len(prefixes),
                                 pure=False)
            results = client.gather(futures)
    finally:
        if cluster is not None:
            cluster.close()
    for r in results:
        report.runs += r["runs"]
        report.pruned += r["pruned"]
        report.decisions += r["decisions"]
        report.max_depth = max(report.max_depth, r["max_depth"])
        report.states += r["states"]
        report.complete = report.complete and r["complete"]
        report.violations += r["violations"]
        report.peak_rss_mb = max(report.peak_rss_mb, r["peak_rss_mb"])
        cx = r["counterexample"]
        if cx is not None:
            best = report.counterexample
            if best is None or len(cx["decisions"]) < len(best.decisions):
                report.counterexample = RunOutcome(list(cx["decisions"]), Violation(*cx["violation"]), False,
                                                   cx["end_time"])
    report.wall_s = time.perf_counter() - start
    return report


__all__ = ["SearchSpec", "build_explorer", "explore_on_dask", "explore_subtree"]
