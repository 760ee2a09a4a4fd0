"""Front-end speed: parse and check the three bundled agents (pilot, mapper, sonar) together."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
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


COLD = (
    "import time\n"
    "from aop.lang import check_files\n"
    "paths = {paths!r}\n"
    "start = time.perf_counter()\n"
    "check_files(paths)\n"
    "print(time.perf_counter() - start)\n"
)


def cold_seconds(cache_dir: str) -> float:
    """Parse and check the three agents once in a fresh process (imports not counted)."""
    env = {**os.environ, "AOP_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", COLD.format(paths=agent_paths())], env=env,
                         capture_output=True, text=True, check=True).stdout
    return float(out)


def benchmarks(quick: bool) -> list[dict]:
    """`lang.parse_agents`: milliseconds to parse and check the three agents with a warm parser;
    `lang.parse_agents_cold`: the same in a fresh process, with the LALR tables loaded from the
    user's cache, against building them (no cache)."""
    warm_up()
    seconds = best_time(parse_and_check, repeat=10 if quick else 50)
    repeat = 3 if quick else 7
    with tempfile.TemporaryDirectory() as folder:
        cold_seconds(folder)                                  # writes the cache
        cached = min(cold_seconds(folder) for _ in range(repeat))
    uncached = min(cold_seconds("") for _ in range(repeat))
    return [row("lang.parse_agents", seconds * 1e3, "ms", higher_is_better=False),
            row("lang.parse_agents_cold", cached * 1e3, "ms", "building the LALR tables (no cache)",
                uncached * 1e3, higher_is_better=False)]
