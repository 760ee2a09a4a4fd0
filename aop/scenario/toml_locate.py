"""Line numbers for TOML key paths.

`tomllib` parses a document into plain dicts and lists and forgets where things were, so a validator
that wants to say `scenario.toml:12: error: guidance.z0_m: ...` needs a second, positional look at the
text. `locate_keys` scans a document that tomllib has already accepted and records the 1-based line on
which every key path is defined: table headers `[a.b]`, array-of-tables headers `[[a]]` (each element
gets its index), `key = value` lines with bare, quoted and dotted keys, the keys of inline tables and
the elements of arrays, however they are split across lines.

A key path is a tuple of table keys (str) and array indices (int), the shape a validator walks:
`("network", "links", 2)` is the third link, `("faults", 0, "spec")` the spec of the first
`[[faults]]` table.

The scanner is not a TOML parser: it trusts that the document is valid (run tomllib first) and only
tracks nesting, strings and comments well enough to count lines.
"""

from __future__ import annotations

import re
import tomllib

KeyPath = tuple[str | int, ...]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_BARE_KEY_FULL = re.compile(r"[A-Za-z0-9_-]+\Z")
_BARE_VALUE_END = frozenset(",]}#\n\r \t")
_TOML_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_TOML_AT_END = re.compile(r"\s*\(at end of document\)\s*$")


def locate_keys(text: str) -> dict[KeyPath, int]:
    """Map every key path defined in the TOML `text` to the 1-based line where it is defined.

    A table first mentioned as the prefix of a longer header or dotted key maps to that first mention,
    unless its own header appears later. `text` must be valid TOML; on invalid text the result is a
    best effort and the function still terminates.
    """
    return _Locator(text).run()


def line_of(lines: dict[KeyPath, int], path: KeyPath) -> int:
    """The line of `path`, else of its longest recorded prefix (its table), else 0 (the whole file)."""
    for end in range(len(path), 0, -1):
        line = lines.get(path[:end])
        if line is not None:
            return line
    return 0


def format_key_path(path: KeyPath) -> str:
    """Render a key path the way a user writes it: `network.links[2]`, `agents."odd name".module`."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
            continue
        key = part if _BARE_KEY_FULL.match(part) else '"' + part.replace("\\", "\\\\").replace('"', '\\"') + '"'
        text += f".{key}" if text else key
    return text


def toml_error_position(error: tomllib.TOMLDecodeError, text: str) -> tuple[int, str]:
    """Split tomllib's message into (line, message without the position).

    tomllib ends its messages with `(at line L, column C)` or `(at end of document)`; the column is
    kept in the message, the end of the document maps to the last line.
    """
    message = str(error)
    found = _TOML_POSITION.search(message)
    if found:
        line, column = int(found.group(1)), int(found.group(2))
        return line, f"{message[:found.start()]} (column {column})"
    found = _TOML_AT_END.search(message)
    if found:
        return max(1, text.count("\n") + (0 if text.endswith("\n") else 1)), f"{message[:found.start()]} (at end of file)"
    return 0, message


class _Locator:
    """One pass over the text, keeping the current table and the array-of-tables counters."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0
        self.line = 1
        self.lines: dict[KeyPath, int] = {}
        self.table: KeyPath = ()
        self.array_length: dict[KeyPath, int] = {}   # [[a]] headers seen so far, per resolved path
        self.array_current: dict[KeyPath, int] = {}  # index of the element [[a]] last opened

    # -- low-level movement ------------------------------------------------------------------------

    def at(self, offset: int = 0) -> str:
        index = self.pos + offset
        return self.text[index] if index < len(self.text) else ""

    def move_to(self, index: int) -> None:
        index = min(max(index, self.pos + 1), len(self.text))
        self.line += self.text.count("\n", self.pos, index)
        self.pos = index

    def skip_blanks(self) -> None:
        while self.at() in (" ", "\t"):
            self.pos += 1

    def skip_blanks_newlines_comments(self) -> None:
        while self.pos < len(self.text):
            char = self.at()
            if char in (" ", "\t", "\r"):
                self.pos += 1
            elif char == "\n":
                self.pos += 1
                self.line += 1
            elif char == "#":
                end = self.text.find("\n", self.pos)
                self.pos = len(self.text) if end < 0 else end
            else:
                return

    def skip_to_line_end(self) -> None:
        end = self.text.find("\n", self.pos)
        self.pos = len(self.text) if end < 0 else end

    # -- document structure ------------------------------------------------------------------------

    def run(self) -> dict[KeyPath, int]:
        while True:
            self.skip_blanks_newlines_comments()
            if self.pos >= len(self.text):
                return self.lines
            start = self.pos
            if self.text.startswith("[[", self.pos):
                self.pos += 2
                self.open_array_table(self.read_key())
                self.skip_to_line_end()
            elif self.at() == "[":
                self.pos += 1
                self.open_table(self.read_key())
                self.skip_to_line_end()
            else:
                self.key_value(self.table)
                self.skip_to_line_end()
            if self.pos == start:  # never loop on text we cannot read
                self.move_to(self.pos + 1)

    def resolve(self, parts: list[str]) -> KeyPath:
        """A header's key path, with the current index inserted after each array of tables."""
        path: KeyPath = ()
        for number, part in enumerate(parts):
            path += (part,)
            if number < len(parts) - 1 and path in self.array_current:
                path += (self.array_current[path],)
        return path

    def record_prefixes(self, path: KeyPath, line: int) -> None:
        for end in range(1, len(path)):
            self.lines.setdefault(path[:end], line)

    def open_table(self, parts: list[str]) -> None:
        path = self.resolve(parts)
        self.record_prefixes(path, self.line)
        self.lines[path] = self.line
        self.table = path

    def open_array_table(self, parts: list[str]) -> None:
        base = self.resolve(parts)
        index = self.array_length.get(base, 0)
        self.array_length[base] = index + 1
        self.array_current[base] = index
        self.record_prefixes(base, self.line)
        self.lines.setdefault(base, self.line)
        self.lines[base + (index,)] = self.line
        self.table = base + (index,)

    def key_value(self, table: KeyPath) -> None:
        line = self.line
        path = table + tuple(self.read_key())
        self.skip_blanks()
        if self.at() == "=":
            self.pos += 1
        self.record_prefixes(path, line)
        self.lines.setdefault(path, line)
        self.skip_blanks()
        self.read_value(path)

    # -- keys and values ---------------------------------------------------------------------------

    def read_key(self) -> list[str]:
        parts: list[str] = []
        while True:
            self.skip_blanks()
            char = self.at()
            if char == '"':
                end = self.basic_string_end(self.pos)
                token = self.text[self.pos:end]
                self.move_to(end)
                parts.append(_decode_quoted_key(token))
            elif char == "'":
                end = self.text.find("'", self.pos + 1)
                end = len(self.text) if end < 0 else end + 1
                parts.append(self.text[self.pos + 1:end - 1])
                self.move_to(end)
            else:
                found = _BARE_KEY.match(self.text, self.pos)
                if not found:
                    return parts
                parts.append(found.group())
                self.pos = found.end()
            self.skip_blanks()
            if self.at() != ".":
                return parts
            self.pos += 1

    def read_value(self, path: KeyPath) -> None:
        text, pos = self.text, self.pos
        if text.startswith('"""', pos):
            self.move_to(self.multiline_end(pos, '"""', escapes=True))
        elif text.startswith("'''", pos):
            self.move_to(self.multiline_end(pos, "'''", escapes=False))
        elif self.at() == '"':
            self.move_to(self.basic_string_end(pos))
        elif self.at() == "'":
            end = text.find("'", pos + 1)
            self.move_to(len(text) if end < 0 else end + 1)
        elif self.at() == "[":
            self.pos += 1
            self.read_array(path)
        elif self.at() == "{":
            self.pos += 1
            self.read_inline_table(path)
        else:
            end = pos
            while end < len(text) and text[end] not in _BARE_VALUE_END:
                end += 1
            self.pos = end

    def read_array(self, path: KeyPath) -> None:
        index = 0
        while self.pos < len(self.text):
            self.skip_blanks_newlines_comments()
            char = self.at()
            if char == "]":
                self.pos += 1
                return
            if char == ",":
                self.pos += 1
                index += 1
                continue
            start = self.pos
            self.lines.setdefault(path + (index,), self.line)
            self.read_value(path + (index,))
            if self.pos == start:
                self.move_to(self.pos + 1)

    def read_inline_table(self, path: KeyPath) -> None:
        while self.pos < len(self.text):
            self.skip_blanks_newlines_comments()
            char = self.at()
            if char == "}":
                self.pos += 1
                return
            if char == ",":
                self.pos += 1
                continue
            start = self.pos
            self.key_value(path)
            if self.pos == start:
                self.move_to(self.pos + 1)

    def basic_string_end(self, start: int) -> int:
        """Index just past the basic string opening at `start` (a single-line one: stops at newline)."""
        index = start + 1
        while index < len(self.text) and self.text[index] not in ('"', "\n"):
            index += 2 if self.text[index] == "\\" else 1
        return min(index + 1, len(self.text))

    def multiline_end(self, start: int, quotes: str, escapes: bool) -> int:
        index = start + 3
        while index < len(self.text):
            if escapes and self.text[index] == "\\":
                index += 2
            elif self.text.startswith(quotes, index):
                index += 3
                extra = 0  # up to two quote characters may stand just before the closing delimiter
                while extra < 2 and index < len(self.text) and self.text[index] == quotes[0]:
                    index += 1
                    extra += 1
                return index
            else:
                index += 1
        return len(self.text)


def _decode_quoted_key(token: str) -> str:
    """Decode a quoted key exactly as TOML does, by letting tomllib read it."""
    try:
        return next(iter(tomllib.loads(f"{token} = 0")))
    except (tomllib.TOMLDecodeError, StopIteration):
        return token.strip('"')


def line_deeper_than(text: str, limit: int) -> int:
    """The 1-based line where brackets and braces first nest deeper than `limit` (outside strings
    and comments, as far as a quick scan can tell), or 0. It locates a "nested too deep" error
    without recursion, for documents too deep for tomllib or for the validator."""
    depth, line, quote, index = 0, 1, "", 0
    while index < len(text):
        char = text[index]
        if char == "\n":
            line += 1
        if quote:
            if char == "\\" and quote == '"':
                index += 1
            elif char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char == "#":
            end = text.find("\n", index)
            index = len(text) if end < 0 else end
            continue
        elif char in "[{":
            depth += 1
            if depth > limit:
                return line
        elif char in "]}":
            depth = max(0, depth - 1)
        index += 1
    return 0
