"""The AGENT0 constructs in the front end: timed commitments, `now`, units and clock times, `since`,
message conjunctions, IF, REQUEST of INFORM, BELIEVE / FORGET — their trees and their diagnostics."""

from __future__ import annotations

from pathlib import Path

import pytest

from aop.lang import DiagnosticError, ast, check_files, parse_source


def agent(text: str) -> ast.Agent:
    return parse_source(text, "t.aop").agents[0]


def check(tmp_path: Path, *sources: str):
    paths = []
    for i, text in enumerate(sources):
        path = tmp_path / f"f{i}.aop"
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return check_files(paths)[1]


def errors(diags, severity="error"):
    return [d for d in diags if d.severity == severity]


def test_units_of_time_and_clock_times_are_seconds():
    a = agent("agent a period 1 min\nbeliefs:\n B(x, 2 h)\n B(8:30, y, 1)\n B(z, 23:59:30)\n")
    assert a.period.value == 60.0
    assert a.beliefs[0].value.value == 7200.0
    assert a.beliefs[1].time.value == 8 * 3600 + 30 * 60 and a.beliefs[1].time.unit == "clock"
    assert a.beliefs[2].value.value == 23 * 3600 + 59 * 60 + 30
    assert agent("agent a period 2 m\n").period.unit == "m"      # `m` stays metres, `min` minutes


def test_a_commitment_may_carry_a_due_time_over_now_and_bindings():
    a = agent("agent a period 1 s\ncommitments:\n OBL(a, x at 8:00)\n"
              "rules:\n COMMIT(REQUEST(?c, y), B(t, ?d), (?c, y at ?d - 1 h), (a, x))\n")
    assert a.commitments[0].due == ast.Number(28800.0, "clock", None)
    first, second = a.rules[0].commitments
    assert first.due == ast.BinOp("-", ast.Var("d", None), ast.Number(3600.0, "h", None), None)
    assert second.due is None
    rule = agent("agent a period 1 s\nrules:\n COMMIT(true, true, (a, x at now + 10 min))\n").rules[0]
    assert rule.commitments[0].due.left == ast.Now(None)


def test_since_binds_when_a_belief_came_to_be_held():
    cond = agent("agent a period 1 s\nrules:\n COMMIT(true, B(f, ?v) since ?t and now - ?t > 5 s, (a, x))\n"
                 ).rules[0].condition
    belief, compare = cond.items
    assert belief.since == ast.Var("t", None) and belief.time is None
    assert compare.left == ast.BinOp("-", ast.Now(None), ast.Var("t", None), None)


def test_message_conjunctions_and_questions_in_rule_patterns():
    rule = agent("agent a period 1 s\nrules:\n"
                 " COMMIT(REQUEST(?c, INFORM(?c, seats(?f))) and INFORM(?c, paid) and "
                 "UNREQUEST(?c, y), true, (?c, x))\n").rules[0]
    kinds = [m.kind for m in rule.messages]
    assert kinds == ["REQUEST", "INFORM", "UNREQUEST"] and rule.message is rule.messages[0]
    question = rule.messages[0].content
    assert isinstance(question, ast.Send) and question.kind == "INFORM"
    assert question.content == ast.Compound("seats", (ast.Var("f", None),), None)


def test_if_believe_and_forget_in_a_macro():
    body = agent("agent a period 1 s\nmacro m:\n IF B(x, ?v) and ?v > 1 DO y(?v) THEN BELIEVE(x, 2) "
                 "THEN BELIEVE(now, z, 1) THEN BELIEVE(w) THEN FORGET(x)\n").macros[0].body
    step_if, b2, b3, b1, forget = body.steps
    assert isinstance(step_if, ast.If) and step_if.action == ast.Call("y", (ast.Var("v", None),), None)
    assert (b2.fact, b2.value, b2.time) == (ast.Symbol("x", None), ast.Number(2.0, None, None), None)
    assert b3.time == ast.Now(None) and b1.value is None
    assert forget == ast.Forget(ast.Symbol("x", None), None)


def test_an_inform_pattern_cannot_hold_an_inform():
    with pytest.raises(DiagnosticError) as exc:
        parse_source("agent a period 1 s\nrules:\n COMMIT(INFORM(?c, INFORM(?c, x)), true, (a, y))\n", "t.aop")
    (d,) = exc.value.diagnostics
    assert "a REQUEST may ask for one" in d.message and (d.span.line, d.span.col) == (3, 20)


CLEAN = """\
extern agent world
agent a period 1 s
beliefs:
    B(9:00, departs(f1), true)
capabilities:
    CAN(x)
    CAN(y(?v))
commitments:
    OBL(a, x at 8:00)
rules:
    COMMIT(REQUEST(?c, book(?f)) and INFORM(?c, paid(?f)), B(?d, departs(?f), true),
           (?c, m(?f) at ?d - 1 h))
    COMMIT(REQUEST(?c, INFORM(?c, departs(?f))), true, (?c, INFORM(?c, departs(?f))))
action x()
action y(v)
macro m(f):
    IF B(?t, departs(f), ?w) DO y(?t) THEN BELIEVE(sold(f)) THEN FORGET(paid(f))
"""


def test_the_new_constructs_check_clean(tmp_path):
    assert check(tmp_path, CLEAN) == []


@pytest.mark.parametrize("change,message,line,col", [
    ("THEN BELIEVE(sold(f))", "undefined action or macro 'BELEIVE'; did you mean 'BELIEVE'?", 17, 44),
    ("DO y(?t)", "undefined action or macro 'yy'", 17, 33),
    ("DO y(?t)", "unbound variable ?q", 17, 35),
    ("(?c, m(?f) at ?d - 1 h)", "a due time is a time: write it in s, ms, min or h, not m", 12, 31),
    ("(?c, m(?f) at ?d - 1 h)", "unbound variable ?e", 12, 26),
    ("(?c, m(?f) at ?d - 1 h)", "a due time is a number of seconds", 12, 26),
    ("B(9:00, departs(f1), true)", "an initial belief cannot use `now`", 4, 7),
    ("CAN(x)\n", "CAN(...) names an action or macro", 6, 9),
])
def test_diagnostics_of_the_new_constructs(tmp_path, change, message, line, col):
    replacement = {
        "undefined action or macro 'BELEIVE'": "THEN BELEIVE(sold(f))",
        "undefined action or macro 'yy'": "DO yy(?t)",
        "unbound variable ?q": "DO y(?q)",
        "a due time is a time": "(?c, m(?f) at ?d - 1 m)",
        "unbound variable ?e": "(?c, m(?f) at ?e)",
        "a due time is a number": "(?c, m(?f) at later)",
        "an initial belief": "B(now, departs(f1), true)",
        "CAN(...)": "CAN(BELIEVE(x))\n",
    }
    key = next(k for k in replacement if message.startswith(k))
    source = CLEAN.replace(change, replacement[key], 1)
    diags = errors(check(tmp_path, source))
    assert any(d.message.startswith(message) and (d.span.line, d.span.col) == (line, col)
               for d in diags), [d.render() for d in diags]


def test_a_variable_bound_by_an_if_condition_is_bound_only_in_its_action(tmp_path):
    source = CLEAN.replace("THEN FORGET(paid(f))", "THEN FORGET(paid(?t))")
    (d,) = errors(check(tmp_path, source))
    assert d.message.startswith("unbound variable ?t") and d.span.line == 17


TALKERS = """\
agent asker period 1 s
commitments:
    OBL(asker, go)
macro go:
    DO REQUEST(server, INFORM(asker, weather)) THEN DO UNREQUEST(server, job)
    THEN DO UNREQUEST(server, held) THEN DO REQUEST(server, INFORM(asker, price))
agent server period 1 s
commitments:
    OBL(asker, held)
capabilities:
    CAN(job)
    CAN(held)
rules:
    COMMIT(REQUEST(?c, INFORM(?c, weather)), true, (?c, INFORM(?c, weather)))
    COMMIT(REQUEST(asker, job), true, (asker, job))
action job()
action held()
"""


def test_request_and_unrequest_warnings_know_questions_and_what_an_unrequest_withdraws(tmp_path):
    warnings = errors(check(tmp_path, TALKERS), "warning")
    # UNREQUEST of a requested action or of a standing commitment to the sender: no warning;
    # a question with no rule for it: "it will be ignored"
    assert [d.message for d in warnings] == [
        "agent 'server' has no commitment rule for REQUEST INFORM(asker, price) from 'asker': "
        "it will be ignored"]
    source = TALKERS.replace("UNREQUEST(server, held)", "UNREQUEST(server, other)") \
        + "action other()\nmacro use:\n DO other\ncapabilities: CAN(other)\ncommitments: OBL(server, use)\n"
    warnings = errors(check(tmp_path, source), "warning")
    assert any("neither commits to other for 'asker' nor has a rule for UNREQUEST of it"
               in d.message for d in warnings), [d.render() for d in warnings]


def test_an_inform_of_an_inform_is_an_error(tmp_path):
    source = "agent a period 1 s\ncommitments:\n OBL(a, m)\nmacro m:\n DO INFORM(a, INFORM(a, x))\n"
    with pytest.raises(DiagnosticError):
        parse_source(source, "t.aop")


def test_the_papers_rule_form_takes_a_question_and_a_due_time():
    rule = agent("agent a period 1 s\nrules:\n"
                 " OBL(?c, REQUEST, INFORM(?c, depth), ?c, INFORM(?c, depth) at now + 1 s)\n").rules[0]
    assert rule.form == "paper" and isinstance(rule.messages[0].content, ast.Send)
    assert rule.commitments[0].due == ast.BinOp("+", ast.Now(None), ast.Number(1.0, "s", None), None)
