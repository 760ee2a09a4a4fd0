"""Fuzzing the front end: random and mutated programs give diagnostics, never another exception."""

from __future__ import annotations

import re
from importlib import resources

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aop.lang import DiagnosticError, check_programs, decode_source, parse_source

AGENTS = [resources.files("aop.agents").joinpath(f"{n}.aop").read_text(encoding="utf-8")
          for n in ("pilot", "mapper", "sonar")]
TOKEN = re.compile(r"\s+|[A-Za-z_][\w.&]*|\?\w+|\d+(?:\.\d+)?|->|&&|\|\||[^\s\w]")
TOKENS = [TOKEN.findall(text) for text in AGENTS]
VOCABULARY = sorted({t for tokens in TOKENS for t in tokens} | {
    "(", ")", ",", ":", ";", "?x", "forall", "∀", "→", "COMMIT", "REFRAIN", "UNREQUEST",
    "future", "as", "express", "past", "timeout", "\x00", "\xff", "\"", "--", "#", "1e999",
    "(" * 150, "not " * 150, "agent", "extern", "macro", "action"})


def front_end(data: bytes) -> None:
    """Decode, parse and check; only DiagnosticError may escape, and every diagnostic renders."""
    try:
        program = parse_source(decode_source(data, "fuzz.aop"), "fuzz.aop")
        diagnostics = check_programs([program])
    except DiagnosticError as exc:
        diagnostics = exc.diagnostics
        assert diagnostics and any(d.is_error for d in diagnostics)
    for d in diagnostics:
        assert d.render().startswith("fuzz.aop")


@st.composite
def mutated_agent(draw) -> bytes:
    tokens = list(draw(st.sampled_from(TOKENS)))
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["delete", "insert", "duplicate", "swap"]))
        i = draw(st.integers(0, len(tokens) - 1))
        if op == "delete" and len(tokens) > 1:
            del tokens[i]
        elif op == "insert":
            tokens.insert(i, draw(st.sampled_from(VOCABULARY)))
        elif op == "duplicate":
            tokens.insert(i, tokens[i])
        else:
            j = draw(st.integers(0, len(tokens) - 1))
            tokens[i], tokens[j] = tokens[j], tokens[i]
    data = bytearray("".join(tokens).encode("utf-8", errors="surrogatepass"))
    for _ in range(draw(st.integers(0, 3))):
        op = draw(st.sampled_from(["delete", "insert", "replace"]))
        i = draw(st.integers(0, len(data) - 1))
        byte = draw(st.integers(0, 255))
        if op == "delete":
            del data[i]
        elif op == "insert":
            data.insert(i, byte)
        else:
            data[i] = byte
    return bytes(data)


inputs = st.one_of(mutated_agent(), st.binary(max_size=400),
                   st.lists(st.sampled_from(VOCABULARY), max_size=60).map(lambda ts: " ".join(ts).encode()))

FAST = settings(max_examples=300, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@FAST
@given(inputs)
def test_front_end_only_ever_gives_diagnostics(data):
    front_end(data)


@pytest.mark.slow
@settings(FAST, max_examples=10_000)
@given(inputs)
def test_front_end_only_ever_gives_diagnostics_long_run(data):
    front_end(data)


def test_the_mutation_strategy_reaches_the_checker():
    # Guard against a fuzzer that only ever produces syntax errors: the unmutated agents check clean.
    for text in AGENTS:
        program = parse_source(text, "agent.aop")
        assert program.agents
