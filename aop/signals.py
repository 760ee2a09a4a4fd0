"""SIGTERM and SIGHUP end a command the way Ctrl-C does.

`timeout`, a closed terminal or a batch system stop a run with SIGTERM or SIGHUP; by default Python
dies on them at once and leaves the temporary output files behind. Within `terminating_as_interrupt`
each of them raises `Terminated` (a KeyboardInterrupt) where the program is, so the commands' Ctrl-C
path runs: temporary files removed, `error: interrupted; no output file was written`. The command
then exits 128 + the signal number, as a shell reports a process killed by it.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


class Terminated(KeyboardInterrupt):
    """The process received `signum` (SIGTERM or SIGHUP)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Received:
    """The signal number received within the block, or None."""

    signum: int | None = None


@contextlib.contextmanager
def terminating_as_interrupt() -> Iterator[Received]:
    """Within the block SIGTERM/SIGHUP raise Terminated; the previous handlers come back after it.
    Outside the main thread (where Python cannot set handlers) nothing changes."""
    received = Received()
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def handler(signum: int, frame: object) -> None:
        if received.signum is None:       # the first one interrupts; a second during cleanup waits
            received.signum = signum
            raise Terminated(signum)

    previous = {signum: signal.signal(signum, handler) for signum in SIGNALS}
    try:
        yield received
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
