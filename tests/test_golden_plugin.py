"""The pytest plugin end to end (in a pytester sandbox): a golden test fails when the guidance
changes, shows the first differing event, and passes again after --update-golden."""

from __future__ import annotations

import pytest

from aop.testing.golden import scenario_events

pytest_plugins = ["pytester"]


@pytest.fixture(autouse=True, scope="module")
def _modules_loaded_once():
    """Pytester runs in this process and unloads the modules a run imported; numpy's extension
    modules cannot be loaded twice, so import everything a scenario run needs beforehand."""
    scenario_events("sim-smooth-pursuit", duration_s=0.2)

TEST_FILE = """
def test_pursuit(golden_trace):
    golden_trace.check_scenario("sim-smooth-pursuit", duration_s=1.5, overrides={{"guidance.z0_m": {z0}}})
"""


def _write(pytester: pytest.Pytester, z0: float) -> None:
    pytester.makepyfile(test_sandbox_golden_pursuit=TEST_FILE.format(z0=z0))


def test_golden_fails_when_the_guidance_changes_and_passes_after_update(pytester: pytest.Pytester):
    _write(pytester, 10.0)
    missing = pytester.runpytest("-p", "no:cacheprovider")
    missing.assert_outcomes(failed=1)
    missing.stdout.fnmatch_lines(["*no golden trace 'sim-smooth-pursuit'*--update-golden*"])

    created = pytester.runpytest("-p", "no:cacheprovider", "--update-golden")
    created.assert_outcomes(passed=1)
    created.stdout.fnmatch_lines(["*aop golden traces written*", "*golden*sim-smooth-pursuit.jsonl"])
    golden = pytester.path / "golden" / "sim-smooth-pursuit.jsonl"
    first = golden.read_bytes()
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=1)

    _write(pytester, 8.0)                                   # the guidance flies lower now
    changed = pytester.runpytest("-p", "no:cacheprovider")
    changed.assert_outcomes(failed=1)
    changed.stdout.fnmatch_lines(["*trace differs from golden 'sim-smooth-pursuit'*first difference at event #*",
                                  "*expected #* t=*", "*recorded #* t=*", "*: expected *, recorded *"])

    pytester.runpytest("-p", "no:cacheprovider", "--update-golden").assert_outcomes(passed=1)
    assert golden.read_bytes() != first
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=1)


def test_golden_dir_ini_option_moves_the_files(pytester: pytest.Pytester):
    pytester.makeini("[pytest]\naop_golden_dir = traces/gold\n")
    pytester.makepyfile(test_sandbox_golden_small="""
        from aop.runtime import Trace

        def test_small(golden_trace):
            trace = Trace()
            trace.emit("note", text="hello")
            golden_trace.check("small", trace)
    """)
    pytester.runpytest("--update-golden").assert_outcomes(passed=1)
    assert (pytester.path / "traces" / "gold" / "small.jsonl").is_file()
    pytester.runpytest().assert_outcomes(passed=1)
