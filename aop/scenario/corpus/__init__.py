"""The bundled terrain corpus: bed profiles of every terrain kind, several seeds each, as CSV files.

    from aop.scenario import corpus
    corpus.names("vehicle")                 # ['vehicle/canyon-1', ...]
    bed = corpus.load("vehicle/canyon-1")   # a Terrain (Terrain.from_csv)
    corpus.select("tank")                   # the tank courses, as Profile records
    corpus.expand("corpus:vehicle/steep-*") # the names a --terrain shortcut stands for

The files live in `vehicle/` and `tank/` beside this module; `manifest.json` records, for each,
the kind, seed and parameters that made it (`aop terrain make KIND --seed N --set ...` remakes it),
its SHA-256 and its depth range. `scripts/make_corpus.py` regenerates all of it; docs/terrain.md
describes the kinds and lists the profiles.
"""

from __future__ import annotations

import fnmatch
import importlib.resources
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

PREFIX = "corpus:"
"""A `--terrain` value starting with this names corpus profiles instead of a file."""

SCALES = ("vehicle", "tank")


class CorpusError(ValueError):
    """A name or pattern that matches no profile of the corpus."""


@dataclass(frozen=True)
class Profile:
    """One profile of the corpus: `name` is `SCALE/KIND-SEED`; `params` the kind's parameters that
    differ from their defaults; `path` the CSV file."""

    name: str
    scale: str
    kind: str
    seed: int
    params: Mapping[str, Any]
    sha256: str
    length_m: float
    min_depth_m: float
    max_depth_m: float
    vertices: int

    @property
    def path(self) -> Path:
        return folder() / f"{self.name}.csv"


def folder() -> Path:
    """The folder holding the corpus (its `vehicle/` and `tank/` folders and `manifest.json`)."""
    return Path(str(importlib.resources.files("aop.scenario.corpus")))


@lru_cache(maxsize=1)
def profiles() -> tuple[Profile, ...]:
    """Every profile of the corpus, in name order, from its manifest."""
    records = json.loads((folder() / "manifest.json").read_text(encoding="utf-8"))["profiles"]
    out = []
    for r in records:
        params = {k: tuple(v) if isinstance(v, list) else v for k, v in r["params"].items()}
        out.append(Profile(r["name"], r["scale"], r["kind"], r["seed"], params, r["sha256"],
                           r["length_m"], r["min_depth_m"], r["max_depth_m"], r["vertices"]))
    return tuple(sorted(out, key=lambda p: p.name))


def names(scale: str | None = None) -> list[str]:
    """The profiles' names (`vehicle/canyon-1`, ...), of one scale when given."""
    return [p.name for p in profiles() if scale is None or p.scale == scale]


def get(name: str) -> Profile:
    """The profile called `name`, or CorpusError."""
    for profile in profiles():
        if profile.name == name:
            return profile
    raise CorpusError(f"no corpus profile {name!r}; see 'aop terrain corpus' for the names")


def path(name: str) -> Path:
    """The CSV file of the profile called `name`."""
    return get(name).path


def load(name: str):
    """The profile called `name` as a Terrain (read with `Terrain.from_csv`)."""
    from aop.plants.terrain import Terrain

    return Terrain.from_csv(path(name), ceiling=0.0)


def select(pattern: str = "") -> list[Profile]:
    """The profiles a pattern names: "" or "all" every one, a scale ("vehicle", "tank") all of that
    scale, else a name or shell-style pattern over names ("vehicle/steep-*", "*/canyon-*").
    Raises CorpusError when nothing matches."""
    if pattern in ("", "all"):
        return list(profiles())
    if pattern in SCALES:
        return [p for p in profiles() if p.scale == pattern]
    found = [p for p in profiles() if fnmatch.fnmatchcase(p.name, pattern)]
    if not found:
        raise CorpusError(f"{PREFIX}{pattern} matches no corpus profile; give {PREFIX}vehicle, "
                          f"{PREFIX}tank, {PREFIX}all or a pattern such as {PREFIX}vehicle/steep-*")
    return found


def is_reference(text: str) -> bool:
    """True when `text` is a corpus reference (`corpus:...`), not a file name."""
    return str(text).startswith(PREFIX)


def expand(reference: str) -> list[str]:
    """`corpus:PATTERN` → the references of the single profiles it names (`corpus:vehicle/canyon-1`,
    ...), in name order. Raises CorpusError."""
    if not is_reference(reference):
        raise CorpusError(f"{reference!r} is not a corpus reference (expected {PREFIX}...)")
    return [PREFIX + p.name for p in select(reference[len(PREFIX):])]


def resolve(reference: str) -> Path:
    """The file of a single-profile reference `corpus:SCALE/KIND-SEED` in this installation."""
    return path(reference[len(PREFIX):] if is_reference(reference) else reference)
