"""The plan of a sweep: one RunSpec per combination of settings × seeds × terrains, validated up front.

    from aop.scenario import load
    from aop.sweep import plan
    specs = plan(load("sim-steep-cooperative"), seeds=range(3),
                 settings={"guidance.z0_m": [8.0, 10.0], "guidance.lambda_m": [15.0, 20.0]})

A RunSpec names its run the way a person would on the command line — a scenario (a bundled name, or
a file whose TOML text travels with the spec) plus the dotted overrides that make the run — so it can
be pickled to another process or another machine, where `spec.load()` validates it again against that
machine's installation of the package.
"""

from __future__ import annotations

import glob
import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from aop.scenario import Scenario, ScenarioError, bundled_dir, load, parse_scenario, trust

_SEED_RANGE = re.compile(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?")

RESERVED_SETTINGS = {
    "seed": "give seeds with --seeds (plan(seeds=...)), not as a setting",
    "terrain.csv": "give terrain files with --terrain (plan(terrains=...)), not as a setting",
}
"""Keys a setting may not name, and why: the sweep's own axes."""

MAX_RUNS = 100_000
"""The most runs one sweep may plan: a typo such as `--seeds 1-100000000` is an error, not a plan
that exhausts the memory before the first run."""


class SweepError(ValueError):
    """A sweep that cannot run as asked: `problems` holds one line per problem, each `error: ...` or
    `path:line: error: ...`, ready for stderr. Raised before any run starts."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(dict.fromkeys(problems))    # one line per distinct problem, in order
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    `index` is its place in the plan (rows come back in this order); `scenario` the bundled name or
    the scenario file's path; `text` that file's TOML text (None for a bundled name, which every
    installation of the package holds); `base` the overrides that turn the file into the scenario the
    plan was given (empty unless it was already overridden); `settings` the swept values, `seed` the
    root seed, `terrain` the terrain CSV as the user named it (None: the scenario's own terrain) and
    `terrain_path` that file's absolute path (a corpus terrain, `corpus:SCALE/KIND-SEED`, is
    looked up again where the run is loaded); `name` the scenario's name (for the rows of runs that
    fail before they have a summary).
    """

    index: int
    scenario: str
    text: str | None
    base: Mapping[str, Any]
    settings: Mapping[str, Any]
    seed: int
    terrain: str | None
    terrain_path: str | None
    name: str = field(default="")
    bindings: tuple[str, ...] = ()
    """Modules the user allowed (`--bindings`) when the sweep was planned; the worker allows them
    too (aop.scenario.trust), and nothing else."""

    def overrides(self) -> dict[str, Any]:
        """The dotted overrides of this run, in the order they apply: base, settings, seed, terrain.

        A corpus terrain (`corpus:SCALE/KIND-SEED`) is found in this process's installation of the
        package, so a worker on another machine needs no shared file for it."""
        from aop.scenario import corpus

        out: dict[str, Any] = dict(self.base)
        out.update(self.settings)
        out["seed"] = self.seed
        if self.terrain is not None and corpus.is_reference(self.terrain):
            out["terrain.csv"] = str(corpus.resolve(self.terrain))
        elif self.terrain_path is not None:
            out["terrain.csv"] = self.terrain_path
        return out

    def load(self) -> Scenario:
        """The scenario of this run, validated (raises ScenarioError)."""
        base = load(self.scenario) if self.text is None else parse_scenario(self.text, self.scenario)
        return base.with_overrides(self.overrides())


def parse_seed_range(text: str) -> list[int]:
    """`"A-B"` → the seeds A, A+1, …, B (inclusive); `"N"` → [N]. Raises SweepError on anything else
    (negative numbers, B < A, not integers)."""
    match = _SEED_RANGE.fullmatch(text)
    if match is None:
        raise SweepError([f"error: --seeds: expected A-B with integers 0 <= A <= B (or one seed N), "
                          f"got {text!r}"])
    first = int(match.group(1))
    last = int(match.group(2)) if match.group(2) is not None else first
    if last < first:
        raise SweepError([f"error: --seeds: the range {text!r} is empty ({last} < {first})"])
    if last - first + 1 > MAX_RUNS:
        raise SweepError([f"error: --seeds: the range {text!r} holds {last - first + 1} seeds; "
                          f"a sweep runs at most {MAX_RUNS}"])
    return list(range(first, last + 1))


def parse_setting(text: str) -> tuple[str, list[Any]]:
    """`"KEY=V1,V2,..."` → (KEY, [V1, V2, ...]), each value as TOML reads it (`8` int, `8.0` float,
    `true`, `"a,b"`, `[0, 30]`); a bare word that is no TOML value is a string (`pursuit`).

    The whole right-hand side is first read as the items of one TOML array, so commas inside quoted
    strings and lists are kept; failing that it is split on commas. Raises SweepError."""
    key, sep, values_text = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SweepError([f"error: --set: expected KEY=V1,V2,..., got {text!r}"])
    if not values_text.strip():
        raise SweepError([f"error: --set {key}: no values given (expected {key}=V1,V2,...)"])
    try:
        values = tomllib.loads(f"v = [{values_text}]")["v"]
    except tomllib.TOMLDecodeError:
        values = [_scalar(part) for part in values_text.split(",")]
    if any(v == "" for v in values):
        raise SweepError([f"error: --set {key}: an empty value in {values_text!r}"])
    return key, values


def _scalar(text: str) -> Any:
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def plan(scenario: Scenario | str | Path, *, seeds: Iterable[int],
         settings: Mapping[str, Sequence[Any]] | None = None,
         terrains: Sequence[str | Path | None] | None = None) -> list[RunSpec]:
    """The runs of a sweep: every combination of the `settings` values (in key order, the last key
    varying fastest) × `seeds` × `terrains` (None or empty: the scenario's own terrain), settings
    outermost and terrains innermost. A terrain is a CSV path, a glob pattern (its matches, sorted)
    or a corpus reference such as `corpus:vehicle` or `corpus:tank/tank_walls-*` (its profiles).

    `scenario` is a Scenario (from a file or bundled; possibly already overridden) or a bundled name
    or file path. Every run's overrides are validated with `Scenario.with_overrides` and every
    terrain CSV is read before this returns, so a sweep that gets a plan will not fail on bad input
    of that kind; problems that only building a run can show (for instance a period that is no
    multiple of the plant's) fail that run alone, later. Raises SweepError listing every problem.
    """
    problems: list[str] = []
    try:
        base_scenario = scenario if isinstance(scenario, Scenario) else load(scenario)
    except ScenarioError as error:
        raise SweepError([p.render() for p in error.problems]) from None
    reference, text, base = _reference(base_scenario)
    seed_list = _seeds(seeds, problems)
    grid = _settings_grid(settings or {}, problems)
    terrain_list = _terrains(terrains, problems)
    if any(path is not None for _, path in terrain_list):
        for key in settings or {}:
            if key.split(".")[0] == "terrain" and key not in RESERVED_SETTINGS:
                problems.append(f"error: --set {key}: does not apply with --terrain (a terrain CSV has no "
                                "generator, seed or parameters); sweep terrain.seed on the scenario's own "
                                "generated terrain, or give more --terrain files")
    runs = max(len(grid), 1) * max(len(seed_list), 1) * max(len(terrain_list), 1)
    if runs > MAX_RUNS:
        raise SweepError(problems + [f"error: the sweep has {runs} runs (settings x seeds x terrains); "
                                     f"it may have at most {MAX_RUNS}"])
    # Axes with problems fall back to the scenario's own value, so the rest is still checked.
    bindings = tuple(sorted(trust.allowed_modules() - trust.REGISTERED_MODULES))
    specs = []
    for index, (setting, seed, (terrain, terrain_path)) in enumerate(itertools.product(
            grid, seed_list or [base_scenario.seed], terrain_list or [(None, None)])):
        specs.append(RunSpec(index, reference, text, base, setting, seed, terrain, terrain_path,
                             base_scenario.name, bindings))
    # What RunSpec.load starts from, read once for the whole plan.
    original = load(reference) if text is None else parse_scenario(text, reference)
    for spec in specs:
        try:
            run = original.with_overrides(spec.overrides())
        except ScenarioError as error:
            problems.extend(p.render() for p in error.problems)
            continue
        problems.extend(trust.render(item) for item in trust.module_problems(run))
    if problems:
        raise SweepError(problems)
    return specs


def _reference(scenario: Scenario) -> tuple[str, str | None, dict[str, Any]]:
    """How a worker gets `scenario` back: (bundled name or file path, the file's text or None, the
    top-level tables to override). Raises SweepError for a scenario with no file behind it."""
    source = Path(scenario.source)
    if source.parent.resolve() == bundled_dir().resolve() and source.suffix == ".toml":
        reference, text = source.stem, None
        original = load(reference)
    else:
        try:
            text = source.read_text(encoding="utf-8")
        except OSError:
            raise SweepError([f"error: the scenario {scenario.name!r} has no readable file ({scenario.source}); "
                              "save it as a .toml file to sweep it"]) from None
        reference = str(source.absolute())
        original = parse_scenario(text, reference)
    # Tables changed since the file was read (the caller's own overrides) travel whole.
    raw, first = dict(scenario.raw), dict(original.raw)
    base = {key: _plain(raw[key]) for key in raw if raw[key] != first.get(key)}
    base.update({key: None for key in first if key not in raw})
    if base and dict(original.with_overrides(base).raw) != raw:
        raise SweepError([f"error: cannot reproduce the scenario {scenario.name!r} from {scenario.source}"])
    return reference, text, base


def _plain(value: Any) -> Any:
    """A deep copy of a raw TOML value with plain dicts and lists (no mapping proxies)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _seeds(seeds: Iterable[int], problems: list[str]) -> list[int]:
    out = []
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) and not hasattr(seed, "__index__"):
            problems.append(f"error: seeds: expected integers >= 0, got {seed!r}")
            continue
        seed = int(seed)
        if seed < 0:
            problems.append(f"error: seeds: expected integers >= 0, got {seed}")
            continue
        out.append(seed)
    if not out and not problems:
        problems.append("error: seeds: no seeds given")
    return out


def _settings_grid(settings: Mapping[str, Sequence[Any]], problems: list[str]) -> list[dict[str, Any]]:
    """Every combination of the settings' values; a malformed setting is reported and left out."""
    good: dict[str, Sequence[Any]] = {}
    for key, values in settings.items():
        if key in RESERVED_SETTINGS:
            problems.append(f"error: --set {key}: {RESERVED_SETTINGS[key]}")
        elif isinstance(values, str | bytes) or not isinstance(values, Sequence):
            problems.append(f"error: --set {key}: expected a list of values, got {values!r}")
        elif not values:
            problems.append(f"error: --set {key}: no values given")
        elif any(isinstance(v, float) and not math.isfinite(v) for v in values):
            problems.append(f"error: --set {key}: values must be finite numbers, got {list(values)!r}")
        else:
            good[key] = values
    if math.prod(len(values) for values in good.values()) > MAX_RUNS:
        problems.append(f"error: --set: the settings make more than {MAX_RUNS} combinations")
        return [{}]
    return [dict(zip(good, combo)) for combo in itertools.product(*good.values())]


def expand_terrains(terrains: Sequence[str | Path | None]) -> tuple[list[str | Path | None], list[str]]:
    """The single terrains that `terrains` names, in order, and the problems: a `corpus:PATTERN`
    (aop.scenario.corpus) becomes one `corpus:SCALE/KIND-SEED` per profile, a name holding `*`, `?`
    or `[` (that is no existing file) the files it matches, sorted; anything else stays as it is."""
    from aop.scenario import corpus

    out: list[str | Path | None] = []
    problems: list[str] = []
    for terrain in terrains:
        text = None if terrain is None else str(terrain)
        if text is not None and corpus.is_reference(text):
            try:
                out.extend(corpus.expand(text))
            except corpus.CorpusError as error:
                problems.append(f"error: --terrain {error}")
        elif text is not None and glob.has_magic(text) and not Path(text).exists():
            matches = sorted(glob.glob(text))
            if not matches:
                problems.append(f"error: --terrain {text}: the pattern matches no file")
            out.extend(matches)
        else:
            out.append(terrain)
    return out, problems


def _terrains(terrains: Sequence[str | Path | None] | None,
              problems: list[str]) -> list[tuple[str | None, str | None]]:
    """(as named, absolute path) for each terrain, patterns and corpus references expanded; each
    CSV is read now, so a bad file stops the sweep before it starts."""
    from aop.plants.errors import InputError
    from aop.plants.terrain import Terrain
    from aop.scenario import corpus

    if not terrains:
        return [(None, None)]
    single, trouble = expand_terrains(terrains)
    problems.extend(trouble)
    out = []
    for terrain in single:
        if terrain is None:
            out.append((None, None))
            continue
        path = corpus.resolve(str(terrain)) if corpus.is_reference(str(terrain)) else Path(terrain)
        try:
            Terrain.from_csv(path)
        except InputError as error:
            problems.append(error.render())
            continue
        out.append((str(terrain), str(path.absolute())))
    return out
