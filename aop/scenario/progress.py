"""A one-line progress bar on a terminal: simulated time over the duration, and the realtime factor.

It is the only part of a run besides `wall_time_s` that reads the wall clock, and it writes only to
its stream (stderr), never to the trace or the summary. The drawing is aop.progress.LineBar's.
"""

from __future__ import annotations

import time
from typing import TextIO

from aop.progress import BAR_WIDTH, LineBar

__all__ = ["BAR_WIDTH", "REDRAW_INTERVAL_S", "ProgressBar"]

REDRAW_INTERVAL_S = 0.1     # wall seconds between redraws


class ProgressBar(LineBar):
    """`bar(sim_time, duration, wall_elapsed)` redraws `[#####.....]  42.0/300.0 s  1234x` in place
    (at most every REDRAW_INTERVAL_S of wall time, and always at the end); `close()` ends the line."""

    def __init__(self, stream: TextIO, label: str = ""):
        super().__init__(stream, label)
        self._last_draw = -1.0

    def __call__(self, sim_time: float, duration: float, wall_elapsed: float) -> None:
        now = time.perf_counter()
        done = sim_time >= duration
        if not done and now - self._last_draw < REDRAW_INTERVAL_S:
            return
        self._last_draw = now
        fraction = min(1.0, sim_time / duration) if duration > 0 else 1.0
        factor = sim_time / wall_elapsed if wall_elapsed > 0 else float("inf")
        self.draw(fraction, f"{sim_time:7.1f}/{duration:.1f} s  {factor:8.0f}x real time")
