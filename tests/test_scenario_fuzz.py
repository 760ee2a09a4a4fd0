"""Scenario mutants through the build and a very short run: every outcome is a finished run or a
clean bad-input error (ScenarioError, RunInputError, InputError, DiagnosticError, FaultSpecError),
never another exception. A seeded mutator replaces values by extreme numbers, wrong types, huge
strings or nested tables, or deletes keys, in the bundled scenarios' parsed tables."""

from __future__ import annotations

import random
import tomllib
from pathlib import Path

import pytest

from aop.lang.diagnostics import DiagnosticError
from aop.plants.errors import InputError
from aop.scenario import ScenarioError, bundled_dir, bundled_names
from aop.scenario.build import RunInputError
from aop.scenario.faults import FaultSpecError
from aop.scenario.runner import run_scenario
from aop.scenario.schema import _validate

CLEAN = (ScenarioError, RunInputError, InputError, DiagnosticError, FaultSpecError)
RAW = {name: tomllib.loads((Path(bundled_dir()) / f"{name}.toml").read_text(encoding="utf-8"))
       for name in bundled_names()}
EXTREMES = [0, -1, 1e-300, 1e300, -1e300, 2**63, 10**30, 1e-9, 1e12, 0.5, 3, True, "", "x" * 100_000,
            "kill:pilot@1", [], [1, 2], {"a": {"b": {"c": 1}}}, {"length": 1e8}, "drop:sonar->pilot:1"]


def _leaves(table: dict, path=()):
    for key, value in table.items():
        yield path + (key,), value
        if isinstance(value, dict):
            yield from _leaves(value, path + (key,))


def mutate(rng: random.Random) -> tuple[str, dict]:
    name = rng.choice(sorted(RAW))
    raw = tomllib.loads(tomllib.dumps(RAW[name])) if hasattr(tomllib, "dumps") else _copy(RAW[name])
    for _ in range(rng.randint(1, 3)):
        paths = [p for p, _ in _leaves(raw)]
        path = rng.choice(paths)
        table = raw
        for key in path[:-1]:
            table = table[key]
        op = rng.random()
        if op < 0.2:
            del table[path[-1]]
        elif op < 0.3:
            table[path[-1] + "_x"] = rng.choice(EXTREMES)
        else:
            table[path[-1]] = _copy(rng.choice(EXTREMES))
    raw["duration_s"] = raw.get("duration_s", 0.5) if not isinstance(raw.get("duration_s"), float | int) \
        else min(raw["duration_s"], 0.5) if rng.random() < 0.9 else raw["duration_s"]
    return name, raw


def _copy(value):
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


def outcome(raw: dict, folder: Path) -> str:
    try:
        scenario = _validate(raw, str(folder / "mutant.toml"), folder, {})
        duration = scenario.duration_s
        if isinstance(duration, float) and duration > 0.5:
            scenario = scenario.with_overrides({"duration_s": 0.5})
        run_scenario(scenario)
    except CLEAN as error:
        assert str(error) or getattr(error, "problems", None)
        return "error"
    return "ran"


def _cases(n: int, seed: int):
    rng = random.Random(seed)
    return [mutate(rng) for _ in range(n)]


def _fuzz(n: int, seed: int, tmp_path: Path) -> None:
    crashes = []
    for index, (name, raw) in enumerate(_cases(n, seed)):
        try:
            outcome(raw, tmp_path)
        except Exception as error:     # noqa: BLE001 - the point is to catch anything else
            crashes.append((index, name, f"{type(error).__name__}: {error}"[:200]))
    assert not crashes, crashes[:10]


def test_scenario_mutants_build_and_run_or_fail_cleanly(tmp_path):
    _fuzz(200, 18, tmp_path)


@pytest.mark.slow
def test_many_scenario_mutants(tmp_path):
    _fuzz(3000, 1995, tmp_path)
