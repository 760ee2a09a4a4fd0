"""A one-line progress bar on a terminal: simulated time over the duration, and the realtime factor.

It is the only part of a run besides `wall_time_s` that reads the wall clock, and it writes only to
its stream (stderr), never to the trace or the summary.
"""

from __future__ import annotations

import time
from typing import TextIO

BAR_WIDTH = 30
REDRAW_INTERVAL_S = 0.1     # wall seconds between redraws


class ProgressBar:
    """`bar(sim_time, duration, wall_elapsed)` redraws `[#####.....]  42.0/300.0 s  1234x` in place
    (at most every REDRAW_INTERVAL_S of wall time, and always at the end); `close()` ends the line."""

    def __init__(self, stream: TextIO, label: str = ""):
        self.stream = stream
        self.label = label
        self._last_draw = -1.0
        self._drawn = False

    def __call__(self, sim_time: float, duration: float, wall_elapsed: float) -> None:
        now = time.perf_counter()
        done = sim_time >= duration
        if not done and now - self._last_draw < REDRAW_INTERVAL_S:
            return
        self._last_draw = now
        fraction = min(1.0, sim_time / duration) if duration > 0 else 1.0
        filled = int(round(fraction * BAR_WIDTH))
        factor = sim_time / wall_elapsed if wall_elapsed > 0 else float("inf")
        line = (f"\r{self.label}[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] "
                f"{sim_time:7.1f}/{duration:.1f} s  {factor:8.0f}x real time")
        self.stream.write(line)
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Finish the bar's line (nothing if it never drew)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
