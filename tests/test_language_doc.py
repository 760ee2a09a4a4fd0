"""docs/language.md's code examples parse: each block of the reference is read by the parser, a
fragment (a section, a macro, a send) inside a minimal agent around it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from aop.lang import DiagnosticError, parse_source

DOC = Path(__file__).resolve().parents[1] / "docs" / "language.md"
BLOCKS = re.findall(r"^```\n(.*?)^```\n", DOC.read_text(encoding="utf-8"), flags=re.S | re.M)
SECTIONS = ("extern ", "agent ", "beliefs:", "commitments:", "capabilities:", "rules:", "macro ", "action ")
SENDS = ("INFORM(", "REQUEST(", "UNREQUEST(")


def as_program(block: str) -> str | None:
    """The block as a whole program, or None when it is no program text (a shell line, a diagnostic)."""
    first = block.lstrip().split("\n", 1)[0]
    if first.startswith(SENDS):        # one send per line: each the body of a macro
        return "agent doc period 1 s\n" + "".join(
            f"macro m{i}:\n    DO {line}\n" for i, line in enumerate(block.splitlines()) if line.strip())
    if not first.startswith(SECTIONS):
        return None
    body = "\n".join(line for line in block.splitlines() if line.strip() != "...")   # "more here"
    return body if re.search(r"^agent ", body, flags=re.M) else "agent doc period 1 s\n" + body


PROGRAMS = [(i, text) for i, text in enumerate(map(as_program, BLOCKS)) if text is not None]


def test_the_reference_has_its_examples():
    assert len(PROGRAMS) >= 6       # a whole agent, beliefs, capabilities, rules, sends, macros


@pytest.mark.parametrize("index,text", PROGRAMS, ids=[f"block{i}" for i, _ in PROGRAMS])
def test_example_parses(index, text):
    try:
        program = parse_source(text, f"docs/language.md#block{index}")
    except DiagnosticError as error:
        pytest.fail("\n".join(d.render() for d in error.diagnostics))
    assert program.agents


def test_the_papers_macros_parse_verbatim_with_spaces_after_the_dots():
    text = ("agent pilot period 0.4 s\n"
            "macro maneuver. near. terrain:\n"
            "    DO follow. terrain ELSE DO careful. terrain. following ELSE DO investigate. terrain "
            "ELSE DO collision. avoidance. near. terrain\n")
    [macro] = parse_source(text).agents[0].macros
    assert macro.name == "maneuver.near.terrain"
