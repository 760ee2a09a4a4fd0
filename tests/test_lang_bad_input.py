"""Whatever the bytes, the front end answers with located diagnostics, never another exception."""

from __future__ import annotations

import pytest

from aop.lang import DiagnosticError, check_files, decode_source, parse_file, parse_source
from aop.lang.parser import MAX_DEPTH


def errors_of(tmp_path, data: bytes, name: str = "bad.aop"):
    path = tmp_path / name
    path.write_bytes(data)
    _, diags = check_files([path])
    for d in diags:
        d.render()
    return [d for d in diags if d.is_error]


def test_invalid_utf8_reports_the_byte_offset_as_line_and_column(tmp_path):
    data = b"agent a period 1\nbeliefs: B(x, \"caf\xe9\")\n"
    [d] = errors_of(tmp_path, data)
    assert (d.span.line, d.span.col) == (2, 19)
    assert "invalid UTF-8" in d.message and "byte offset 35" in d.message and "0xe9" in d.message


def test_column_of_bad_byte_counts_characters_not_bytes():
    with pytest.raises(DiagnosticError) as exc:
        decode_source("agent ∀∀\n  é".encode() + b"\xff", "x.aop")
    d = exc.value.diagnostics[0]
    assert (d.span.line, d.span.col) == (2, 4)


def test_nul_byte(tmp_path):
    [d] = errors_of(tmp_path, b"agent a period 1\nbeliefs: B(x\x00)\n")
    assert d.message == "NUL byte in source text" and (d.span.line, d.span.col) == (2, 13)


def test_a_number_too_large_for_a_float_is_an_error_not_infinity(tmp_path):
    first, second = errors_of(tmp_path, b"agent a period 1e999\nbeliefs:\n    B(x, 2e400 m)\n")
    assert first.message == second.message == "number too large (it would be infinite)"
    assert [(d.span.line, d.span.col) for d in (first, second)] == [(1, 16), (3, 10)]


def test_ten_thousand_nested_parentheses(tmp_path):
    text = "agent a period 1\nbeliefs: B(x, " + "(" * 10_000 + "1" + ")" * 10_000 + ")\n"
    [d] = errors_of(tmp_path, text.encode())
    assert "nesting too deep" in d.message
    assert (d.span.line, d.span.col) == (2, 14 + MAX_DEPTH)


def test_deep_nesting_without_parentheses(tmp_path):
    chain = "agent a period 1\nbeliefs: B(x, " + "+".join(["1"] * 20_000) + ")\n"
    [d] = errors_of(tmp_path, chain.encode())
    assert "nesting too deep" in d.message and d.span.line == 2
    nots = "agent a period 1\nrules: COMMIT(true, " + "not " * 5000 + "B(x), (a, x))\n"
    [d] = errors_of(tmp_path, nots.encode())
    assert "nesting too deep" in d.message


def test_forty_thousand_character_line_is_shown_as_a_window(tmp_path):
    text = "agent a period 1\nbeliefs: " + "B(x, 1) " * 5000 + "$\n"
    [d] = errors_of(tmp_path, text.encode())
    assert d.message.startswith("unexpected character '$'")
    assert d.span.col == 10 + 8 * 5000
    rendered = d.render().splitlines()
    assert max(len(line) for line in rendered[1:]) < 250
    assert rendered[2].rstrip().endswith("^") and rendered[1].rstrip().endswith("$")


def test_random_binary(tmp_path):
    data = bytes(range(256)) * 8
    assert len(errors_of(tmp_path, data)) == 1


def test_control_character_is_shown_safely(tmp_path):
    [d] = errors_of(tmp_path, b"agent a period 1\n\x07\n")
    assert "U+0007" in d.message and "\x07" not in d.render()


def test_empty_file_and_comment_only_file(tmp_path):
    for data in (b"", b"# nothing\n", b"\n\n   \n"):
        [d] = errors_of(tmp_path, data)
        assert d.message.startswith("no agent defined") and d.span.line == 1


def test_byte_order_mark_is_accepted(tmp_path):
    assert errors_of(tmp_path, "\ufeffagent a period 1\n".encode()) == []


def test_directory_and_missing_file(tmp_path):
    _, diags = check_files([tmp_path, tmp_path / "missing.aop"])
    assert [(d.span, d.message) for d in diags] == [
        (None, "is a directory, not an .aop file"), (None, "no such file")]
    assert diags[1].render() == f"{tmp_path / 'missing.aop'}: error: no such file"
    with pytest.raises(DiagnosticError):
        parse_file(tmp_path)


def test_unterminated_constructs_say_what_was_expected():
    with pytest.raises(DiagnosticError) as exc:
        parse_source("agent a period 1\nmacro m: DO x ELSE\n", "t.aop")
    d = exc.value.diagnostics[0]
    assert d.message.startswith("unexpected end of file; expected one of")
    assert "a name" in d.message and "'('" in d.message
    with pytest.raises(DiagnosticError) as exc:
        parse_source("agent a period 1\nmacro m: REQUEST(b, x) now 2 s\n", "t.aop")
    d = exc.value.diagnostics[0]
    assert d.message == "unexpected a number '2 s'; expected 'timeout'"
    assert (d.span.line, d.span.col, d.span.end_col) == (2, 28, 31)


def test_keywords_are_reserved():
    with pytest.raises(DiagnosticError) as exc:
        parse_source("agent DO period 1\n", "t.aop")
    assert exc.value.diagnostics[0].message == "'DO' is a keyword and cannot be used as a name"


def test_value_in_a_request_pattern_is_a_located_error():
    with pytest.raises(DiagnosticError) as exc:
        parse_source("agent a period 1\nrules: COMMIT(REQUEST(b, x, 3), true, (a, x))\n", "t.aop")
    d = exc.value.diagnostics[0]
    assert "REQUEST pattern takes a sender and an action" in d.message
    assert (d.span.line, d.span.col) == (2, 29)


def test_a_file_named_twice_is_checked_once(tmp_path):
    path = tmp_path / "a.aop"
    path.write_text("agent a period 1\n")
    programs, diags = check_files([path, tmp_path / "." / "a.aop"])
    assert len(programs) == 1 and diags == []
