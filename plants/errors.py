"""The world's bad-input exception: every error about a user's file carries (path, line, message).

The CLI catches `InputError`, prints `err.render()` on stderr and exits with status 2, so a user sees
`path:line: error: message` and never a traceback.
"""

from __future__ import annotations

from os import PathLike


class InputError(ValueError):
    """Bad user input (a terrain CSV, a sonar or plant configuration) located in a file.

    `path` is the file as the user named it (a string, or "<input>" when there is no file), `line` the
    1-based line number of the offending line, or 0 when the problem concerns the whole file (for
    example an empty or unreadable file), and `message` a sentence saying what is wrong and, where it
    helps, what to do instead.
    """

    def __init__(self, path: str | PathLike[str], line: int, message: str) -> None:
        self.path = str(path)
        self.line = int(line)
        self.message = message
        super().__init__(self.render())

    def render(self) -> str:
        """The error as `path:line: error: message` (`path: error: message` when `line` is 0)."""
        where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        return f"{where}: error: {self.message}"

    def __reduce__(self):  # keep the three fields when pickled (multiprocessing, pytest-xdist)
        return (type(self), (self.path, self.line, self.message))
