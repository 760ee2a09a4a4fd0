"""Shared helpers for the benchmark modules: timing and the result row."""

from __future__ import annotations

import time
from typing import Callable


def best_time(fn: Callable[[], object], repeat: int,
              clock: Callable[[], float] = time.process_time) -> float:
    """The best time of `repeat` calls of `fn`, in seconds (the least disturbed run): CPU time of
    this process by default, so other jobs on a loaded machine count as little as they can; pass
    `clock=time.perf_counter` for work done in other processes."""
    best = float("inf")
    for _ in range(repeat):
        start = clock()
        fn()
        best = min(best, clock() - start)
    return best


def row(name: str, value: float, unit: str, anchor: str | None = None,
        anchor_value: float | None = None, higher_is_better: bool = True) -> dict:
    """One result row; `ratio` > 1 always means ours is better than the anchor."""
    ratio = None
    if anchor_value:
        ratio = value / anchor_value if higher_is_better else anchor_value / value
    return {"name": name, "value": value, "unit": unit, "anchor": anchor,
            "anchor_value": anchor_value, "ratio": ratio}


# The printed table: fixed widths, so rows printed as they are measured stay aligned with the header.
COLUMNS = (("benchmark", 32, "<"), ("value", 11, ">"), ("unit", 16, "<"), ("anchor", 36, "<"),
           ("anchor value", 12, ">"), ("ratio", 8, ">"))


def _cell(text: str, width: int, align: str) -> str:
    if len(text) > width:           # a long name or unit never pushes the next columns to the right
        text = text[:width - 1] + "…"
    return f"{text:{align}{width}}"


def _line(cells: list[str]) -> str:
    return "  ".join(_cell(text, width, align) for text, (_, width, align) in zip(cells, COLUMNS)).rstrip()


def format_header() -> str:
    """The table's header line and a rule under it."""
    header = _line([name for name, _, _ in COLUMNS])
    return header + "\n" + "  ".join("-" * width for _, width, _ in COLUMNS)


def format_row(r: dict) -> str:
    """One row of the table; a row without an anchor shows "-" in the anchor's columns."""
    def number(value: float | None, spec: str) -> str:
        return "-" if value is None else format(value, spec)
    ratio = r.get("ratio")
    return _line([r["name"], number(r["value"], ".4g"), r["unit"], r.get("anchor") or "-",
                  number(r.get("anchor_value"), ".4g"),
                  number(ratio, ".2f" if ratio is None or abs(ratio) < 1e4 else ".2g")])
