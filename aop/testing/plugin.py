"""The aop pytest plugin: golden-trace tests (installed as the `aop` pytest11 entry point).

    def test_pursuit_over_steep_terrain(golden_trace):
        golden_trace.check_scenario("sim-steep-pursuit", duration_s=2.0)

    def test_my_agents(golden_trace):
        system = build_system(SOURCE, {...})
        system.run(until=1.0)
        golden_trace.check("my-agents", system.kernel.trace)

Golden files live in a `golden/` folder beside the test file (`tests/golden/NAME.jsonl`), or in the
folder named by the `aop_golden_dir` ini option (relative to the rootdir). `pytest --update-golden`
rewrites the golden files of the tests it runs, on purpose; the terminal summary lists what it wrote.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

import pytest

from aop.testing.golden import GoldenStore, scenario_events

_WRITTEN_KEY = pytest.StashKey[list]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("aop", "aop golden traces")
    group.addoption("--update-golden", action="store_true", default=False,
                    help="rewrite the golden trace files of the tests that run, instead of comparing")
    parser.addini("aop_golden_dir", "folder of the golden trace files, relative to the rootdir "
                                    "(default: 'golden' beside each test file)", default="")


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_WRITTEN_KEY] = []


class GoldenTrace:
    """What the `golden_trace` fixture gives a test: compare traces with golden files by name."""

    def __init__(self, store: GoldenStore, written: list):
        self.store = store
        self._written = written

    @property
    def updating(self) -> bool:
        """True when pytest runs with --update-golden."""
        return self.store.update

    def path(self, name: str) -> Path:
        """The golden file of `name`."""
        return self.store.path(name)

    def check(self, name: str, source: Any) -> list[dict]:
        """Compare the trace `source` (a kept Trace, event dicts, JSON Lines bytes or a file) with the
        golden file `name`; fails the test with the readable diff. Returns the events."""
        before = len(self.store.written)
        try:
            return self.store.check(name, source)
        finally:
            self._written.extend(self.store.written[before:])

    def check_scenario(self, scenario: Any, *, name: str | None = None, duration_s: float | None = None,
                       seed: int | None = None, overrides: Mapping[str, Any] | None = None,
                       kinds: Iterable[str] | None = None) -> list[dict]:
        """Run a scenario (bundled name, TOML path or Scenario) briefly and check its trace against
        golden `name` (default: the scenario's name). See `aop.testing.golden.scenario_events`."""
        events = scenario_events(scenario, duration_s=duration_s, seed=seed, overrides=overrides, kinds=kinds)
        if name is None:
            name = scenario if isinstance(scenario, str) and "/" not in scenario and not scenario.endswith(
                ".toml") else getattr(scenario, "name", None) or Path(str(scenario)).stem
        return self.check(name, events)


@pytest.fixture
def golden_trace(request: pytest.FixtureRequest) -> GoldenTrace:
    """Compare a run's trace with a golden file; `pytest --update-golden` rewrites it."""
    config = request.config
    folder_option = config.getini("aop_golden_dir")
    folder = Path(config.rootpath, folder_option) if folder_option else request.path.parent / "golden"
    store = GoldenStore(folder, update=config.getoption("--update-golden"))
    return GoldenTrace(store, config.stash[_WRITTEN_KEY])


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    written = config.stash.get(_WRITTEN_KEY, [])
    if written:
        terminalreporter.section("aop golden traces written")
        for path in written:
            terminalreporter.write_line(str(path))
