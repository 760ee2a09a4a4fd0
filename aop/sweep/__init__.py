"""Parameter sweeps: many runs of a scenario, on one machine or on a Dask cluster (docs/sweeps.md).

    from aop.scenario import load
    from aop import sweep

    specs = sweep.plan(load("sim-steep-cooperative"), seeds=range(3),
                       settings={"guidance.z0_m": [8.0, 10.0], "guidance.lambda_m": [15.0, 20.0]})
    rows = sweep.run(specs, executor="local")          # or executor="dask", scheduler="tcp://..."
    print(sweep.format_table(sweep.summary_table(rows)))
    sweep.write_results(rows, "results.parquet")

`plan` validates every run's overrides before anything runs (SweepError); `run` returns one row per
run in the plan's order, a failed run included as a row with its error.
"""

from aop.sweep.executors import EXECUTORS, run
from aop.sweep.plan import RunSpec, SweepError, parse_seed_range, parse_setting, plan
from aop.sweep.plot import plot_summary
from aop.sweep.progress import SweepProgress
from aop.sweep.results import WALL_TIME_COLUMNS, comparable, read_results, write_results
from aop.sweep.table import SettingSummary, Stat, format_table, summary_table

__all__ = [
    "EXECUTORS", "WALL_TIME_COLUMNS", "RunSpec", "SettingSummary", "Stat", "SweepError", "SweepProgress",
    "comparable", "format_table", "parse_seed_range", "parse_setting", "plan", "plot_summary",
    "read_results", "run", "summary_table", "write_results",
]
