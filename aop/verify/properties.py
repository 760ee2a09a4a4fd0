"""The properties file of `aop verify`: parse it, with located diagnostics, into `Property` objects.

    never shopkeeper: B(stock(?item), ?n) and ?n < 0       # an invariant over one agent's mind
    always customer: B(budget, ?b) and ?b >= 0
    respond shopkeeper to REQUEST within 2 s               # bounded response
    send pilot to plant every 0.8 s                        # a message (to the plant: a command) every 0.8 s
    no deadlock                                            # (always checked; may be written)
    no runaway

The line structure is properties.lark's; each condition is the language's mental condition,
parsed by aop.lang's parser inside a minimal agent text so that the syntax (and its error
messages) are exactly a program's. Errors are `path:line:col: error: ...` with the line and a caret.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lark import Lark, Token, UnexpectedInput

from aop.lang.ast import Span
from aop.lang.diagnostics import Diagnostic, DiagnosticError, diagnostic

_UNIT_S = {"ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0}
_PREFIX = "    COMMIT(true, "
_WRAPPER = "agent verify_property period 1 s\nrules:\n" + _PREFIX + "{}, (verify_property, noop))\n"


@dataclass(frozen=True)
class Property:
    """One property: `kind` ("never", "always", "respond", "no_deadlock", "no_runaway"), the
    agent it is about, its condition (source text and compiled function), the performative and
    time bound of a response property, and where it is written."""

    kind: str
    agent: str | None
    text: str
    span: Span
    condition: Any = None          # compile.condition(...) of the condition
    performative: str | None = None
    within_s: float | None = None
    receiver: str | None = None    # of a `send` property

    def describe(self) -> str:
        if self.kind in ("never", "always"):
            return f"{self.kind} {self.agent}: {self.text}"
        if self.kind == "respond":
            return f"respond {self.agent} to {self.performative} within {self.within_s:g} s"
        if self.kind == "send":
            return f"send {self.agent} to {self.receiver} every {self.within_s:g} s"
        return self.kind.replace("_", " ")


_parser: Lark | None = None


def _lark() -> Lark:
    global _parser
    if _parser is None:
        _parser = Lark.open(str(Path(__file__).with_name("properties.lark")), parser="lalr",
                            propagate_positions=True)
    return _parser


def parse_properties(text: str, path: str = "<properties>") -> list[Property]:
    """The properties of a file's text; DiagnosticError listing every problem."""
    lines = text.split("\n")
    if not text.endswith("\n"):
        text += "\n"
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as error:
        line, col = getattr(error, "line", 1) or 1, getattr(error, "column", 1) or 1
        found = getattr(error, "token", None)
        what = f"unexpected {str(found)!r}" if found not in (None, "") and str(found).strip() else "unexpected input"
        if isinstance(found, Token) and found.type == "$END":
            what = "unexpected end of file"
        message = (f"{what}: expected a property: 'never AGENT: CONDITION', 'always AGENT: CONDITION', "
                   "'respond AGENT to REQUEST within TIME', 'send AGENT to AGENT every TIME', 'no deadlock' or "
                   "'no runaway'")
        raise DiagnosticError([diagnostic("error", message, Span(path, line, col, line, col + 1), lines)]) from None
    out: list[Property] = []
    problems: list[Diagnostic] = []
    for node in tree.children:
        meta = node.meta
        span = Span(path, meta.line, meta.column, meta.end_line, meta.end_column)
        if node.data in ("never", "always"):
            name, cond = node.children
            try:
                out.append(Property(node.data, str(name), str(cond).strip(), span,
                                    _condition(str(cond), cond, path, lines)))
            except DiagnosticError as error:
                problems.extend(error.diagnostics)
        elif node.data in ("respond", "send"):
            name, other, dur = node.children
            number = float(dur.children[0])
            unit = str(dur.children[1]) if len(dur.children) > 1 else "s"
            seconds = number * _UNIT_S[unit]
            if seconds <= 0:
                problems.append(diagnostic("error", "the time bound must be greater than 0 s",
                                           Span(path, dur.meta.line, dur.meta.column, dur.meta.line,
                                                dur.meta.end_column), lines))
            if node.data == "respond":
                out.append(Property("respond", str(name), "", span, performative=str(other), within_s=seconds))
            else:
                out.append(Property("send", str(name), "", span, within_s=seconds, receiver=str(other)))
        else:
            out.append(Property(node.data, None, "", span))
    if problems:
        raise DiagnosticError(problems)
    return out


def _condition(text: str, token: Token, path: str, lines: list[str]) -> Any:
    """Parse `text` as a mental condition with aop.lang's parser; compile it for the interpreter."""
    from aop.lang.parser import parse_source
    from aop.runtime import compile as c

    stripped = text.rstrip()
    lead = len(stripped) - len(stripped.lstrip())
    try:
        program = parse_source(_WRAPPER.format(stripped), "<property>")
    except DiagnosticError as error:
        out = []
        for d in error.diagnostics:
            col = token.column
            if d.span is not None and d.span.line == 3:
                col = token.column + min(max(d.span.col - 1 - len(_PREFIX), 0), max(len(stripped) - 1, 0))
            message = d.message
            if d.span is not None and d.span.line == 3 and d.span.col - 1 - len(_PREFIX) >= len(stripped):
                # the error is in the wrapper after the condition: the condition stopped short
                expected = message.split("; ", 1)[1] if "; " in message else ""
                message = "the condition is incomplete" + (f"; {expected}" if expected else "")
            out.append(diagnostic("error", f"in the condition: {message}",
                                  Span(path, token.line, col, token.line, col + 1), lines))
        raise DiagnosticError(out) from None
    rule = program.agents[0].rules[0]
    if rule.condition is None:
        raise DiagnosticError([diagnostic("error", "expected a mental condition",
                                          Span(path, token.line, token.column + lead, token.line,
                                               token.column + len(stripped)), lines)])
    return c.condition(rule.condition)


def load_properties(path: str | Path) -> list[Property]:
    """Read and parse a properties file; DiagnosticError (unreadable file included)."""
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DiagnosticError([Diagnostic("error", "no such file", name)]) from None
    except (OSError, UnicodeDecodeError) as error:
        raise DiagnosticError([Diagnostic("error", f"cannot read: {error}", name)]) from None
    return parse_properties(text, name)


def program_properties(programs: list[Any]) -> list[Property]:
    """The properties written in the `properties:` sections of checked programs (aop.lang.ast.Program),
    as the same `Property` objects a properties file gives: `never C` in agent A's section is
    `never A: C` of a file, `respond to P within T` is `respond A to P within T`."""
    from aop.runtime import compile as c

    out: list[Property] = []
    for program in programs:
        for agent in program.agents:
            for decl in agent.properties:
                span = decl.span
                if decl.kind in ("never", "always"):
                    cond = decl.condition
                    out.append(Property(decl.kind, agent.name, _source(program.lines, cond.span), span,
                                        c.condition(cond)))
                elif decl.kind == "respond":
                    out.append(Property("respond", agent.name, "", span, performative=decl.performative,
                                        within_s=float(decl.within.value)))
                elif decl.kind == "send":
                    out.append(Property("send", agent.name, "", span, within_s=float(decl.within.value),
                                        receiver=decl.receiver))
                else:
                    out.append(Property(decl.kind, None, "", span))
    return out


def _source(lines: tuple[str, ...] | list[str], span: Span) -> str:
    """The text a span covers, its lines joined by single spaces."""
    if span.line == span.end_line:
        return lines[span.line - 1][span.col - 1:span.end_col - 1].strip()
    parts = [lines[span.line - 1][span.col - 1:]] + [lines[i] for i in range(span.line, span.end_line - 1)]
    parts.append(lines[span.end_line - 1][:span.end_col - 1])
    return " ".join(p.strip() for p in parts if p.strip())


def check_agents(properties: list[Property], agents: list[str], path: str, lines: list[str],
                 receivers: tuple[str, ...] = ()) -> None:
    """DiagnosticError for a property about an agent the system does not define (a `send`
    property's receiver may also be one of `receivers`, e.g. a vehicle's `plant`)."""
    problems = [diagnostic("error", f"no agent named {p.agent!r} in the system (agents: {', '.join(agents)})",
                           p.span, lines)
                for p in properties if p.agent is not None and p.agent not in agents]
    known = list(agents) + list(receivers)
    problems += [diagnostic("error", f"no agent named {p.receiver!r} in the system (receivers: {', '.join(known)})",
                            p.span, lines)
                 for p in properties if p.receiver is not None and p.receiver not in known]
    if problems:
        raise DiagnosticError(problems)


__all__ = ["Property", "check_agents", "load_properties", "parse_properties", "program_properties"]
