"""The one-line progress bar on a terminal that `aop run` and `aop sweep` share.

`LineBar` draws `\r<label>[#####.....] <text>` in place and ends the line on `close()`; the run's bar
(aop.scenario.progress) and the sweep's (aop.sweep.progress) only decide when to draw and what
`text` says. It writes only to its stream (stderr), never to a trace, summary or results file.
"""

from __future__ import annotations

from typing import TextIO

BAR_WIDTH = 30


class LineBar:
    """A bar of BAR_WIDTH cells redrawn in place on `stream`, after `label`."""

    def __init__(self, stream: TextIO, label: str = ""):
        self.stream = stream
        self.label = label
        self._drawn = False

    def draw(self, fraction: float, text: str) -> None:
        """Redraw the bar `fraction` (0..1) full, followed by a space and `text`."""
        filled = int(round(fraction * BAR_WIDTH))
        self.stream.write(f"\r{self.label}[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {text}")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Finish the bar's line (nothing if it never drew)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
