"""Golden traces of bundled scenarios (short runs) and of the non-AUV client/printer example.

A difference means the behaviour changed. If it changed on purpose, accept it with
`pytest tests/test_golden_traces.py --update-golden` and commit the rewritten files in tests/golden/.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from aop.runtime import Trace

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "interp" / "run_printer.py"

# (scenario, simulated seconds): short enough that each golden file stays well under 200 KB.
SCENARIOS = [("sim-smooth-pursuit", 4.0), ("sim-steep-cooperative", 6.0), ("tank-test1", 4.0),
             ("tank-test7", 5.0)]


@pytest.mark.parametrize("scenario,duration_s", SCENARIOS)
def test_bundled_scenario_trace_matches_its_golden_file(golden_trace, scenario, duration_s):
    events = golden_trace.check_scenario(scenario, duration_s=duration_s)
    assert any(e["kind"] == "sample" for e in events)
    assert golden_trace.path(scenario).stat().st_size <= 200_000


def test_client_printer_example_trace_matches_its_golden_file(golden_trace):
    spec = importlib.util.spec_from_file_location("golden_printer_example", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    trace = Trace()
    system, pages = example.build(trace=trace)
    system.run(until=1.5)
    assert pages, "the printer printed nothing"
    golden_trace.check("client-printer", trace)
