"""Shared helpers for the benchmark modules: timing and the result row."""

from __future__ import annotations

import time
from typing import Callable


def best_time(fn: Callable[[], object], repeat: int) -> float:
    """The best wall time of `repeat` calls of `fn`, in seconds (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def row(name: str, value: float, unit: str, anchor: str | None = None,
        anchor_value: float | None = None, higher_is_better: bool = True) -> dict:
    """One result row; `ratio` > 1 always means ours is better than the anchor."""
    ratio = None
    if anchor_value:
        ratio = value / anchor_value if higher_is_better else anchor_value / value
    return {"name": name, "value": value, "unit": unit, "anchor": anchor,
            "anchor_value": anchor_value, "ratio": ratio}
