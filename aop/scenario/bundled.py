"""The scenarios shipped with the package (the paper's simulations and tank tests), by name."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from aop.scenario.schema import Scenario, load_scenario
from aop.scenario.validation import Problem, ScenarioError


def bundled_dir() -> Path:
    """The folder holding the bundled scenario files."""
    return Path(str(importlib.resources.files("aop.scenario"))) / "bundled"


def bundled_names() -> list[str]:
    """The names of the bundled scenarios, sorted (e.g. `sim-steep-cooperative`, `tank-test7`)."""
    return sorted(path.stem for path in bundled_dir().glob("*.toml"))


def resolve(name_or_path: str | Path) -> Path:
    """The scenario file meant by `name_or_path`.

    Something that looks like a path (a `Path`, a name with a folder separator or ending in `.toml`)
    is taken as a file, which must exist; anything else must be a bundled name. Raises
    `ScenarioError` with a message listing the bundled names when it is not one.
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".toml"):
        path = Path(name_or_path)
        if not path.is_file():
            raise ScenarioError([Problem(text, 0, "", "no such scenario file")])
        return path
    if text in bundled_names():
        return bundled_dir() / f"{text}.toml"
    raise ScenarioError([Problem(text or "<empty>", 0, "", "unknown scenario name; the bundled scenarios are: "
                                 + ", ".join(bundled_names()) + " (or give the path of a .toml file)")])


def load(name_or_path: str | Path) -> Scenario:
    """`load_scenario(resolve(name_or_path))`: a bundled scenario by name, or a scenario file."""
    return load_scenario(resolve(name_or_path))
