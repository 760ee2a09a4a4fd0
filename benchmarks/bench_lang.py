"""Front-end speed: parse and check the three bundled agents (pilot, mapper, sonar) together."""

from __future__ import annotations

from importlib import resources

from common import best_time, row

from aop.lang import check_files
from aop.lang.parser import warm_up


def agent_paths() -> list[str]:
    folder = resources.files("aop.agents")
    return [str(folder.joinpath(f"{name}.aop")) for name in ("pilot", "mapper", "sonar")]


def parse_and_check() -> None:
    _, diagnostics = check_files(agent_paths())
    if diagnostics:
        raise RuntimeError("the bundled agents no longer check clean")


def benchmarks(quick: bool) -> list[dict]:
    """One row, `lang.parse_agents`: milliseconds to parse and check the three agents (warm parser)."""
    warm_up()
    seconds = best_time(parse_and_check, repeat=10 if quick else 50)
    return [row("lang.parse_agents", seconds * 1e3, "ms", higher_is_better=False)]
