"""A one-line progress bar for a sweep on a terminal: runs done over the total, and failures.

Like the run's bar (aop.scenario.progress) it writes only to its stream, never to the results.
"""

from __future__ import annotations

from typing import TextIO

BAR_WIDTH = 30


class SweepProgress:
    """`bar(done, total, failed)` redraws `[#####.....]  3/8 runs  1 failed` in place; `close()` ends
    the line. Use it as the `progress` of `aop.sweep.run`."""

    def __init__(self, stream: TextIO, label: str = ""):
        self.stream = stream
        self.label = label
        self._drawn = False

    def __call__(self, done: int, total: int, failed: int) -> None:
        fraction = done / total if total else 1.0
        filled = int(round(fraction * BAR_WIDTH))
        failures = f"  {failed} failed" if failed else ""
        self.stream.write(f"\r{self.label}[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] "
                          f"{done}/{total} runs{failures}")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Finish the bar's line (nothing if it never drew)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
