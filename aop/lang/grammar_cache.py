"""Keep the LALR tables Lark builds between processes, in a form that cannot run code.

Building the parser costs about 100 ms a process; loading the tables costs a third of it. Lark's own
`cache=` option (and `Lark.save`/`Lark.load`) pickle the parser, and unpickling a file runs whatever
it asks for, so this module does not use them. It stores the parser's `memo_serialize` data — only
dicts, lists, tuples, strings, numbers, booleans and None — as JSON (tuples and non-string keys
tagged), with a SHA-256 of the grammar, the options and the Lark and Python versions; Lark rebuilds
the parser from that data with `_load_from_dict`, which instantiates only its own classes.

Where: `AOP_CACHE_DIR`, else `$XDG_CACHE_HOME/aop`, else `~/.cache/aop`; `AOP_CACHE_DIR=""` turns
the cache off. The folder is made 0700. A folder or file that is a symbolic link, is not owned by the
user, or can be written by group or others is not used (the tables are built in memory, as they
are when the file is missing, damaged or of another grammar); files are opened with O_NOFOLLOW and
written under a temporary name then renamed, so no link is followed and no reader sees half a file.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import sys
import tempfile
from typing import Any, Callable

import lark
from lark import Lark
from lark.grammar import Rule
from lark.lexer import TerminalDef

FORMAT = 1
"""The layout of the cache file; part of its name, so another layout is never read."""

# Lark options a parser loaded from its tables may be given anew (not part of the stored data).
_LOAD_OPTIONS = frozenset({"postlex", "transformer", "lexer_callbacks", "use_bytes", "debug",
                           "g_regex_flags", "regex", "propagate_positions", "tree_class", "_plugins"})

_TUPLE, _PAIRS = "~tuple", "~pairs"


def cache_folder() -> str | None:
    """The folder setting (not checked): `AOP_CACHE_DIR`, `$XDG_CACHE_HOME/aop`, `~/.cache/aop`;
    None when the cache is turned off."""
    folder = os.environ.get("AOP_CACHE_DIR")
    if folder is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        folder = os.path.join(base, "aop")
    return folder or None


def _private(info: os.stat_result) -> bool:
    """Owned by this user and not writable by group or others."""
    return info.st_uid == os.geteuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def usable_folder(folder: str) -> bool:
    """Make `folder` (0700) if missing; True when it is a real folder, ours, not group/other-writable."""
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        info = os.lstat(folder)
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and _private(info)


def _digest(grammar: str, options: dict[str, Any]) -> str:
    stable = "".join(f"{k}={options[k]!r};" for k in sorted(options) if k not in _LOAD_OPTIONS)
    text = f"{FORMAT}\n{grammar}\n{stable}\n{lark.__version__}\n{sys.version_info[:2]}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def cache_path(folder: str) -> str:
    return os.path.join(folder, f"grammar-lark{lark.__version__}-py{sys.version_info[0]}{sys.version_info[1]}"
                                f"-v{FORMAT}.json")


# -------------------------------------------------------------------------------- JSON encoding

def _encode(value: Any) -> Any:
    if isinstance(value, dict):
        if all(type(k) is str for k in value) and not (len(value) == 1 and (_TUPLE in value or _PAIRS in value)):
            return {k: _encode(v) for k, v in value.items()}
        return {_PAIRS: [[_encode(k), _encode(v)] for k, v in value.items()]}
    if isinstance(value, tuple):
        return {_TUPLE: [_encode(v) for v in value]}
    if isinstance(value, list):
        return [_encode(v) for v in value]
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    raise TypeError(f"cannot store a {type(value).__name__} in the table cache")


def _hashable(value: Any) -> Any:
    return tuple(_hashable(v) for v in value) if isinstance(value, list) else value


def _decode_object(obj: dict) -> Any:
    if len(obj) == 1:
        if _TUPLE in obj:
            return tuple(obj[_TUPLE])
        if _PAIRS in obj:
            return {_hashable(k): v for k, v in obj[_PAIRS]}
    return obj


# ------------------------------------------------------------------------------ load and store

def _read(path: str) -> bytes | None:
    """The file's bytes when it is a regular file of ours that others cannot write; else None."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or not _private(info) or info.st_size > 64 * 1024 * 1024:
            return None
        with os.fdopen(fd, "rb") as stream:
            fd = -1
            return stream.read()
    except OSError:
        return None
    finally:
        if fd >= 0:
            os.close(fd)


def _load(path: str, digest: str, load_options: dict[str, Any]) -> Lark | None:
    raw = _read(path)
    if raw is None:
        return None
    try:
        stored = json.loads(raw, object_hook=_decode_object)
        if not isinstance(stored, dict) or stored.get("sha256") != digest:
            return None
        return Lark._load_from_dict(stored["data"], stored["memo"], **load_options)
    except Exception:   # a damaged or foreign file: build the tables instead
        return None


def _store(path: str, folder: str, digest: str, parser: Lark) -> None:
    data, memo = parser.memo_serialize([TerminalDef, Rule])
    data["options"] = {k: v for k, v in data["options"].items() if k not in _LOAD_OPTIONS}
    try:
        text = json.dumps({"sha256": digest, "data": _encode(data), "memo": _encode(memo)},
                          separators=(",", ":"))
    except (TypeError, ValueError):
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=".grammar.", suffix=".tmp", dir=folder)   # 0600, a new name
    except OSError:
        return
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(tmp, path)     # replaces a link itself, never its target
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass


def cached_lark(grammar: str, build: Callable[[], Lark], load_options: dict[str, Any],
                options: dict[str, Any]) -> Lark:
    """The parser of `grammar`: loaded from the cache when a trusted file of this grammar and
    `options` is there, else `build()` (and stored for the next process when the folder is usable).
    `load_options` are the options given anew to a loaded parser (its transformer)."""
    folder = cache_folder()
    if folder is None or not usable_folder(folder):
        return build()
    path = cache_path(folder)
    digest = _digest(grammar, options)
    parser = _load(path, digest, load_options)
    if parser is not None:
        return parser
    parser = build()
    _store(path, folder, digest, parser)
    return parser
