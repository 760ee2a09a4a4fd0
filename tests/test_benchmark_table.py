"""The benchmark table printed by benchmarks/run.py has a header and columns that never drift."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}_module", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def starts(line: str, widths: list[int]) -> list[str]:
    """The text at each column's start offset (columns are joined by two spaces)."""
    offsets, at = [], 0
    for width in widths:
        offsets.append(at)
        at += width + 2
    return [line[o:o + 1] for o in offsets]


def test_rows_of_any_length_line_up_under_the_header():
    common = load("common")
    widths = [width for _, width, _ in common.COLUMNS]
    rows = [common.row("kernel.commstime", 841000.0, "comms/s", "simpy Store ping-pong", 126200.0),
            common.row("lang.parse_agents", 9.5, "ms"),
            common.row("a.very.long.benchmark.name.that.goes.on.and.on", 1.23456e-9, "agents counted per second",
                       "an anchor whose description is much longer than its column", 1e12, higher_is_better=False)]
    header, rule, *lines = (common.format_header() + "\n" + "\n".join(map(common.format_row, rows))).splitlines()
    assert header.split()[:2] == ["benchmark", "value"] and "anchor" in header and header.endswith("ratio")
    assert set(rule.replace(" ", "")) == {"-"}
    total = sum(widths) + 2 * (len(widths) - 1)
    for line in lines:
        assert len(line) <= total
        # every column holds its own text: a separator of two spaces before each column's start
        at = 0
        for width in widths[:-1]:
            at += width
            assert line[at:at + 2] == "  ", line
            at += 2
    assert lines[1].split()[3:] == ["-", "-", "-"]          # no anchor: dashes, still aligned
    assert lines[2].rstrip().endswith("8.1e+20") and "…" in lines[2]    # numbers are never cut


def test_run_prints_the_header_before_the_rows(capsys, monkeypatch):
    run = load("run")
    monkeypatch.setattr(run, "HERE", BENCH)
    monkeypatch.setattr(Path, "glob", lambda self, pattern: [])   # no benchmark modules: the header only
    assert run.main([]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("benchmark") and set(out[1].replace(" ", "")) == {"-"}
