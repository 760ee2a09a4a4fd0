"""Loading the Python bindings of an agent system: this is where user code starts to run.

A bindings source is a dotted module name (imported the ordinary way, from `sys.path`) or a `.py`
file (executed as a fresh module, with its folder first on `sys.path` while it is imported, so it
can import its neighbours). Importing runs the module's top-level code with the user's rights:
only sources the user named — on the command line (`--bindings`) or in the system file they chose
to run — are ever imported (docs/systems.md, "Bindings and trust").

Every `aop.runtime.bindings.Actions` registry found in the modules is matched to the agent it names
(`Actions("printer")` binds agent `printer`).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Iterable

from aop.runtime.bindings import Actions


class BindingsError(ValueError):
    """Bindings that cannot be loaded or matched; `problems` are `error: ...` lines."""

    def __init__(self, problems: Iterable[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def load_module(source: str | Path) -> ModuleType:
    """Import one bindings source (a module name, or a Path / string ending in .py). Raises
    BindingsError naming the source and the Python error (no traceback)."""
    shown = str(source)
    try:
        if isinstance(source, Path) or shown.endswith(".py"):
            return _load_file(Path(source))
        return importlib.import_module(shown)
    except BindingsError:
        raise
    except SyntaxError as error:
        where = f"{error.filename}:{error.lineno}: " if error.filename else ""
        raise BindingsError([f"error: bindings {shown}: {where}{error.msg}"]) from None
    except ImportError as error:
        raise BindingsError([f"error: bindings {shown}: cannot import it: {error}"]) from None
    except Exception as error:   # the module's own code failed while it was imported
        raise BindingsError([f"error: bindings {shown}: importing it raised "
                             f"{type(error).__name__}: {error}"]) from None


def _load_file(path: Path) -> ModuleType:
    path = path.expanduser()
    if not path.is_file():
        raise BindingsError([f"error: bindings {path}: no such file"])
    resolved = path.resolve()
    # one module per file, named after its path, so two files called client.py do not collide
    digest = hashlib.sha256(str(resolved).encode()).hexdigest()[:12]
    name = f"aop_bindings_{resolved.stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, resolved)
    if spec is None or spec.loader is None:
        raise BindingsError([f"error: bindings {path}: not a Python file"])
    module = importlib.util.module_from_spec(spec)
    folder = str(resolved.parent)
    sys.path.insert(0, folder)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    finally:
        try:
            sys.path.remove(folder)
        except ValueError:
            pass
    return module


def registries(sources: Iterable[str | Path]) -> dict[str, tuple[Actions, str]]:
    """{agent name: (its Actions registry, the source it came from)} over every source. Raises
    BindingsError listing every source that fails and every agent bound twice."""
    found: dict[str, tuple[Actions, str]] = {}
    problems: list[str] = []
    for source in sources:
        try:
            module = load_module(source)
        except BindingsError as error:
            problems.extend(error.problems)
            continue
        registries_here = [v for v in vars(module).values() if isinstance(v, Actions)]
        if not registries_here:
            problems.append(f"error: bindings {source}: holds no Actions registry "
                            f"(write `actions = Actions(\"AGENT\")` in it)")
        for registry in dict.fromkeys(registries_here):
            if registry.agent in found and found[registry.agent][0] is not registry:
                problems.append(f"error: bindings {source}: agent {registry.agent!r} is already bound by "
                                f"{found[registry.agent][1]}")
                continue
            found[registry.agent] = (registry, str(source))
    if problems:
        raise BindingsError(problems)
    return found
