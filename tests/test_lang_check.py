"""Each checker diagnostic, at its exact location; clean programs give none."""

from __future__ import annotations

from pathlib import Path

import pytest

from aop.lang import check_files

HEADER = "agent a period 1 s\n"


def check(tmp_path: Path, *sources: str, names=None):
    paths = []
    for i, text in enumerate(sources):
        path = tmp_path / (names[i] if names else f"f{i}.aop")
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return check_files(paths)[1]


def only(diags, severity="error"):
    found = [d for d in diags if d.severity == severity]
    assert len(found) == 1, [d.render() for d in diags]
    return found[0]


def where(d):
    return (d.span.line, d.span.col, d.span.end_col)


CLEAN = HEADER + """\
capabilities: CAN(x)
commitments: OBL(a, x)
action x()
"""


def test_clean_program_has_no_diagnostics(tmp_path):
    assert check(tmp_path, CLEAN) == []


def test_undefined_action_or_macro_with_suggestion(tmp_path):
    d = only(check(tmp_path, CLEAN + "macro m: DO x ELSE DO y.z\ncommitments: OBL(a, m)\n"))
    assert "undefined action or macro 'y.z'" in d.message
    assert where(d) == (5, 23, 26)
    text = CLEAN.replace("x", "follow.terrain").replace("OBL(a, follow.terrain)", "OBL(a, follow.terain)")
    d = only(check(tmp_path, text))
    assert "did you mean 'follow.terrain'?" in d.message


def test_undefined_agent_and_extern_declaration(tmp_path):
    text = CLEAN + "macro m: INFORM(sonar, x)\ncommitments: OBL(a, m)\n"
    d = only(check(tmp_path, text))
    assert d.message.startswith("undefined agent 'sonar' in a message")
    assert "extern agent sonar" in d.message
    assert where(d) == (5, 17, 22)
    assert check(tmp_path, "extern agent sonar\n" + text) == []


def test_agents_in_other_checked_files_are_known(tmp_path):
    sender = CLEAN + "macro m: INFORM(b, x)\ncommitments: OBL(a, m)\n"
    receiver = "agent b period 1\n"
    assert check(tmp_path, sender, receiver) == []
    assert "undefined agent 'b'" in only(check(tmp_path, sender)).message


def test_agent_defined_twice_across_files_notes_the_first(tmp_path):
    diags = check(tmp_path, CLEAN, CLEAN, names=["one.aop", "two.aop"])
    d = only(diags)
    assert d.path.endswith("two.aop") and where(d) == (1, 7, 8)
    assert d.notes[0].path.endswith("one.aop")
    assert "first defined here" in d.render()


def test_wrong_arity(tmp_path):
    d = only(check(tmp_path, HEADER + "capabilities: CAN(p(?t, ?p))\naction p(theta, phi)\n"
                   "commitments: OBL(a, p(1))\n"))
    assert d.message == "'p' takes 2 arguments (theta, phi), given 1"
    assert where(d) == (4, 21, 25)


def test_literal_argument_of_the_wrong_type(tmp_path):
    d = only(check(tmp_path, HEADER + "capabilities: CAN(p(?v))\naction p(theta: number)\n"
                   "commitments: OBL(a, p(up))\n"))
    assert "parameter 'theta' of 'p' is a number, given the symbol up" in d.message
    assert where(d) == (4, 23, 25)


def test_unknown_parameter_type(tmp_path):
    d = only(check(tmp_path, CLEAN + "action q(v: vector)\ncommitments: OBL(a, q(1))\n"
                   "capabilities: CAN(q(?v))\n"), "error")
    assert "unknown parameter type 'vector'" in d.message and where(d) == (5, 10, 19)


def test_unbound_variable_in_commit_rule_action(tmp_path):
    d = only(check(tmp_path, CLEAN + "action go(x)\ncapabilities: CAN(go(?x))\n"
                   "rules: COMMIT(INFORM(?s, data), B(ok), (a, go(?y)))\n"))
    assert d.message.startswith("unbound variable ?y")
    assert where(d) == (7, 47, 49)


def test_variables_bound_by_message_and_condition_are_fine(tmp_path):
    text = CLEAN + ("action go(x, y)\ncapabilities: CAN(go(?x, ?y))\n"
                    "rules: COMMIT(INFORM(?s, data, ?x), B(speed, ?y) and ?y > ?x, (?s, go(?x, ?y)))\n"
                    "extern agent s\n")
    text = "extern agent s\n" + text.replace("extern agent s\n", "")
    assert check(tmp_path, text) == []


def test_unbound_variable_in_comparison_and_in_initial_commitment(tmp_path):
    diags = check(tmp_path, CLEAN + "rules: COMMIT(true, ?v > 2, (a, x))\n"
                  "commitments: OBL(a, y(?w))\naction y(p)\ncapabilities: CAN(y(?p))\n")
    errors = sorted((where(d), d.message.split(":")[0]) for d in diags if d.is_error)
    assert errors == [((5, 21, 23), "unbound variable ?v"), ((6, 23, 25), "unbound variable ?w")]


def test_unbound_variable_in_macro_body_names_the_macro(tmp_path):
    d = only(check(tmp_path, CLEAN + "macro m(p): INFORM(a, f(p, ?q))\ncommitments: OBL(a, m(1))\n"))
    assert d.message == "unbound variable ?q: it is not a parameter of macro 'm'"
    assert where(d) == (5, 28, 30)


@pytest.mark.parametrize("extra, message, loc", [
    ("action x()\n", "action 'x' is defined twice", (5, 8, 9)),
    ("macro x: DO x\n", "macro 'x' has the name of a action", (5, 7, 8)),
    ("action y(p, p)\n", "parameter 'p' appears twice in 'y'", (5, 13, 14)),
    ("beliefs: B(f, 1)\nbeliefs: B(f, 2)\n", "belief about 'f' is given twice", (6, 10, 17)),
])
def test_duplicate_definitions(tmp_path, extra, message, loc):
    errors = [d for d in check(tmp_path, CLEAN + extra) if d.is_error]
    assert [(d.message, where(d)) for d in errors] == [(message, loc)]


def test_recursive_macros(tmp_path):
    text = CLEAN + "macro m: DO x THEN DO n\nmacro n: DO m ELSE DO x\ncommitments: OBL(a, m)\n"
    errors = [d for d in check(tmp_path, text) if d.is_error]
    assert [where(d) for d in errors] == [(5, 7, 8)]
    assert "m → n → m" in errors[0].message


def test_bad_period_and_timeout(tmp_path):
    diags = check(tmp_path, "agent a period 0 s\nagent b period 3 m\nagent c period 1\n"
                  "macro m: REQUEST(c, x) now timeout -1 s\nmacro k: REQUEST(c, x) now timeout 2 m\n"
                  "commitments: OBL(c, m) OBL(c, k)\n"
                  "rules: COMMIT(REQUEST(c, x), true, (c, x))\naction x()\ncapabilities: CAN(x)\n")
    errors = sorted((where(d), d.message) for d in diags if d.is_error)
    assert errors[0] == ((1, 16, 19), "the period must be greater than zero")
    assert errors[1] == ((2, 16, 19), "the period is a time: write it in s or ms, not m")
    assert errors[2][0] == (5, 36, 39) and "timeout" in errors[2][1]


def test_arithmetic_on_non_numbers_is_an_error(tmp_path):
    d = only(check(tmp_path, CLEAN + 'rules: COMMIT(true, B(v, ?v) and ?v + "s" > 1, (a, x))\n'))
    assert 'cannot compute with "s"' in d.message and where(d) == (5, 39, 42)


def test_capability_for_a_communicative_action_is_an_error(tmp_path):
    d = only(check(tmp_path, CLEAN + "capabilities: CAN(INFORM(a, f))\n"))
    assert "communicative actions are always capable" in d.message and where(d) == (5, 19, 31)


def test_unreachable_else_after_an_always_capable_alternative(tmp_path):
    text = CLEAN + "action y()\ncapabilities: B(ok) -> CAN(y)\naction z()\ncapabilities: CAN(z)\nmacro m: DO y ELSE DO x ELSE DO z\n" \
                   "commitments: OBL(a, m)\n"
    d = only(check(tmp_path, text), "warning")
    assert d.message.startswith("unreachable: 'x' is always capable")
    assert where(d) == (9, 33, 34)


def test_duplicated_alternative_is_unreachable(tmp_path):
    text = CLEAN + "action y()\naction z()\ncapabilities: B(ok) -> CAN(y)\ncapabilities: B(ok) -> CAN(z)\n" \
                   "macro m: DO y ELSE DO z ELSE DO y\ncommitments: OBL(a, m)\n"
    d = only(check(tmp_path, text), "warning")
    assert d.message == "duplicate alternative 'y' (already at line 9:13) can never be chosen"
    assert where(d) == (9, 33, 34)


def test_sends_make_the_next_else_alternative_unreachable(tmp_path):
    text = CLEAN + "macro m: INFORM(a, f) ELSE DO x\ncommitments: OBL(a, m)\n"
    assert "unreachable" in only(check(tmp_path, text), "warning").message


def test_action_that_no_capability_rule_allows(tmp_path):
    d = only(check(tmp_path, CLEAN + "action y()\ncommitments: OBL(a, y)\n"), "warning")
    assert d.message.startswith("no capability rule allows 'y'") and where(d) == (6, 21, 22)


def test_unused_declarations_and_duplicate_rules_warn(tmp_path):
    diags = check(tmp_path, CLEAN + "action y()\nrules: COMMIT(true, B(f), (a, x))\n"
                  "rules: COMMIT(true, B(f), (a, x))\n")
    warnings = sorted((where(d), d.message.split(" (")[0]) for d in diags)
    assert warnings == [((5, 8, 9), "action 'y' is never used"),
                        ((7, 8, 34), "duplicate commitment rule")]


def test_request_the_receiver_has_no_rule_for(tmp_path):
    sender = CLEAN + "macro m: REQUEST(b, fly)\ncommitments: OBL(a, m)\n"
    receiver = "agent b period 1\nrules: OBL(a, REQUEST, swim, a, go)\naction go()\ncapabilities: CAN(go)\n"
    d = only(check(tmp_path, sender, receiver), "warning")
    assert "agent 'b' has no commitment rule for REQUEST fly from 'a'" in d.message
    assert d.path.endswith("f0.aop") and where(d) == (5, 10, 25)
    assert check(tmp_path, sender, receiver.replace("swim", "fly")) == []


def test_initial_beliefs_must_be_ground(tmp_path):
    diags = check(tmp_path, CLEAN + "beliefs: B(f, ?v) B(g, h + 1) B(x(1) + 2, 3)\n")
    messages = sorted((where(d), d.message.split(":")[0]) for d in diags)
    assert messages == [((5, 15, 17), "initial beliefs are facts"),
                        ((5, 24, 25), "an initial belief cannot use the value of belief 'h'"),
                        ((5, 33, 37), "cannot compute with x(1)"),
                        ((5, 33, 41), "a fact is a name or name(args), not 'x(1) + 2'")]


def test_file_without_agents(tmp_path):
    d = only(check(tmp_path, "# nothing but a comment\nextern agent x\n"))
    assert d.message.startswith("no agent defined") and where(d) == (1, 1, 2)


def test_all_errors_of_all_files_are_reported_in_order(tmp_path):
    bad1 = HEADER + "commitments: OBL(nobody, x) OBL(a, y)\n"
    bad2 = "agent b period 1\ncommitments: OBL(b, z)\n"
    diags = check(tmp_path, bad1, bad2)
    assert [(Path(d.path).name, d.span.line, d.span.col) for d in diags] == [
        ("f0.aop", 2, 18), ("f0.aop", 2, 26), ("f0.aop", 2, 36), ("f1.aop", 2, 21)]


def test_syntax_error_in_one_file_does_not_hide_the_others(tmp_path):
    diags = check(tmp_path, "agent a period 1\nbeliefs: B(x,\n", CLEAN.replace("agent a", "agent c")
                  + "macro m: INFORM(a, f)\ncommitments: OBL(c, m)\n")
    assert [Path(d.path).name for d in diags] == ["f0.aop"]
    assert diags[0].message.startswith("unexpected end of file")
