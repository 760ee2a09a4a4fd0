"""What a worker process does with one RunSpec: validate it, run it, and return its row.

`execute` never raises for a run that goes wrong: a scenario that cannot be built, a simulation that
deadlocks or any other error becomes a row with status "failed" and the error's text (no traceback),
so one bad run never stops a sweep. It is a module-level function, so it pickles by reference to
process pools and Dask workers alike; they import it from their own installation of the package.
"""

from __future__ import annotations

from typing import Any

import aop
from aop.sweep.plan import RunSpec
from aop.sweep.results import failed_row, ok_row


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run `spec` to its end (or its first collision) and return its row (aop.sweep.results)."""
    from aop.scenario import trust
    from aop.scenario.runner import run_scenario

    try:
        with trust.allowing(spec.bindings):    # what the user allowed when planning, nothing more
            result = run_scenario(spec.load())
    except KeyboardInterrupt:
        raise
    except Exception as error:  # a failed run is a result of the sweep, recorded in its row
        return failed_row(spec, error_text(error))
    return ok_row(spec, result.summary)


def error_text(error: BaseException) -> str:
    """One line saying what went wrong: the located `path:line: error: ...` lines of the package's
    input errors joined by "; ", else `ExceptionType: message`."""
    from aop.lang.diagnostics import DiagnosticError

    if isinstance(error, DiagnosticError):
        lines = [d.render().splitlines()[0] for d in error.diagnostics]
    elif hasattr(error, "problems"):
        lines = [p.render() for p in error.problems]
    elif hasattr(error, "render"):
        lines = [error.render()]
    elif hasattr(error, "items"):
        lines = str(error).splitlines()
    else:
        message = " ".join(str(error).split())
        lines = [f"{type(error).__name__}: {message}" if message else type(error).__name__]
    return "; ".join(lines)


def package_version() -> str:
    """This process's version of the package (a Dask sweep checks its workers run the same one)."""
    return aop.__version__
