"""The checker: what a parsed program must also satisfy before it can run.

Errors: undefined agents, actions and macros; wrong arities and literal argument types; unbound
variables; duplicate definitions; recursive macros; bad periods and timeouts; arithmetic on
non-numbers. Warnings: ELSE alternatives that can never be reached, duplicated alternatives and
rules, primitive actions no capability rule allows, declarations never used, requests the receiving
agent has no rule for.

Agents are checked together: an agent may name any agent defined in the checked set, or one its
file declares with `extern agent NAME`.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from aop.input_files import DEFAULT_INPUT_LIMIT_BYTES, read_input

from . import ast
from .diagnostics import Diagnostic, DiagnosticError, diagnostic, sort_key
from .parser import parse_file

PARAM_TYPES = ("number", "symbol", "string", "term")
"""The types a parameter may be declared with; untyped parameters accept any term."""

_TIME_UNITS = (None, "s", "ms", "min", "h")
_NOT_TIMES = ("m", "cm", "mm", "deg", "rad")

# The words of the built-in actions, for "did you mean" on a misspelled one (parsed as a call).
_BUILTIN_ACTIONS = ("INFORM", "REQUEST", "UNREQUEST", "REFRAIN", "BELIEVE", "FORGET", "IF")

MIN_PERIOD_S = 1e-3
"""The shortest tick period (the scenario's agent periods have the same floor)."""
MAX_TIMEOUT_S = 3600.0
"""The longest `now` timeout, and the longest period."""


def check_files(paths: Sequence[str | Path], limit_bytes: int = DEFAULT_INPUT_LIMIT_BYTES,
                ) -> tuple[list[ast.Program], list[Diagnostic]]:
    """Parse and check the files together; all diagnostics of all files, in file and line order.
    A file larger than `limit_bytes` (a scenario's `limits.program_bytes`) is an error, not read.

    Returns the programs that parsed (checked or not) and the diagnostics. Never raises for bad input.
    A file named twice (by the same or another spelling of its path) is read once.
    """
    first_spelling: dict[Path, str | Path] = {}
    for path in paths:
        first_spelling.setdefault(Path(path).resolve(), path)
    paths = list(first_spelling.values())
    programs: list[ast.Program] = []
    by_file: dict[str, list[Diagnostic]] = {str(p): [] for p in paths}
    unparsed_agents: set[str] = set()
    for path in paths:
        try:
            programs.append(parse_file(path, limit_bytes))
        except DiagnosticError as exc:
            by_file[str(path)].extend(exc.diagnostics)
            unparsed_agents |= _agent_names_by_scan(path)
    for d in check_programs(programs, assumed_agents=unparsed_agents):
        by_file.setdefault(d.path, []).append(d)
    ordered = [d for diags in by_file.values() for d in sorted(diags, key=sort_key)]
    return programs, ordered


def check_programs(programs: Sequence[ast.Program],
                   assumed_agents: Iterable[str] = ()) -> list[Diagnostic]:
    """Check parsed programs together. `assumed_agents` are taken as defined (files that failed to parse)."""
    out: list[Diagnostic] = []
    agents: dict[str, tuple[ast.Agent, ast.Program]] = {}
    for program in programs:
        if not program.agents:
            span = ast.Span(program.path, 1, 1, 1, 2)
            out.append(diagnostic("error", "no agent defined: a program needs `agent NAME period T`",
                                  span, program.lines))
        for agent in program.agents:
            if agent.name in agents:
                first, first_program = agents[agent.name]
                out.append(diagnostic(
                    "error", f"agent '{agent.name}' is defined twice", agent.name_span, program.lines,
                    [diagnostic("note", "first defined here", first.name_span, first_program.lines)]))
            else:
                agents[agent.name] = (agent, program)
    defined = {name: agent for name, (agent, _) in agents.items()}
    for program in programs:
        known = set(defined) | set(assumed_agents) | {e.name for e in program.externs}
        for agent in program.agents:
            checker = _AgentChecker(agent, program, known, defined)
            try:
                checker.run()
            except RecursionError:
                checker.error("program too deeply nested to check", agent.name_span)
            out.extend(checker.diagnostics)
    return out


def load_programs(paths: Sequence[str | Path]) -> list[ast.Program]:
    """Parse and check the files; the programs if there is no error, else `DiagnosticError`."""
    programs, diagnostics = check_files(paths)
    if any(d.is_error for d in diagnostics):
        raise DiagnosticError(diagnostics)
    return programs


def _agent_names_by_scan(path: str | Path) -> set[str]:
    """Agent names in a file that did not parse, so that others naming them get no extra errors."""
    try:
        text = read_input(path).decode("utf-8", errors="replace")
    except OSError:                      # InputFileError included: a file not read is not scanned
        return set()
    return set(re.findall(r"\bagent[ \t]+([A-Za-z_][\w.&]*)", text))


# --------------------------------------------------------------------------- tree helpers


def _subnodes(node) -> Iterator:
    for f in fields(node):
        if f.name in ("span", "name_span"):
            continue
        value = getattr(node, f.name)
        if isinstance(value, tuple):
            yield from (v for v in value if is_dataclass(v))
        elif is_dataclass(value):
            yield value


def _walk(node) -> Iterator:
    """The node and everything below it."""
    if node is None:
        return
    yield node
    for child in _subnodes(node):
        yield from _walk(child)


def _vars(node) -> list[ast.Var]:
    return [n for n in _walk(node) if isinstance(n, ast.Var)]


def _binders(cond) -> set[str]:
    """Variables a condition binds when it holds: those of its positive patterns."""
    if isinstance(cond, (ast.Belief, ast.Commitment, ast.Capable)):
        return {v.name for v in _vars(cond)}
    if isinstance(cond, ast.And):
        return set().union(*(_binders(c) for c in cond.items))
    if isinstance(cond, ast.Or):
        sets = [_binders(c) for c in cond.items]
        return set.intersection(*sets) if sets else set()
    return set()


def show(node) -> str:
    """A short readable spelling of a term or action, for messages."""
    if isinstance(node, ast.Call):
        return node.name + (f"({', '.join(show(a) for a in node.args)})" if node.args else "")
    if isinstance(node, (ast.Symbol, ast.BeliefRef)):
        return node.name
    if isinstance(node, ast.Var):
        return "?" + node.name
    if isinstance(node, ast.Number):
        return f"{node.value:g}"
    if isinstance(node, ast.String):
        return f'"{node.value}"'
    if isinstance(node, ast.Bool):
        return "true" if node.value else "false"
    if isinstance(node, ast.Compound):
        return f"{node.functor}({', '.join(show(a) for a in node.args)})"
    if isinstance(node, ast.BinOp):
        return f"{show(node.left)} {node.op} {show(node.right)}"
    if isinstance(node, ast.Neg):
        return f"-{show(node.operand)}"
    if isinstance(node, ast.Send):
        return f"{node.kind}({show(node.to)}, {show(node.content)})"
    if isinstance(node, ast.Refrain):
        return f"REFRAIN({show(node.action)})"
    if isinstance(node, ast.Now):
        return "now"
    if isinstance(node, ast.Believe):
        parts = [node.time, node.fact, node.value]
        return f"BELIEVE({', '.join(show(p) for p in parts if p is not None)})"
    if isinstance(node, ast.Forget):
        return f"FORGET({show(node.fact)})"
    if isinstance(node, ast.If):
        return f"IF … DO {show(node.action)}"
    return {ast.Choice: "(… OR …)", ast.Else: "(… ELSE …)", ast.Seq: "(… THEN …)"}.get(
        type(node), "…")


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


# ------------------------------------------------------------------------------ one agent


class _AgentChecker:
    """Checks one agent; collects diagnostics in `self.diagnostics`."""

    def __init__(self, agent: ast.Agent, program: ast.Program, known_agents: set[str],
                 defined_agents: dict[str, ast.Agent]):
        self.agent = agent
        self.lines = program.lines
        self.known_agents = known_agents
        self.defined_agents = defined_agents
        self.diagnostics: list[Diagnostic] = []
        self.actions: dict[str, ast.ActionDecl] = {}
        self.macros: dict[str, ast.Macro] = {}
        self.used: set[str] = set()          # actions and macros referenced by executable code
        self.executed_primitives: dict[str, ast.Call] = {}
        self.refrained: set[str] = set()

    # -- reporting

    def error(self, message: str, span: ast.Span, notes=()) -> None:
        self.diagnostics.append(diagnostic("error", message, span, self.lines, notes))

    def warning(self, message: str, span: ast.Span) -> None:
        self.diagnostics.append(diagnostic("warning", message, span, self.lines))

    def note(self, message: str, span: ast.Span) -> Diagnostic:
        return diagnostic("note", message, span, self.lines)

    # -- the passes

    def run(self) -> None:
        a = self.agent
        self._period()
        self._definitions()
        self.refrained = {n.action.name for n in _walk(a) if isinstance(n, ast.Refrain)
                          and isinstance(n.action, ast.Call)}
        self._beliefs()
        for c in a.commitments:
            self._agent_ref(c.agent, set(), "an initial commitment")
            self._action(c.action, set(), "initial commitments cannot have variables")
            self._due(c.due, set(), "initial commitments cannot have variables")
        self._duplicates(a.capabilities, "capability rule")
        for rule in a.capabilities:
            self._capability(rule)
        self._duplicates(a.derived, "belief rule")
        self._derived()
        self._duplicates(a.rules, "commitment rule")
        for rule in a.rules:
            self._commit_rule(rule)
        for m in a.macros:
            params = {p.name for p in m.params}
            self._action(m.body, params, f"it is not a parameter of macro '{m.name}'")
        self._duplicates(a.properties, "property")
        for prop in a.properties:
            self._property(prop)
        self._macro_cycles()
        self._never_capable()
        self._unused()

    def _period(self) -> None:
        period = self.agent.period
        if period.unit not in _TIME_UNITS:
            self.error(f"the period is a time: write it in s or ms, not {period.unit}", period.span)
        elif period.value <= 0:
            self.error("the period must be greater than zero", period.span)
        elif not MIN_PERIOD_S <= period.value <= MAX_TIMEOUT_S:
            self.error(f"the period must lie between {MIN_PERIOD_S * 1e3:g} ms and {MAX_TIMEOUT_S:g} s (a tick "
                       "costs tens of microseconds of T800 time: a shorter period misses every deadline)",
                       period.span)

    def _definitions(self) -> None:
        for decl in list(self.agent.actions) + list(self.agent.macros):
            kind = "action" if isinstance(decl, ast.ActionDecl) else "macro"
            first = self.actions.get(decl.name) or self.macros.get(decl.name)
            if first is not None:
                first_kind = "action" if isinstance(first, ast.ActionDecl) else "macro"
                what = f"{kind} '{decl.name}' is defined twice" if kind == first_kind else \
                    f"{kind} '{decl.name}' has the name of a {first_kind}"
                self.error(what, decl.name_span, [self.note("first defined here", first.name_span)])
                continue
            (self.actions if kind == "action" else self.macros)[decl.name] = decl
            seen: dict[str, ast.Param] = {}
            for p in decl.params:
                if p.name in seen:
                    self.error(f"parameter '{p.name}' appears twice in '{decl.name}'", p.span)
                seen[p.name] = p
                if p.type is not None and p.type not in PARAM_TYPES:
                    self.error(f"unknown parameter type '{p.type}'; use one of "
                               f"{', '.join(PARAM_TYPES)}", p.span)

    def _beliefs(self) -> None:
        seen: dict[tuple, ast.Belief] = {}
        for b in self.agent.beliefs:
            for v in _vars(b):
                self.error(f"initial beliefs are facts: variable ?{v.name} has no value here",
                           v.span)
            for ref in (n for n in _walk(b) if isinstance(n, ast.BeliefRef)):
                self.error(f"an initial belief cannot use the value of belief '{ref.name}'",
                           ref.span)
            for ref in (n for n in _walk(b) if isinstance(n, ast.Now)):
                self.error("an initial belief cannot use `now`; write the time as a number or a "
                           "clock time (8:30)", ref.span)
            if b.time is not None and not isinstance(b.time, ast.Number):
                self.error("the time of a belief must be a number", b.time.span)
            self._fact(b.fact)
            self._terms(b)
            key = (b.fact, b.time)
            if key in seen:
                self.error(f"belief about '{show(b.fact)}' is given twice", b.span,
                           [self.note("first given here", seen[key].span)])
            else:
                seen[key] = b

    def _due(self, due, bound: set[str], hint: str) -> None:
        """A due time (`... at TIME`): a time in seconds, over bound variables, beliefs and `now`."""
        if due is None:
            return
        for v in _vars(due):
            self._bound(v, bound, hint)
        if isinstance(due, (ast.String, ast.Bool, ast.Compound, ast.Symbol)):
            self.error(f"a due time is a number of seconds (a time, `now + 10 min`, 8:30), not "
                       f"{show(due)}", due.span)
        for n in _walk(due):
            if isinstance(n, ast.Number) and n.unit in _NOT_TIMES:
                self.error(f"a due time is a time: write it in s, ms, min or h, not {n.unit}", n.span)
        self._terms(due)

    def _fact(self, fact) -> None:
        if not isinstance(fact, (ast.Symbol, ast.Compound, ast.Var)):
            self.error(f"a fact is a name or name(args), not '{show(fact)}'", fact.span)

    def _duplicates(self, items: Sequence, what: str) -> None:
        seen: dict = {}
        for item in items:
            if item in seen:
                self.warning(f"duplicate {what} (the same as line {seen[item].span.line}) "
                             "has no effect", item.span)
            else:
                seen[item] = item

    def _capability(self, rule: ast.CapabilityRule) -> None:
        target = rule.action
        bound = {v.name for v in _vars(target)}
        if isinstance(target, ast.Call):
            self._call(target, bound, "")
        elif isinstance(target, (ast.Send, ast.Refrain, ast.Choice, ast.Else, ast.Seq, ast.Believe,
                                 ast.Forget, ast.If)):
            self.error("CAN(...) names an action or macro (communicative actions are always capable, "
                       "and so are belief updates)", target.span)
        for name in rule.variables:
            if name not in bound:
                self.warning(f"quantified variable '{name}' does not appear in CAN(...)", rule.span)
        if rule.condition is not None:
            self._condition(rule.condition, bound | _binders(rule.condition))

    def _derived(self) -> None:
        """Belief rules: bound variables, one value per fact at a time (rules that give one fact
        different values need conditions that exclude each other), no derived fact that depends on
        itself, and no other way of setting a derived fact."""
        rules = self.agent.derived
        by_fact: dict = {}
        for rule in rules:
            bound = _binders(rule.condition)
            self._condition(rule.condition, bound)
            belief = rule.belief
            self._fact(belief.fact)
            self._terms(belief)
            if belief.time is not None or belief.since is not None:
                self.error("a derived belief is about no particular time: write B(fact, value)",
                           belief.span)
            for v in _vars(belief):
                self._bound(v, bound, "bind it in a belief pattern of the rule's condition")
            for name in rule.variables:
                if name not in {v.name for v in _vars(rule)}:
                    self.warning(f"quantified variable '{name}' does not appear in the rule", rule.span)
            by_fact.setdefault(derived_key(belief.fact), []).append(rule)
        for key, group in by_fact.items():
            for i, first in enumerate(group):
                for second in group[i + 1:]:
                    if first.belief.fact != second.belief.fact and not _vars(first.belief.fact) \
                            and not _vars(second.belief.fact):
                        continue
                    if _same_value(first.belief, second.belief) or exclusive(first.condition, second.condition):
                        continue
                    self.error(f"two belief rules can derive different values for '{show(second.belief.fact)}' "
                               "at once: make their conditions exclude each other (a condition and its "
                               "`not`, x < c and x >= c, or two values of one belief)", second.span,
                               [self.note("the other rule", first.span)])
        names = {k for k in by_fact if k is not None}
        for b in self.agent.beliefs:
            if derived_key(b.fact) in names:
                self.error(f"'{show(b.fact)}' is a derived belief (its belief rules give it): it "
                           "cannot be an initial belief", b.span)
        for n in _walk(self.agent):
            if isinstance(n, (ast.Believe, ast.Forget)) and derived_key(n.fact) in names:
                verb = "BELIEVE" if isinstance(n, ast.Believe) else "FORGET"
                self.error(f"'{show(n.fact)}' is a derived belief (its belief rules give it): {verb} "
                           "cannot change it", n.span)
        # a derived fact whose rules read it, directly or through other derived facts
        reads = {k: set().union(*(fact_reads(r.condition) for r in group)) & names
                 for k, group in by_fact.items() if k is not None}
        reported: set = set()
        for start in sorted(reads):
            path = _cycle(reads, start)
            if path is not None and start not in reported:
                reported.update(path)
                self.error(f"derived belief '{start}' depends on itself "
                           f"({' → '.join(path + [start])}): belief rules are evaluated in order of "
                           "what they read", by_fact[start][0].span)

    def _commit_rule(self, rule: ast.CommitRule) -> None:
        bound: set[str] = set()
        seen: dict = {}
        for msg in rule.messages:
            self._agent_ref(msg.sender, {v.name for v in _vars(msg.sender)}, "a message pattern")
            if msg.kind == "INFORM":
                self._fact(msg.content)
            elif isinstance(msg.content, ast.Send):
                self._fact(msg.content.content)
            self._terms(msg)
            bound |= {v.name for v in _vars(msg)}
            if msg in seen:
                self.warning("the same message pattern twice in a conjunction matches two equal "
                             "messages of one tick; write it once", msg.span)
            seen[msg] = msg
        if rule.condition is not None:
            bound = bound | _binders(rule.condition)
            self._condition(rule.condition, bound)
        for c in rule.commitments:
            hint = "bind it in the message pattern or in a belief of the condition"
            self._agent_ref(c.agent, bound, "a commitment")
            self._action(c.action, bound, hint)
            self._due(c.due, bound, hint)

    # -- conditions

    def _property(self, prop: ast.PropertyDecl) -> None:
        """A `properties:` entry: a condition checked like a rule's, a response bound that is a time."""
        if prop.condition is not None:
            self._condition(prop.condition, _binders(prop.condition))
        if prop.kind in ("respond", "send"):
            within = prop.within
            if not isinstance(within, ast.Number):
                self.error("the response bound is a time: write a number, as in 'within 2 s'",
                           getattr(within, "span", prop.span))
            elif within.unit not in _TIME_UNITS:
                self.error(f"the response bound is a time: write it in s, ms, min or h, not {within.unit}",
                           within.span)
            elif within.value <= 0:
                self.error("the response bound must be greater than 0 s", within.span)

    def _condition(self, cond, bound: set[str]) -> None:
        if isinstance(cond, ast.And):
            inner = bound | _binders(cond)
            for item in cond.items:
                self._condition(item, inner)
        elif isinstance(cond, (ast.Or, ast.Not)):
            for item in (cond.items if isinstance(cond, ast.Or) else (cond.item,)):
                self._condition(item, bound | _binders(item))
        elif isinstance(cond, ast.Compare):
            for v in _vars(cond):
                if v.name not in bound:
                    self.error(f"unbound variable ?{v.name}: bind it in a belief pattern "
                               f"(B(fact, ?{v.name})) of this condition", v.span)
            self._terms(cond)
        elif isinstance(cond, ast.Belief):
            self._fact(cond.fact)
            self._terms(cond)
            if cond.since is not None and not isinstance(cond.since, (ast.Var, ast.Number)):
                for v in _vars(cond.since):
                    self.error(f"`since` takes a variable (to bind the time the belief came to be "
                               f"held) or a number, not an expression with ?{v.name}", v.span)
        elif isinstance(cond, ast.Commitment):
            self._agent_ref(cond.agent, bound, "a condition")
            self._action(cond.action, bound, "", reference=False)
        elif isinstance(cond, ast.Capable):
            self._action(cond.action, bound, "", reference=False)

    # -- actions

    def _action(self, action, bound: set[str], hint: str, reference: bool = True) -> None:
        """Check an action; `reference` marks it as executable (for the unused/capable warnings)."""
        if isinstance(action, ast.Call):
            self._call(action, bound, hint, reference)
        elif isinstance(action, ast.Var):
            self._bound(action, bound, hint)
        elif isinstance(action, ast.Refrain):
            self._action(action.action, bound, hint, reference=False)
        elif isinstance(action, (ast.Believe, ast.Forget)):
            self._fact(action.fact)
            for v in _vars(action):
                self._bound(v, bound, hint)
            self._terms(action)
        elif isinstance(action, ast.If):
            inner = bound | _binders(action.condition)
            self._condition(action.condition, inner)
            self._action(action.action, inner, hint, reference)
        elif isinstance(action, ast.Send):
            self._send(action, bound, hint)
        elif isinstance(action, (ast.Choice, ast.Else)):
            for alt in action.alternatives:
                self._action(alt, bound, hint, reference)
            self._alternatives(action)
        elif isinstance(action, ast.Seq):
            for step in action.steps:
                self._action(step, bound, hint, reference)

    def _bound(self, var: ast.Var, bound: set[str], hint: str) -> None:
        if var.name not in bound:
            self.error(f"unbound variable ?{var.name}" + (f": {hint}" if hint else ""), var.span)

    def _call(self, call: ast.Call, bound: set[str], hint: str, reference: bool = True) -> None:
        decl = self.actions.get(call.name) or self.macros.get(call.name)
        if decl is None:
            names = list(self.actions) + list(self.macros)
            close = difflib.get_close_matches(call.name, names, n=1, cutoff=0.7)
            builtin = difflib.get_close_matches(call.name.upper(), _BUILTIN_ACTIONS, n=1, cutoff=0.7)
            if close:
                suggestion = f"; did you mean '{close[0]}'?"
            elif builtin:
                suggestion = f"; did you mean '{builtin[0]}'? (keywords are upper case)"
            else:
                suggestion = "; declare it with `action NAME(...)` or define it with `macro NAME: ...`"
            self.error(f"undefined action or macro '{call.name}'{suggestion}", call.span)
        else:
            if reference:
                self.used.add(call.name)
                if isinstance(decl, ast.ActionDecl):
                    self.executed_primitives.setdefault(call.name, call)
            if len(call.args) != len(decl.params):
                names = ", ".join(p.name for p in decl.params)
                self.error(f"'{call.name}' takes {_plural(len(decl.params), 'argument')}"
                           + (f" ({names})" if names else "") + f", given {len(call.args)}",
                           call.span)
            else:
                for arg, param in zip(call.args, decl.params):
                    self._argument_type(arg, param, call.name)
        for arg in call.args:
            for v in _vars(arg):
                self._bound(v, bound, hint)
            self._terms(arg)

    def _argument_type(self, arg, param: ast.Param, name: str) -> None:
        literal = {ast.Number: "number", ast.String: "string", ast.Symbol: "symbol"}.get(type(arg))
        if param.type not in ("number", "string", "symbol") or literal is None:
            return
        if literal != param.type:
            self.error(f"parameter '{param.name}' of '{name}' is a {param.type}, given the "
                       f"{literal} {show(arg)}", arg.span)

    def _send(self, send: ast.Send, bound: set[str], hint: str) -> None:
        self._agent_ref(send.to, bound, "a message")
        for part in (send.content, send.value, send.timeout):
            if part is None:
                continue
            for v in _vars(part):
                self._bound(v, bound, hint)
        if send.kind == "INFORM":
            self._fact(send.content)
        self._terms(send)
        if send.timeout is not None:
            t = send.timeout
            if isinstance(t, ast.Number) and (t.unit not in _TIME_UNITS or t.value <= 0):
                self.error("a timeout is a time greater than zero, in s or ms", t.span)
            elif isinstance(t, ast.Number) and t.value > MAX_TIMEOUT_S:
                self.error(f"a timeout is at most {MAX_TIMEOUT_S:g} s: a longer wait is a hang (two agents "
                           "waiting on each other would block without a report)", t.span)
        if isinstance(send.content, ast.Send):
            if send.kind == "INFORM":
                self.error("INFORM tells a fact; to ask for an INFORM, REQUEST it", send.content.span)
            elif send.content.kind != "INFORM":
                self.error(f"a REQUEST may ask for an action or an INFORM, not a "
                           f"{send.content.kind}", send.content.span)
            else:
                self._fact(send.content.content)
        if send.kind != "INFORM" and isinstance(send.to, ast.Symbol) and \
                isinstance(send.content, (ast.Call, ast.Send)):
            receiver = self.defined_agents.get(send.to.name)
            me, content = self.agent.name, send.content
            if receiver is None:
                pass
            elif send.kind == "REQUEST" and not _has_rule_for(receiver, "REQUEST", me, content):
                self.warning(f"agent '{receiver.name}' has no commitment rule for REQUEST "
                             f"{show(content)} from '{me}': it will be ignored", send.span)
            elif send.kind == "UNREQUEST" and not (
                    _has_rule_for(receiver, "REQUEST", me, content)
                    or _has_rule_for(receiver, "UNREQUEST", me, content)
                    or _may_hold(receiver, me, content)):
                # an UNREQUEST drops the commitments a REQUEST made (or a standing one to the sender)
                self.warning(f"agent '{receiver.name}' neither commits to {show(content)} for "
                             f"'{me}' nor has a rule for UNREQUEST of it: the UNREQUEST withdraws "
                             "nothing", send.span)

    def _agent_ref(self, ref, bound: set[str], where: str) -> None:
        if isinstance(ref, ast.Var):
            self._bound(ref, bound, "")
        elif isinstance(ref, ast.Symbol):
            if ref.name not in self.known_agents:
                close = difflib.get_close_matches(ref.name, sorted(self.known_agents), n=1, cutoff=0.75)
                hint = f"did you mean '{close[0]}'? " if close else ""
                self.error(f"undefined agent '{ref.name}' in {where}; {hint}define it in a checked "
                           f"file or declare it with `extern agent {ref.name}`", ref.span)
        else:
            self.error(f"expected an agent name in {where}, not '{show(ref)}'", ref.span)

    def _terms(self, node) -> None:
        """Arithmetic is on numbers only: reject strings, truth values and structures in it."""
        for n in _walk(node):
            operands = (n.left, n.right) if isinstance(n, (ast.BinOp, ast.Compare)) else \
                (n.operand,) if isinstance(n, ast.Neg) else ()
            for operand in operands:
                if isinstance(operand, (ast.String, ast.Bool, ast.Compound)):
                    self.error(f"cannot compute with {show(operand)}: arithmetic and comparisons "
                               "take numbers", operand.span)

    # -- ELSE / OR alternatives

    def _alternatives(self, node) -> None:
        seen: dict = {}
        for alt in node.alternatives:
            if alt in seen:
                first = seen[alt]
                self.warning(f"duplicate alternative '{show(alt)}' (already at line "
                             f"{first.span.line}:{first.span.col}) can never be chosen", alt.span)
            else:
                seen[alt] = alt
        if isinstance(node, ast.Else):
            for i, alt in enumerate(node.alternatives[:-1]):
                if self._always_capable(alt, set()):
                    rest = node.alternatives[i + 1]
                    self.warning(f"unreachable: '{show(alt)}' is always capable, so the ELSE "
                                 "alternatives after it never run", rest.span)
                    break

    def _always_capable(self, action, seen: set[str]) -> bool:
        """True when `action` is capable whatever the mental state (so an ELSE after it is dead)."""
        if isinstance(action, (ast.Send, ast.Refrain, ast.Believe, ast.Forget)):
            return True
        if isinstance(action, ast.If):
            return self._always_capable(action.action, seen)
        if isinstance(action, (ast.Choice, ast.Else)):
            return any(self._always_capable(a, seen) for a in action.alternatives)
        if isinstance(action, ast.Seq):
            return self._always_capable(action.steps[0], seen)
        if not isinstance(action, ast.Call) or action.name in self.refrained:
            return False
        unconditional = any(r.condition is None and r.action == action
                            for r in self.agent.capabilities)
        if unconditional:
            return True
        macro = self.macros.get(action.name)
        if macro is None or macro.params or action.name in seen:
            return False
        if any(isinstance(r.action, ast.Call) and r.action.name == action.name
               for r in self.agent.capabilities):
            return False            # a capability rule names the macro: it decides, not the body
        return self._always_capable(macro.body, seen | {action.name})

    # -- whole-agent properties

    def _macro_cycles(self) -> None:
        calls = {name: [n.name for n in _walk(m.body) if isinstance(n, ast.Call)
                        and n.name in self.macros]
                 for name, m in self.macros.items()}
        # A macro named in an argument that the callee runs (`DO twice(go)` with `macro twice(x): DO x`)
        # is expanded too: recursion through a parameter.
        runs = _parameters_run(self.macros)
        for name, m in self.macros.items():
            for node in _walk(m.body):
                if isinstance(node, ast.Call) and node.name in runs:
                    for index in runs[node.name]:
                        if index < len(node.args):
                            calls[name].extend(_macro_names(node.args[index], self.macros))
        reported: set[str] = set()
        for start in self.macros:
            # Depth-first search with an explicit stack: (macro, path to it).
            stack = [(start, [start])]
            visited: set[str] = set()
            while stack:
                name, path = stack.pop()
                for callee in calls.get(name, []):
                    if callee == start and start not in reported:
                        reported.update(path)
                        cycle = " → ".join(path + [start])
                        self.error(f"macro '{start}' expands into itself ({cycle}); a macro cannot "
                                   "call itself", self.macros[start].name_span)
                    elif callee not in visited:
                        visited.add(callee)
                        stack.append((callee, path + [callee]))

    def _never_capable(self) -> None:
        rules = self.agent.capabilities
        if any(isinstance(r.action, ast.Var) for r in rules):
            return  # a quantified rule may make any action capable
        allowed = {r.action.name for r in rules if isinstance(r.action, ast.Call)}
        for name, call in self.executed_primitives.items():
            if name not in allowed:
                self.warning(f"no capability rule allows '{name}', so it never runs; add "
                             f"CAN({name}) under capabilities:", call.span)

    def _unused(self) -> None:
        for decl in list(self.actions.values()) + list(self.macros.values()):
            if decl.name not in self.used:
                kind = "action" if isinstance(decl, ast.ActionDecl) else "macro"
                self.warning(f"{kind} '{decl.name}' is never used", decl.name_span)


def derived_key(fact) -> str | None:
    """The name a derived fact is known by (its functor), or None for a variable fact."""
    if isinstance(fact, ast.Symbol):
        return fact.name
    if isinstance(fact, ast.Compound):
        return fact.functor
    return None


def fact_reads(cond) -> set:
    """The belief names a condition reads (`B(f, ...)`, a bare name in arithmetic); "*" for a
    belief pattern whose fact is a variable."""
    out: set = set()
    for n in _walk(cond):
        if isinstance(n, ast.Belief):
            key = derived_key(n.fact)
            out.add("*" if key is None else key)
        elif isinstance(n, ast.BeliefRef):
            out.add(n.name)
    return out


def _cycle(reads: dict, start: str) -> list | None:
    """A path start → ... that comes back to start in the `reads` graph, or None."""
    stack, seen = [(start, [start])], set()
    while stack:
        node, path = stack.pop()
        for nxt in sorted(reads.get(node, ())):
            if nxt == start:
                return path
            if nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, path + [nxt]))
    return None


def _same_value(a: ast.Belief, b: ast.Belief) -> bool:
    return a.fact == b.fact and a.value == b.value


_COMPLEMENT = {"<": ">=", ">=": "<", ">": "<=", "<=": ">", "==": "!=", "!=": "=="}


def _conjuncts(cond) -> list:
    return list(cond.items) if isinstance(cond, ast.And) else [cond]


def exclusive(a, b) -> bool:
    """Whether two conditions can be seen not to hold at once: one has a conjunct whose negation
    is a conjunct of the other (`c` and `not c`, `x < 3` and `x >= 3`), or they need two different
    constant values of one belief (`B(state, q1)` and `B(state, q2)`)."""
    for x in _conjuncts(a):
        for y in _conjuncts(b):
            if isinstance(x, ast.Not) and x.item == y or isinstance(y, ast.Not) and y.item == x:
                return True
            if isinstance(x, ast.Compare) and isinstance(y, ast.Compare) and x.left == y.left \
                    and x.right == y.right and _COMPLEMENT[x.op] == y.op:
                return True
            if isinstance(x, ast.Belief) and isinstance(y, ast.Belief) and x.fact == y.fact \
                    and x.time is None and y.time is None and not _vars(x.fact) \
                    and _constant(x.value) and _constant(y.value) and x.value != y.value:
                return True
    return False


def _constant(value) -> bool:
    return isinstance(value, (ast.Symbol, ast.Number, ast.String, ast.Bool))


def _parameters_run(macros: dict) -> dict[str, set[int]]:
    """For each macro, the indices of the parameters its expansion runs as actions (`DO x`), directly
    or by passing them to another macro at a position that one runs (a fixed point)."""
    runs: dict[str, set[int]] = {name: set() for name in macros}
    changed = True
    while changed:
        changed = False
        for name, m in macros.items():
            params = [p.name for p in m.params]
            found = set(runs[name])
            for node in _actions_of(m.body):
                if isinstance(node, ast.Var) and node.name in params:
                    found.add(params.index(node.name))
                elif isinstance(node, ast.Call) and node.name in runs:
                    for index in runs[node.name]:
                        arg = node.args[index] if index < len(node.args) else None
                        if isinstance(arg, ast.Var) and arg.name in params:
                            found.add(params.index(arg.name))
            if found != runs[name]:
                runs[name], changed = found, True
    return runs


def _actions_of(action) -> Iterator:
    """The action nodes of a macro body (not the terms inside them)."""
    stack = [action]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, (ast.Choice, ast.Else)):
            stack.extend(node.alternatives)
        elif isinstance(node, ast.Seq):
            stack.extend(node.steps)
        elif isinstance(node, (ast.Refrain, ast.If)):
            stack.append(node.action)


def _macro_names(term, macros: dict) -> list[str]:
    """The macros a term names (a symbol, or a compound's functor), however deep."""
    found = []
    for node in _walk(term):
        name = node.name if isinstance(node, (ast.Symbol, ast.Call)) else getattr(node, "functor", None)
        if isinstance(name, str) and name in macros:
            found.append(name)
    return found


def _same_head(pattern, content) -> bool:
    """Whether an action pattern may match a requested action (same name and arity, or a variable)."""
    if isinstance(pattern, ast.Var):
        return True
    if isinstance(pattern, ast.Call) and isinstance(content, ast.Call):
        return pattern.name == content.name and len(pattern.args) == len(content.args)
    if isinstance(pattern, ast.Send) and isinstance(content, ast.Send):
        fact, asked = pattern.content, content.content
        if isinstance(fact, ast.Var) or isinstance(asked, ast.Var):
            return True
        name = lambda f: f.functor if isinstance(f, ast.Compound) else getattr(f, "name", None)
        return pattern.kind == content.kind and name(fact) == name(asked)
    return False


def _has_rule_for(receiver: ast.Agent, kind: str, sender: str, content) -> bool:
    """Whether some commitment rule of `receiver` can match this request from `sender`."""
    for rule in receiver.rules:
        for msg in rule.messages:
            if msg.kind != kind:
                continue
            if isinstance(msg.sender, ast.Symbol) and msg.sender.name != sender:
                continue
            if _same_head(msg.content, content):
                return True
    return False


def _may_hold(receiver: ast.Agent, sender: str, content) -> bool:
    """Whether `receiver` may hold a commitment to `sender` for `content` without a REQUEST: a
    standing one, or one a rule adds (for the sender, or for a variable agent)."""
    pairs = list(receiver.commitments) + [c for r in receiver.rules for c in r.commitments]
    for c in pairs:
        to_sender = isinstance(c.agent, ast.Var) or (isinstance(c.agent, ast.Symbol)
                                                     and c.agent.name == sender)
        action = c.action.action if isinstance(c.action, ast.Refrain) else c.action
        if to_sender and _same_head(action, content.action if isinstance(content, ast.Refrain)
                                    else content):
            return True
    return False
