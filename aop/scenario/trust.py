"""What a scenario may make the package run: its files are data; only named Python modules run.

A scenario TOML, a terrain CSV, a trace, a summary and the parser's cache are data: reading them
never imports or executes anything. The one way code enters a run is an agent's `module` (its
primitive actions), and a scenario may name only

- the package's own agent modules (`REGISTERED_MODULES`: those the bundled scenarios use), or
- a module the user allowed by name: `aop run/sweep --bindings MODULE` (repeatable), or in Python
  `with allowing(["my.actions"]): run_scenario(...)`.

Anything else is a located error before any import happens (docs/security.md). A sweep sends its
allowed modules with every run (`RunSpec.bindings`), so a worker applies the same rule.

Files a scenario names are read only as what they claim to be: a program must be a `.aop` file and
a terrain a `.csv` file, so a scenario cannot make an error message quote the first line of some
other file (`data_file_problems`).
"""

from __future__ import annotations

import contextlib
import re
from contextvars import ContextVar
from pathlib import Path
from typing import Any, Iterable, Iterator

REGISTERED_MODULES = frozenset({"aop.agents.pilot", "aop.agents.mapper", "aop.agents.sonar"})
"""The agent modules any scenario may name: the package's own (what the bundled scenarios use)."""

_MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")

_allowed: ContextVar[frozenset[str]] = ContextVar("aop_allowed_modules", default=frozenset())


def allowed_modules() -> frozenset[str]:
    """The modules a scenario may name now: the registered ones and those allowed by `allowing`."""
    return REGISTERED_MODULES | _allowed.get()


@contextlib.contextmanager
def allowing(modules: Iterable[str]) -> Iterator[frozenset[str]]:
    """Within the block, scenarios may also name `modules` (the user's `--bindings`)."""
    extra = frozenset(modules)
    bad = sorted(name for name in extra if not _MODULE_NAME.fullmatch(name))
    if bad:
        raise ValueError(f"not a dotted Python module name: {', '.join(bad)}")
    token = _allowed.set(_allowed.get() | extra)
    try:
        yield allowed_modules()
    finally:
        _allowed.reset(token)


def module_refusal(module: str) -> str | None:
    """Why a scenario may not import `module` (a message for a located error), or None when it may."""
    if module in allowed_modules():
        return None
    registered = ", ".join(sorted(REGISTERED_MODULES))
    return (f"module {module!r} is not one of the package's agent modules ({registered}); a scenario "
            f"file cannot make aop import code: name your module on the command line with "
            f"--bindings {module} if you trust it")


def module_problems(scenario: Any) -> list[tuple[str, int, str]]:
    """(path, line, message) for each agent whose `module` the current rule refuses (no import)."""
    items = []
    for name, agent in scenario.agents.items():
        if agent.module is None:
            continue
        refusal = module_refusal(agent.module)
        if refusal is not None:
            items.append((scenario.source, scenario.lines.get(("agents", name, "module"), 0),
                          f"agents.{name}.module: {refusal}"))
    return items


def data_file_problems(scenario: Any) -> list[tuple[str, int, str]]:
    """(path, line, message) for a program that is not a `.aop` file or a terrain that is not a
    `.csv` file: such a file is not read at all, so no message can quote it."""
    items = []
    for name, agent in scenario.agents.items():
        if agent.program is not None and Path(agent.program).suffix != ".aop":
            items.append((scenario.source, scenario.lines.get(("agents", name, "program"), 0),
                          f"agents.{name}.program: {agent.program} is not a .aop file; a program "
                          f"is read only from a file named *.aop"))
    csv = scenario.terrain.csv
    if csv is not None and Path(csv).suffix.lower() != ".csv":
        items.append((scenario.source, scenario.lines.get(("terrain", "csv"), 0),
                      f"terrain.csv: {csv} is not a .csv file; a terrain is read only from a file "
                      f"named *.csv"))
    return items


def render(item: tuple[str, int, str]) -> str:
    """One `path:line: error: message` line (no `:line` when it is 0)."""
    path, line, message = item
    return f"{path}:{line}: error: {message}" if line > 0 else f"{path}: error: {message}"


def module_name_problems(names: Iterable[str], flag: str = "--bindings") -> list[str]:
    """`error:` lines for the names that are not dotted Python module names (a vehicle scenario's
    --bindings allows modules; only an agent system takes a .py file there)."""
    return [f"error: {flag} {name!r}: expected a dotted Python module name for a vehicle scenario "
            f"(a .py file binds an agent system's actions: docs/systems.md)"
            for name in names if not _MODULE_NAME.fullmatch(name)]


def _module_name(text: str) -> str:
    if not _MODULE_NAME.fullmatch(text):
        import argparse
        raise argparse.ArgumentTypeError(f"expected a dotted Python module name, got {text!r}")
    return text


def add_arguments(parser: Any) -> None:
    """The `--bindings MODULE` flag of `aop run` and `aop sweep`."""
    parser.add_argument("--bindings", action="append", default=[], metavar="MODULE", type=_module_name,
                        help="allow scenarios to use this Python module for an agent's primitive "
                             "actions (repeatable; the package's own agent modules are always "
                             "allowed; docs/security.md)")
