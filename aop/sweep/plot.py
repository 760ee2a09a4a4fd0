"""A PNG of a sweep's summary table: one panel per metric, a bar per setting (mean) with the
standard deviation over seeds and terrains as its error bar. matplotlib's Agg canvas, no pyplot
state; the file is written atomically."""

from __future__ import annotations

import os
from pathlib import Path

from aop.sweep.results import AtomicOutput
from aop.sweep.table import TABLE_METRICS, SettingSummary, setting_label

_TITLES = {
    "collided": "collided rate",
    "min_clearance_m": "min clearance (m)",
    "mean_altitude_m": "mean altitude (m)",
    "altitude_rms_error_m": "altitude rms error (m)",
    "pitch_reversals": "pitch reversals",
    "realtime_factor": "realtime factor (wall clock)",
}


def plot_summary(table: list[SettingSummary], path: str | os.PathLike[str],
                 metrics: tuple[str, ...] = TABLE_METRICS, title: str = "") -> Path:
    """Draw `table` (from `summary_table`) to the PNG `path`, atomically; returns the path.
    Raises OSError when the file cannot be written, ImportError without matplotlib."""
    output = AtomicOutput(path)
    try:
        draw_to(table, output, metrics, title)
    finally:
        output.discard()
    return output.path


def draw_to(table: list[SettingSummary], output: AtomicOutput,
            metrics: tuple[str, ...] = TABLE_METRICS, title: str = "", *, commit: bool = True) -> None:
    """Draw `table` into the temporary file of `output` as a PNG, then commit it (unless
    `commit=False`: the caller commits it with other outputs, all or none)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    columns = 3
    rows = -(-len(metrics) // columns)
    labels = [setting_label(s.settings) for s in table]
    figure = Figure(figsize=(4.2 * columns, 0.6 + 3.4 * rows + 0.12 * max(map(len, labels), default=0)),
                    layout="constrained")
    FigureCanvasAgg(figure)
    positions = list(range(len(table)))
    for index, metric in enumerate(metrics):
        axes = figure.add_subplot(rows, columns, index + 1)
        stats = [s.metrics[metric] for s in table]
        means = [s.mean if s.mean is not None else 0.0 for s in stats]
        errors = [s.std if s.std is not None else 0.0 for s in stats]
        bars = axes.bar(positions, means, yerr=errors, capsize=3, color="tab:blue", alpha=0.8)
        if metric == "collided":   # a rate of 0 draws no bar: write the rates
            axes.bar_label(bars, labels=[f"{m:.2f}" if s.mean is not None else "" for m, s in zip(means, stats)],
                           fontsize=8)
        for x, s in zip(positions, stats):
            if s.mean is None:   # no successful run of this setting
                axes.annotate("n/a", (x, 0.0), ha="center", va="bottom", fontsize=8)
        axes.set_title(_TITLES.get(metric, metric), fontsize=10)
        axes.set_xticks(positions, labels, rotation=35, ha="right", fontsize=8)
        axes.grid(axis="y", alpha=0.3)
        if metric == "collided":
            axes.set_ylim(0.0, 1.05)
    runs = sum(s.runs for s in table)
    figure.suptitle(title or f"sweep of {runs} runs: mean ± std over seeds and terrains", fontsize=11)
    with output.filling() as tmp, open(tmp, "wb") as stream:   # a full disk names the figure
        figure.savefig(stream, format="png", dpi=100)
    if commit:
        output.commit()
