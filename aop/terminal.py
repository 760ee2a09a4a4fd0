"""What the command line prints is shown, never obeyed: control characters are made visible.

A scenario's strings (its name, agent names, paths) and a file's lines reach the terminal in
summaries and error messages; an escape sequence among them could retitle the window, hide text or
rewrite the screen. `printable` turns every C0/C1 control character (but newline, tab and the
carriage return the progress bar draws with) and the bidirectional overrides into a visible `\\xNN`
/ `\\uNNNN` escape; `SafeStream` applies it to everything written to a text stream.

A reader that stops reading (`aop run ... | head`) closes the pipe under stdout; like any Unix
tool, the command then ends quietly: `quiet_broken_pipe` points stdout at the null device (so that
the interpreter's last flush has nowhere to fail) and gives the status a shell reports for a tool
ended by SIGPIPE, 141.
"""

from __future__ import annotations

import os
import sys
from typing import Any, TextIO

EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE: what a shell reports for `yes | head`'s `yes`."""

_KEEP = {"\n", "\t", "\r"}
_BIDI = [*range(0x202A, 0x202F), *range(0x2066, 0x206A)]
_TABLE = {code: f"\\x{code:02x}" for code in [*range(0x00, 0x20), *range(0x7F, 0xA0)] if chr(code) not in _KEEP}
_TABLE.update({code: f"\\u{code:04x}" for code in _BIDI})


def printable(text: str) -> str:
    """`text` with control characters and bidirectional overrides shown as escapes."""
    return text.translate(_TABLE)


class SafeStream:
    """A text stream whose `write` passes `printable(text)` on; everything else is the stream's."""

    def __init__(self, stream: TextIO):
        self._stream = stream

    def write(self, text: str) -> int:
        self._stream.write(printable(text))
        return len(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def quiet_broken_pipe() -> int:
    """stdout's reader has gone: send what is still buffered, and anything after, to the null
    device instead of failing with BrokenPipeError; returns EXIT_BROKEN_PIPE."""
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)
    except (OSError, ValueError, AttributeError):   # stdout without a file descriptor (a test's capture)
        pass
    return EXIT_BROKEN_PIPE
