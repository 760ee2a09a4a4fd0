"""Each construct of the language parses into the node it names, with the right source span."""

from __future__ import annotations

import math

import pytest

from aop.lang import ast, parse_source


def agent_of(body: str, header: str = "agent a period 1 s\n") -> ast.Agent:
    program = parse_source(header + body, "t.aop")
    assert len(program.agents) == 1
    return program.agents[0]


def macro_body(text: str):
    return agent_of(f"macro m:\n{text}\n").macros[0].body


def test_agent_header_name_period_and_spans():
    program = parse_source("agent pilot period 400 ms\n", "p.aop")
    a = program.agents[0]
    assert a.name == "pilot"
    assert a.period == ast.Number(0.4, "ms", span=None)
    assert math.isclose(a.period.value, 0.4)
    assert (a.name_span.line, a.name_span.col, a.name_span.end_col) == (1, 7, 12)
    assert (a.period.span.col, a.period.span.end_col) == (20, 26)
    assert a.span.file == "p.aop"


def test_several_agents_and_extern_declarations_in_one_file():
    program = parse_source("extern agent x, y.z\nagent a period 1\nagent b period 2\n", "f.aop")
    assert [a.name for a in program.agents] == ["a", "b"]
    assert [e.name for e in program.externs] == ["x", "y.z"]
    assert (program.externs[1].span.line, program.externs[1].span.col) == (1, 17)


@pytest.mark.parametrize("text, fact, value, time", [
    ("B(altitude, 3.2)", ast.Symbol("altitude", None), ast.Number(3.2, None, None), None),
    ("B(0.0, altitude, 3.2)", ast.Symbol("altitude", None), ast.Number(3.2, None, None),
     ast.Number(0.0, None, None)),
    ("B(follow.terrain, safe)", ast.Symbol("follow.terrain", None), ast.Symbol("safe", None), None),
    ("B(obstacle(1, -2))", ast.Compound("obstacle", (ast.Number(1.0, None, None),
                                                     ast.Neg(ast.Number(2.0, None, None), None)),
                                        None), None, None),
    ('B(name, "Ada \\"L\\"")', ast.Symbol("name", None), ast.String('Ada "L"', None), None),
    ("B(ready, true)", ast.Symbol("ready", None), ast.Bool(True, None), None),
])
def test_belief_forms(text, fact, value, time):
    belief = agent_of(f"beliefs:\n  {text}\n").beliefs[0]
    assert belief == ast.Belief(fact, value, time, None)
    assert (belief.span.line, belief.span.col, belief.span.end_col) == (3, 3, 3 + len(text))


@pytest.mark.parametrize("written, si", [("25 m", 25.0), ("30 cm", 0.3), ("5mm", 0.005),
                                         ("200 ms", 0.2), ("90 deg", math.pi / 2), ("1.5e1 s", 15.0),
                                         ("2 rad", 2.0), ("7", 7.0)])
def test_numbers_with_units_are_converted_to_si(written, si):
    value = agent_of(f"beliefs: B(x, {written})").beliefs[0].value
    assert math.isclose(value.value, si)
    assert value.unit == (written.lstrip("0123456789.e ") or None)


def test_commitments_and_paper_spacing_of_dotted_names():
    a = agent_of("commitments:\n  OBL (pilot, keep. maneuvering)\n  OBL(mapper, check.data&go)\n")
    assert a.commitments == (
        ast.Commitment(ast.Symbol("pilot", None), ast.Call("keep.maneuvering", (), None), None),
        ast.Commitment(ast.Symbol("mapper", None), ast.Call("check.data&go", (), None), None))
    span = a.commitments[0].action.span
    assert (span.line, span.col, span.end_col) == (3, 15, 32)


@pytest.mark.parametrize("rule", ["forall maneuver: B(maneuver, safe) -> CAN(maneuver)",
                                  "∀ maneuver: B(maneuver, safe) → CAN(maneuver)"])
def test_quantified_capability_rule_binds_its_variable(rule):
    cap = agent_of(f"capabilities:\n  {rule}\n").capabilities[0]
    assert cap == ast.CapabilityRule(
        ("maneuver",), ast.Belief(ast.Var("maneuver", None), ast.Symbol("safe", None), None, None),
        ast.Var("maneuver", None), None)
    assert (cap.span.line, cap.span.col, cap.span.end_col) == (3, 3, 3 + len(rule))


def test_unconditional_and_conditional_capability_rules():
    caps = agent_of("capabilities:\n  CAN(x)\n  B(depth, ?d) and ?d > 2 m -> CAN(y(?d))\n"
                    "action x()\naction y(d)\n").capabilities
    assert caps[0] == ast.CapabilityRule((), None, ast.Call("x", (), None), None)
    assert caps[1].condition == ast.And((
        ast.Belief(ast.Symbol("depth", None), ast.Var("d", None), None, None),
        ast.Compare(">", ast.Var("d", None), ast.Number(2.0, "m", None), None)), None)
    assert caps[1].action == ast.Call("y", (ast.Var("d", None),), None)


def test_paper_form_commitment_rule():
    rule = agent_of("rules:\n  OBL(sonar, INFORM, data, pilot, check.data&go)\n").rules[0]
    assert rule.form == "paper"
    assert rule.message == ast.MessageCondition("INFORM", ast.Symbol("sonar", None),
                                                ast.Symbol("data", None), None, None)
    assert rule.condition is None
    assert rule.commitments == (ast.Commitment(ast.Symbol("pilot", None),
                                               ast.Call("check.data&go", (), None), None),)


def test_paper_form_request_rule_has_an_action_as_content():
    rule = agent_of("rules: OBL(pilot, REQUEST, check.reference.coordinates, pilot, "
                    "search.free.spaces&inform)").rules[0]
    assert rule.message.kind == "REQUEST"
    assert rule.message.content == ast.Call("check.reference.coordinates", (), None)


def test_agent0_commit_rule_with_message_and_mental_conditions():
    rule = agent_of("rules:\n  COMMIT(REQUEST(?a, go.to(?x)), B(?a, friend) && !OBL(?a, stop),"
                    " (pilot, go.to(?x)), (?a, INFORM(?a, ok)))\n").rules[0]
    assert rule.form == "agent0"
    assert rule.message == ast.MessageCondition("REQUEST", ast.Var("a", None),
                                                ast.Call("go.to", (ast.Var("x", None),), None),
                                                None, None)
    assert isinstance(rule.condition, ast.And)
    assert rule.condition.items[1] == ast.Not(ast.Commitment(ast.Var("a", None),
                                                             ast.Call("stop", (), None), None), None)
    assert len(rule.commitments) == 2
    assert isinstance(rule.commitments[1].action, ast.Send)


def test_commit_rule_without_message_and_inform_pattern_with_value():
    rules = agent_of("rules:\n  COMMIT(true, R4 < limit, (a, x))\n"
                     "  COMMIT(INFORM(s, range, ?r), ?r >= 3, (a, x))\n").rules
    assert rules[0].message is None
    assert rules[0].condition == ast.Compare("<", ast.BeliefRef("R4", None),
                                             ast.BeliefRef("limit", None), None)
    assert rules[1].message.value == ast.Var("r", None)


@pytest.mark.parametrize("cond, expected", [
    ("%1 or %2 and not %3", "Or(And(Not))"),
    ("(%1 || %2) && %3", "And(Or)"),
    ("¬%1 ∧ %2 ∨ %3", "Or(And(Not))"),
    ("%1 OR %2 OR %3", "Or"),
])
def test_boolean_operators_and_precedence(cond, expected):
    text = cond
    for i in "123":
        text = text.replace("%" + i, f"B(f{i})")
    rule = agent_of(f"rules: COMMIT(true, {text}, (a, x))").rules[0]

    def shape(node):
        if isinstance(node, (ast.And, ast.Or)):
            inner = [shape(i) for i in node.items if isinstance(i, (ast.And, ast.Or, ast.Not))]
            return type(node).__name__ + (f"({','.join(inner)})" if inner else "")
        if isinstance(node, ast.Not):
            return "Not"
        return ""
    assert shape(rule.condition) == expected


def test_arithmetic_precedence_unary_minus_and_belief_references():
    cond = agent_of("rules: COMMIT(true, -x + 2 * (y - 1) / z != 0, (a, x))").rules[0].condition
    x, y, z = (ast.BeliefRef(n, None) for n in "xyz")
    one, two, zero = (ast.Number(v, None, None) for v in (1.0, 2.0, 0.0))
    assert cond == ast.Compare("!=", ast.BinOp(
        "+", ast.Neg(x, None),
        ast.BinOp("/", ast.BinOp("*", two, ast.BinOp("-", y, one, None), None), z, None), None),
        zero, None)


def test_action_declarations_with_typed_and_untyped_parameters():
    actions = agent_of("action follow.terrain()\naction set.pitch(theta: number, why)\n"
                       "action stop\n").actions
    assert [(a.name, a.params) for a in actions] == [
        ("follow.terrain", ()), ("set.pitch", (ast.Param("theta", "number", None),
                                               ast.Param("why", None, None))), ("stop", ())]
    assert (actions[1].name_span.line, actions[1].name_span.col) == (3, 8)


def test_paper_macro_choice_with_parentheses():
    body = macro_body("DO emerge OR (cruise. at. constant. depth OR maneuver. near. terrain)")
    call = lambda n: ast.Call(n, (), None)  # noqa: E731
    assert body == ast.Choice((call("emerge"), ast.Choice(
        (call("cruise.at.constant.depth"), call("maneuver.near.terrain")), None)), None)
    assert (body.span.line, body.span.col) == (3, 4)


def test_paper_else_chain_is_one_flat_priority_list():
    body = macro_body("DO follow. terrain\nELSE\nDO careful. terrain. following ELSE DO investigate."
                      " terrain\nELSE\nDO collision. avoidance. near. terrain")
    assert isinstance(body, ast.Else)
    assert [a.name for a in body.alternatives] == [
        "follow.terrain", "careful.terrain.following", "investigate.terrain",
        "collision.avoidance.near.terrain"]
    last = body.alternatives[-1].span
    assert (last.line, last.col, last.end_col) == (7, 4, 39)


def test_sequence_binds_looser_than_else_and_else_looser_than_or():
    body = macro_body("DO a ; DO b OR c ELSE d THEN e")
    assert isinstance(body, ast.Seq) and len(body.steps) == 3
    middle = body.steps[1]
    assert isinstance(middle, ast.Else) and isinstance(middle.alternatives[0], ast.Choice)


def test_macro_parameters_become_variables_in_the_body():
    m = agent_of("macro go.to(x, z): DO set.target(x, z + 1) THEN DO x\n").macros[0]
    assert m.params == (ast.Param("x", None, None), ast.Param("z", None, None))
    first, second = m.body.steps
    assert first.args == (ast.Var("x", None), ast.BinOp("+", ast.Var("z", None),
                                                        ast.Number(1.0, None, None), None))
    assert second == ast.Var("x", None)


@pytest.mark.parametrize("text, mode, timeout, reply, express", [
    ("REQUEST(mapper, check.reference.coordinates) now timeout 0.2 s", "now", 0.2, None, False),
    ("REQUEST(mapper, check.reference.coordinates) future as answer", "future", None, "answer",
     False),
    ("INFORM(pilot, obstacle(x, z)) express", "past", None, None, True),
    ("INFORM(pilot, obstacle(x, z))", "past", None, None, False),
    ("UNREQUEST(mapper, search) past express", "past", None, None, True),
    ("REQUEST(m, s) now timeout 50 ms express", "now", 0.05, None, True),
])
def test_send_modes(text, mode, timeout, reply, express):
    send = macro_body(text)
    assert isinstance(send, ast.Send)
    assert (send.mode, send.reply, send.express) == (mode, reply, express)
    assert (send.timeout.value if send.timeout else None) == pytest.approx(timeout)
    assert (send.span.col, send.span.end_col) == (1, len(text) + 1)


def test_inform_content_and_value_and_request_content_is_an_action():
    inform, request, refrain = macro_body("INFORM(p, speed, 2 * 3) ; REQUEST(p, go(1)) ; "
                                          "REFRAIN(emerge)").steps
    assert inform.content == ast.Symbol("speed", None)
    assert inform.value == ast.BinOp("*", ast.Number(2.0, None, None), ast.Number(3.0, None, None),
                                     None)
    assert request.content == ast.Call("go", (ast.Number(1.0, None, None),), None)
    assert refrain == ast.Refrain(ast.Call("emerge", (), None), None)


def test_comments_in_both_spellings_and_sections_in_any_order():
    a = agent_of("# hash comment\n-- dash comment\ncapabilities: CAN(x) -- trailing\n"
                 "beliefs: B(y)  # trailing\nbeliefs: B(z)\naction x()\n")
    assert [b.fact.name for b in a.beliefs] == ["y", "z"]
    assert len(a.capabilities) == 1


def test_spans_ignore_structure_equality_but_keep_positions():
    one = agent_of("beliefs: B(x, 1)").beliefs[0]
    two = agent_of("beliefs:\n\n   B(x,1)").beliefs[0]
    assert one == two and one.span != two.span


def test_unicode_comparison_spellings_are_normalised():
    cond = agent_of("rules: COMMIT(true, a ≤ b, (a, x))").rules[0].condition
    assert cond.op == "<="


def test_empty_sections_and_agent_without_items():
    a = agent_of("beliefs:\ncommitments:\nrules:\ncapabilities:\n")
    assert a.beliefs == a.commitments == a.rules == a.capabilities == ()
