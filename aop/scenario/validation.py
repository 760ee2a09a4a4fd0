"""A strict, declarative TOML-to-dataclass validator that reports every problem with its line.

A section of a scenario is a frozen, keyword-only dataclass whose fields are declared with `option(...)`:
the field's type hint says what TOML value it takes, the option says its default (none = required),
its unit, its documentation and its range. `Builder.build(cls, table, path)` turns a parsed TOML table
into an instance, collecting a `Problem` for every unknown key, missing required key, wrong type and
out-of-range value instead of stopping at the first. A section can add checks across its own fields
with a classmethod `invariants(values) -> Iterable[tuple[KeyPath, str]]`, where `values` maps each field
that converted (or has a default) to its value and the key paths are relative to the section; it runs
even when other fields are wrong, so all problems are reported at once.

Supported field types: `bool`, `int`, `float` (an integer is accepted; nan/inf are not), `str`,
`typing.Literal[...]` of strings, `pathlib.Path` (a string resolved against the scenario's folder),
`X | None` (None only as a default: TOML has no null), `tuple[X, ...]` and `tuple[X, Y]` (arrays),
`Mapping[str, X]` (a table of named entries), `Param` (a number, boolean or string) and nested
section dataclasses (tables). A field can also name its own converter with `option(convert=...)`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from aop.input_files import why_not_a_file
from aop.scenario.toml_locate import KeyPath, format_key_path, line_of

Param = bool | int | float | str
"""A value of a free-form `params` table: TOML numbers, booleans and strings only."""

INVALID = object()
"""What a builder returns for a value it has reported a problem about."""

OVERRIDE_SOURCE = "<override>"
"""The `path` of a problem caused by a value given through `Scenario.with_overrides`."""


@dataclasses.dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario: where (`path` of the file, 1-based `line`, 0 = no line),
    which key (`key`, a dotted key path, "" for the whole file) and what (`message`)."""

    path: str
    line: int
    key: str
    message: str

    def render(self) -> str:
        """`path:line: error: key: message` (without `:line` when the line is 0, without `key: ` when
        the problem is about the whole file)."""
        where = f"{self.path}:{self.line}" if self.line > 0 else self.path
        what = f"{self.key}: {self.message}" if self.key else self.message
        return f"{where}: error: {what}"


class ScenarioError(ValueError):
    """A scenario that cannot be used; `problems` lists all that was found, in file order.

    `str(error)` is the rendered problems, one `path:line: error: key: message` per line, ready for
    stderr; `items` gives them as `(path, line, message)` tuples with the key inside the message.
    """

    def __init__(self, problems: Iterable[Problem]) -> None:
        # file order first (whole-file problems at the top), then the problems of override values
        self.problems: list[Problem] = sorted(problems, key=lambda p: (p.path == OVERRIDE_SOURCE, p.line))
        super().__init__("\n".join(problem.render() for problem in self.problems))

    @property
    def items(self) -> list[tuple[str, int, str]]:
        """The problems as `(path, line, message)`, the message naming the key."""
        return [(p.path, p.line, f"{p.key}: {p.message}" if p.key else p.message) for p in self.problems]

    def __reduce__(self):  # keep the problems when pickled (multiprocessing sweeps, pytest-xdist)
        return (type(self), (self.problems,))


def option(default: object = dataclasses.MISSING, *, doc: str, unit: str = "",
           default_factory: Callable[[], object] | None = None, gt: float | None = None,
           ge: float | None = None, lt: float | None = None, le: float | None = None,
           what: str = "", min_items: int = 0, must_exist: bool = False, key_pattern: str = "",
           convert: Callable[[Builder, object, KeyPath], object] | None = None) -> typing.Any:
    """Declare a scenario field: no `default` (and no `default_factory`) makes it required.

    `gt`/`ge`/`lt`/`le` bound a number (or each number of an array); `what` names the kind of a
    `Literal` choice in messages ("guidance mode"); `min_items` bounds an array's or table's length;
    `must_exist` requires a `Path` to name an existing file; `key_pattern` is a regular expression the
    names of a `Mapping` field must match; `convert(builder, value, path)` replaces the type-driven
    conversion. `doc` and `unit` are the documentation (docs/scenarios.md lists the same).
    """
    metadata = dict(doc=doc, unit=unit, gt=gt, ge=ge, lt=lt, le=le, what=what, min_items=min_items,
                    must_exist=must_exist, key_pattern=key_pattern, convert=convert)
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def internal(default: object = None, default_factory: Callable[[], object] | None = None) -> typing.Any:
    """A dataclass field that is not a TOML key (the loader fills it in)."""
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, compare=False, repr=False,
                                 metadata={"internal": True})
    return dataclasses.field(default=default, compare=False, repr=False, metadata={"internal": True})


def toml_fields(cls: type) -> list[dataclasses.Field]:
    """The fields of a section dataclass that are TOML keys, in declaration order."""
    return [f for f in dataclasses.fields(cls) if not f.metadata.get("internal")]


def is_required(field: dataclasses.Field) -> bool:
    """Whether a TOML field has no default."""
    return field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING


def toml_type_name(value: object) -> str:
    """The TOML name of a parsed value's type, for messages."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple):
        return "array"
    if isinstance(value, dict):
        return "table"
    return type(value).__name__  # dates and times


def shown(value: object) -> str:
    """A short rendering of a value for a message."""
    text = repr(value) if isinstance(value, str) else str(value).lower() if isinstance(value, bool) else str(value)
    return text if len(text) <= 40 else text[:37] + "..."


def number_text(value: float) -> str:
    """A number for a message: an integer in full (100000000, not 1e+08), a float as `:g`."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return f"{value:g}"


class Builder:
    """Converts parsed TOML into section dataclasses, collecting problems.

    `lines` maps key paths to lines (from `toml_locate.locate_keys`); `source` is the file as the user
    named it; `base_dir` is where relative paths are resolved; a key path under one of
    `override_paths` came from `Scenario.with_overrides` and is reported against `OVERRIDE_SOURCE`.
    """

    def __init__(self, lines: Mapping[KeyPath, int], source: str, base_dir: Path,
                 override_paths: Iterable[KeyPath] = ()) -> None:
        self.lines = dict(lines)
        self.source = source
        self.base_dir = base_dir
        self.override_paths = tuple(override_paths)
        self.problems: list[Problem] = []

    def error(self, path: KeyPath, message: str) -> object:
        """Record a problem about the key at `path`; returns INVALID for convenience."""
        # a path under an override, or a table an override created on the way to its key
        if any(path[:len(o)] == o or o[:len(path)] == path for o in self.override_paths if path):
            self.problems.append(Problem(OVERRIDE_SOURCE, 0, format_key_path(path), message))
        else:
            self.problems.append(Problem(self.source, line_of(self.lines, path), format_key_path(path), message))
        return INVALID

    # -- tables ------------------------------------------------------------------------------------

    def build(self, cls: type, value: object, path: KeyPath) -> object:
        """An instance of the section dataclass `cls` from the TOML table `value`, or INVALID."""
        if not isinstance(value, dict):
            return self.error(path, f"expected a table, got {toml_type_name(value)} {shown(value)}")
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in toml_fields(cls)}
        valid = True
        for key in value:
            if key not in fields:
                self.error(path + (key,), unknown_key_message(key, list(fields)))
                valid = False
        arguments: dict[str, object] = {}
        for name, field in fields.items():
            if name in value:
                converted = self.convert(hints[name], field.metadata, value[name], path + (name,))
                if converted is INVALID:
                    valid = False
                else:
                    arguments[name] = converted
            elif is_required(field):
                kind = "table" if _is_section(_strip_none(hints[name])) else "key"
                self.error(path + (name,), f"missing required {kind}: {field.metadata['doc'].rstrip('.')}")
                valid = False
        # cross-field checks see every field that converted (defaults for the absent ones, nothing for
        # the invalid ones), so they are reported together with the field problems
        values = dict(arguments)
        for name, field in fields.items():
            if name not in value and not is_required(field):
                values[name] = field.default if field.default_factory is dataclasses.MISSING else field.default_factory()
        checks = getattr(cls, "invariants", None)
        for relative, message in (checks(values) if checks else ()):
            self.error(path + tuple(relative), message)
            valid = False
        return cls(**arguments) if valid else INVALID

    # -- values ------------------------------------------------------------------------------------

    def convert(self, hint: object, meta: Mapping[str, object], value: object, path: KeyPath) -> object:
        """Convert one TOML value to the field type `hint`, checking the ranges in `meta`."""
        if meta.get("convert"):
            return meta["convert"](self, value, path)
        hint = _strip_none(hint)
        origin = typing.get_origin(hint)
        if hint == Param:
            if isinstance(value, bool | int | float | str):
                return self.check_number(value, meta, path) if isinstance(value, float) else value
            return self.error(path, f"expected a number, boolean or string, got {toml_type_name(value)}")
        if hint is bool:
            return value if isinstance(value, bool) else self.wrong_type(path, "a boolean", value)
        if hint is int:
            if isinstance(value, int) and not isinstance(value, bool):
                return self.check_range(value, meta, path)
            return self.wrong_type(path, "an integer", value)
        if hint is float:
            if isinstance(value, int | float) and not isinstance(value, bool):
                return self.check_number(float(value), meta, path)
            return self.wrong_type(path, "a number", value)
        if hint is str:
            return value if isinstance(value, str) else self.wrong_type(path, "a string", value)
        if hint is Path:
            return self.convert_path(value, meta, path)
        if origin is typing.Literal:
            return self.convert_choice(typing.get_args(hint), meta, value, path)
        if origin is tuple:
            return self.convert_array(typing.get_args(hint), meta, value, path)
        if origin in (Mapping, dict):
            return self.convert_mapping(typing.get_args(hint)[1], meta, value, path)
        if _is_section(hint):
            return self.build(hint, value, path)
        raise TypeError(f"unsupported scenario field type {hint!r} at {format_key_path(path)}")

    def wrong_type(self, path: KeyPath, expected: str, value: object) -> object:
        return self.error(path, f"expected {expected}, got {toml_type_name(value)} {shown(value)}")

    def check_number(self, value: float, meta: Mapping[str, object], path: KeyPath) -> object:
        if not math.isfinite(value):
            return self.error(path, f"must be a finite number, got {value}")
        return self.check_range(value, meta, path)

    def check_range(self, value: float, meta: Mapping[str, object], path: KeyPath) -> object:
        bounds = (("gt", value > _bound(meta, "gt"), "greater than"), ("ge", value >= _bound(meta, "ge"), "at least"),
                  ("lt", value < _bound(meta, "lt", math.inf), "less than"),
                  ("le", value <= _bound(meta, "le", math.inf), "at most"))
        for name, holds, words in bounds:
            if meta.get(name) is not None and not holds:
                return self.error(path, f"must be {words} {number_text(meta[name])}, got {number_text(value)}")
        return value

    def convert_choice(self, choices: tuple[str, ...], meta: Mapping[str, object], value: object,
                       path: KeyPath) -> object:
        if not isinstance(value, str):
            return self.wrong_type(path, "a string", value)
        if value in choices:
            return value
        what = meta.get("what") or "value"
        listed = ", ".join(repr(c) for c in choices)
        return self.error(path, f"unknown {what} {value!r}; expected one of {listed}")

    def convert_path(self, value: object, meta: Mapping[str, object], path: KeyPath) -> object:
        if not isinstance(value, str) or not value:
            return self.wrong_type(path, "a file name", value)
        resolved = Path(value).expanduser()
        resolved = resolved if resolved.is_absolute() else self.base_dir / resolved
        if meta.get("must_exist") and not resolved.is_file():
            why = why_not_a_file(resolved)
            if why == "no such file":
                return self.error(path, f"no such file {value!r} (relative paths are read from the scenario's folder)")
            return self.error(path, f"{value!r}: {why}")
        return resolved

    def convert_array(self, args: tuple[object, ...], meta: Mapping[str, object], value: object,
                      path: KeyPath) -> object:
        if not isinstance(value, list | tuple):
            return self.wrong_type(path, "an array", value)
        variadic = len(args) == 2 and args[1] is Ellipsis
        if not variadic and len(value) != len(args):
            return self.error(path, f"expected an array of {len(args)} items, got {len(value)}")
        if len(value) < int(meta.get("min_items") or 0):
            return self.error(path, f"expected at least {meta['min_items']} item(s), got {len(value)}")
        item_meta = {**meta, "convert": None, "min_items": 0}
        items = [self.convert(args[0] if variadic else args[i], item_meta, item, path + (i,))
                 for i, item in enumerate(value)]
        return INVALID if any(item is INVALID for item in items) else tuple(items)

    def convert_mapping(self, item_hint: object, meta: Mapping[str, object], value: object,
                        path: KeyPath) -> object:
        if not isinstance(value, dict):
            return self.wrong_type(path, "a table", value)
        if len(value) < int(meta.get("min_items") or 0):
            return self.error(path, f"expected at least {meta['min_items']} entr{'y' if meta['min_items'] == 1 else 'ies'}")
        pattern = str(meta.get("key_pattern") or "")
        item_meta = {**meta, "convert": None, "min_items": 0}
        result: dict[str, object] = {}
        valid = True
        for name, item in value.items():
            if pattern and not re.fullmatch(pattern, name):
                self.error(path + (name,), f"invalid name {name!r}: use letters, digits and underscores, starting with a letter")
                valid = False
                continue
            converted = self.convert(item_hint, item_meta, item, path + (name,))
            valid = valid and converted is not INVALID
            result[name] = converted
        return types.MappingProxyType(result) if valid else INVALID


def unknown_key_message(key: str, allowed: list[str]) -> str:
    """`unknown key 'z0'; did you mean 'z0_m'? (allowed: ...)`."""
    message = f"unknown key {key!r}"
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    if close:
        message += f"; did you mean {close[0]!r}?"
    return message + f" (allowed: {', '.join(allowed)})"


def _bound(meta: Mapping[str, object], name: str, missing: float = -math.inf) -> float:
    bound = meta.get(name)
    return missing if bound is None else float(bound)


def _strip_none(hint: object) -> object:
    """`X | None` → `X` (TOML has no null: None can only be a default)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = tuple(a for a in typing.get_args(hint) if a is not type(None))
        if len(args) == 1:
            return args[0]
        if set(args) == set(typing.get_args(Param)):
            return Param
    return hint


def _is_section(hint: object) -> bool:
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)
