"""Located diagnostics, rendered the clang way: `path:line:col: error: message`, the line, a caret.

A `Diagnostic` carries the text of the line it points at, so it renders on its own; a
`DiagnosticError` carries a list of them and is the only exception the front end raises for bad input.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Literal, Sequence

from .ast import Span

Severity = Literal["error", "warning", "note"]

# Lines longer than this are shown as a window around the column, so a 40,000-character line
# does not flood the terminal.
_MAX_SHOWN = 160
_CONTEXT = 70


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One message about a source file; `span` is None for file-level problems (unreadable file)."""

    severity: Severity
    message: str
    path: str
    span: Span | None = None
    source_line: str | None = None
    notes: tuple[Diagnostic, ...] = ()

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def render(self) -> str:
        """The diagnostic as text: a header line, then (when located) the source line and a caret line."""
        if self.span is None:
            out = [f"{self.path}: {self.severity}: {self.message}"]
        else:
            out = [f"{self.path}:{self.span.line}:{self.span.col}: {self.severity}: {self.message}"]
            if self.source_line is not None:
                out.extend(_excerpt(self.source_line, self.span))
        out.extend(note.render() for note in self.notes)
        return "\n".join(out)


class DiagnosticError(Exception):
    """Bad input: one or more diagnostics (at least one of them an error)."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__(render_all(self.diagnostics))


def diagnostic(severity: Severity, message: str, span: Span, lines: Sequence[str],
               notes: Iterable[Diagnostic] = ()) -> Diagnostic:
    """A diagnostic at `span`, quoting its first line from `lines` (the file's lines, 0-based list)."""
    line = lines[span.line - 1] if 0 < span.line <= len(lines) else None
    return Diagnostic(severity, message, span.file, span, line, tuple(notes))


def render_all(diagnostics: Iterable[Diagnostic]) -> str:
    """All diagnostics, one after the other."""
    return "\n".join(d.render() for d in diagnostics)


def sort_key(d: Diagnostic) -> tuple:
    """Order by position in the file; file-level diagnostics first."""
    if d.span is None:
        return (0, 0)
    return (d.span.line, d.span.col)


def _printable(ch: str) -> str:
    # Control characters would garble the terminal; show a replacement mark of the same width.
    return ch if ch == "\t" or (ch >= " " and ch != "\x7f") else "\ufffd"


def _excerpt(line: str, span: Span) -> list[str]:
    """The source line (windowed if long) and the caret line under the span's first line."""
    start = max(span.col - 1, 0)
    start = min(start, len(line))
    end = span.end_col - 1 if span.end_line == span.line else len(line)
    end = max(min(end, len(line)), start + 1)
    prefix = ""
    if len(line) > _MAX_SHOWN:
        lo = max(0, start - _CONTEXT)
        hi = min(len(line), lo + _MAX_SHOWN)
        end = min(end, hi)
        prefix = "…" if lo > 0 else ""
        suffix = "…" if hi < len(line) else ""
        shown = prefix + line[lo:hi] + suffix
        start, end = start - lo + len(prefix), end - lo + len(prefix)
        line = shown
    text = "".join(_printable(c) for c in line)
    pad = "".join("\t" if c == "\t" else " " for c in text[:start])
    return [text, pad + "^" + "~" * max(end - start - 1, 0)]
