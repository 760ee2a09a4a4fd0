"""Reading an input file (a program, a scenario, a terrain) with bounds.

`read_input(path, limit)` refuses what is not a regular file — a device such as /dev/zero reads for
ever, a FIFO blocks the open until a writer comes — without opening it blocking, and refuses a file
larger than `limit` bytes instead of reading it whole. Both are `InputFileError`s whose message says
what is wrong, for the caller to locate (`path: error: message`).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

DEFAULT_INPUT_LIMIT_BYTES = 1_000_000
"""The largest input file read by default (1 MB; a bundled scenario is about 5 kB, a program 10 kB)."""


class InputFileError(OSError):
    """An input file that is not read: not a regular file, too large, or unreadable."""


def read_input(path: str | os.PathLike[str], limit: int = DEFAULT_INPUT_LIMIT_BYTES) -> bytes:
    """The bytes of the regular file at `path`, at most `limit` of them; InputFileError otherwise
    (FileNotFoundError and IsADirectoryError, both OSErrors, for those cases)."""
    path = Path(path)
    info = os.stat(path)                     # follows a symbolic link; never opens the file
    if stat.S_ISDIR(info.st_mode):
        raise IsADirectoryError(21, "is a directory", str(path))
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"not a regular file ({_kind(info.st_mode)}); give a file")
    if info.st_size > limit:
        raise InputFileError(f"too large: {info.st_size} bytes, more than the limit of {limit} bytes")
    # O_NONBLOCK: a FIFO swapped in since the stat must not block the open; fstat checks again
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as stream:
        if not stat.S_ISREG(os.fstat(stream.fileno()).st_mode):
            raise InputFileError("not a regular file; give a file")
        data = stream.read(limit + 1)
    if len(data) > limit:
        raise InputFileError(f"too large: more than the limit of {limit} bytes")
    return data


def why_not_a_file(path: str | os.PathLike[str]) -> str | None:
    """None if `path` is a regular file (or a link to one), else why not — "no such file", "a
    directory", "not a regular file (a FIFO)"... — found with stat, nothing opened."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return f"cannot read: {exc.strerror or exc}"
    if stat.S_ISDIR(info.st_mode):
        return "a directory, not a file"
    if not stat.S_ISREG(info.st_mode):
        return f"not a regular file ({_kind(info.st_mode)})"
    return None


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a file"


__all__ = ["DEFAULT_INPUT_LIMIT_BYTES", "InputFileError", "read_input", "why_not_a_file"]
