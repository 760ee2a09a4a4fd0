"""A disk that fills up: every output file the package opens takes a few bytes, then fails with
ENOSPC, as a full file system does. Shared by the output-safety tests (test_outputs.py,
test_issue18_audit.py)."""

from __future__ import annotations

import errno
import io
import os

from aop import outputs


class FullDisk(io.RawIOBase):
    """A raw file that takes `room` bytes, then fails as a full disk does."""

    def __init__(self, fd: int, room: int):
        self.fd, self.room = fd, room

    def writable(self) -> bool:
        return True

    def write(self, data) -> int:
        if len(data) > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(data)
        return len(data)

    def close(self) -> None:
        if not self.closed:
            os.close(self.fd)
        super().close()


def fill_disk(monkeypatch, room: int = 2000) -> None:
    """Every output file the package opens (outputs.os.fdopen for writing) takes `room` bytes, then
    the disk is full; files opened for reading are untouched (inputs are read through the same os)."""
    real = outputs.os.fdopen
    monkeypatch.setattr(outputs.os, "fdopen",
                        lambda fd, mode, *a, **k: io.BufferedWriter(FullDisk(fd, room), buffer_size=4096)
                        if "w" in mode else real(fd, mode, *a, **k))
