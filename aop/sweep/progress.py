"""A one-line progress bar for a sweep on a terminal: runs done over the total, and failures.

Like the run's bar (aop.scenario.progress) it is an aop.progress.LineBar and writes only to its
stream, never to the results.
"""

from __future__ import annotations

from aop.progress import BAR_WIDTH, LineBar

__all__ = ["BAR_WIDTH", "SweepProgress"]


class SweepProgress(LineBar):
    """`bar(done, total, failed)` redraws `[#####.....]  3/8 runs  1 failed` in place; `close()` ends
    the line. Use it as the `progress` of `aop.sweep.run`."""

    def __call__(self, done: int, total: int, failed: int) -> None:
        failures = f"  {failed} failed" if failed else ""
        self.draw(done / total if total else 1.0, f"{done}/{total} runs{failures}")
