"""The summary of a sweep by setting: mean ± standard deviation of the metrics over seeds and terrains.

    table = summary_table(rows)
    print(format_table(table))

Rows with the same `set.*` values form one group, in the order the groups first appear. A group's
statistics use its successful runs only (failed runs are counted apart); the standard deviation is
the sample one (n − 1), None for a single run. `collided` is a rate: the fraction of runs that
collided, `surfaced` likewise. A metric a run did not produce (None) is left out of that metric's
statistics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from aop.sweep.results import is_number

TABLE_METRICS = ("collided", "surfaced", "min_clearance_m", "altitude_p05_m", "mean_altitude_m",
                 "altitude_rms_error_m", "max_pitch_deg", "surface_time_s", "course_fraction",
                 "pitch_reversals", "realtime_factor")
"""The metrics of the table, in column order (`collided` and `surfaced` as rates)."""

RATE_METRICS = frozenset({"collided", "surfaced"})
"""Boolean metrics, shown as the fraction of runs for which they hold."""

_HEADINGS = {"collided": "collided rate", "surfaced": "surfaced rate", "realtime_factor": "realtime factor*"}


@dataclass(frozen=True)
class Stat:
    """Mean and sample standard deviation of `n` values (std None when n < 2; both None when n = 0)."""

    mean: float | None
    std: float | None
    n: int


@dataclass(frozen=True)
class SettingSummary:
    """One setting's line of the table: its values, how many runs and failures, and each metric."""

    settings: dict[str, Any]
    runs: int
    failed: int
    metrics: dict[str, Stat]


def stat(values: Iterable[float]) -> Stat:
    """The Stat of `values` (sample standard deviation, n − 1)."""
    data = [float(v) for v in values]
    n = len(data)
    if n == 0:
        return Stat(None, None, 0)
    mean = math.fsum(data) / n
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in data) / (n - 1)) if n > 1 else None
    return Stat(mean, std, n)


def summary_table(rows: Iterable[Mapping[str, Any]],
                  metrics: tuple[str, ...] = TABLE_METRICS) -> list[SettingSummary]:
    """Group `rows` by their `set.*` values and summarize `metrics` over each group's successful
    runs; a group with no successful run has Stats with n = 0."""
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    settings_of: dict[tuple, dict[str, Any]] = {}
    for row in rows:
        setting = {k[len("set."):]: v for k, v in row.items() if k.startswith("set.")}
        key = tuple((k, repr(v)) for k, v in setting.items())
        groups.setdefault(key, []).append(row)
        settings_of.setdefault(key, setting)
    table = []
    for key, members in groups.items():
        ok = [r for r in members if r.get("status") == "ok"]
        stats = {}
        for metric in metrics:
            values = [r.get(metric) for r in ok]
            if metric in RATE_METRICS:
                values = [float(v) for v in values if isinstance(v, bool)]
            stats[metric] = stat(v for v in values if is_number(v))
        table.append(SettingSummary(settings_of[key], len(members), len(members) - len(ok), stats))
    return table


def setting_label(settings: Mapping[str, Any]) -> str:
    """`z0_m=8, lambda_m=15`: a short label of a setting (the last part of each dotted key, the whole
    key where two keys end alike)."""
    if not settings:
        return "(scenario as given)"
    short = [k.rsplit(".", 1)[-1] for k in settings]
    names = [s if short.count(s) == 1 else k for s, k in zip(short, settings)]  # full key if ambiguous
    return ", ".join(f"{n}={_value(v)}" for n, v in zip(names, settings.values()))


def _value(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def format_stat(s: Stat, metric: str) -> str:
    """`mean ± std` with a precision fit for the metric; `-` when there is no value."""
    if s.mean is None:
        return "-"
    digits = 0 if metric in ("realtime_factor",) else 1 if metric in ("pitch_reversals", "max_pitch_deg",
                                                                      "surface_time_s") else 2 \
        if metric in RATE_METRICS or metric == "course_fraction" else 3
    text = f"{s.mean:.{digits}f}"
    return f"{text} ± {s.std:.{digits}f}" if s.std is not None else text


def format_table(table: list[SettingSummary], metrics: tuple[str, ...] = TABLE_METRICS) -> str:
    """The table as aligned text: one line per setting, `mean ± std` per metric; a footnote marks
    the realtime factor as wall-clock dependent."""
    headings = ["setting", "runs", "failed", *(_HEADINGS.get(m, m) for m in metrics)]
    lines = [[setting_label(s.settings), str(s.runs), str(s.failed),
              *(format_stat(s.metrics[m], m) for m in metrics)] for s in table]
    widths = [max(len(h), *(len(line[i]) for line in lines)) if lines else len(h)
              for i, h in enumerate(headings)]

    def render(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    out = [render(headings), render(["-" * w for w in widths]), *(render(line) for line in lines)]
    if "realtime_factor" in metrics:
        out.append("* wall-clock dependent: differs between machines, executors and runs")
    return "\n".join(out)
