"""Source text → `Program`: decode, parse with the LALR grammar, build the AST, bind names in scope.

The Lark parser is built once and cached. The AST is built during parsing by `AstBuilder` (a Lark
Transformer run inline), so no recursion follows the nesting of the input; the tree's depth is then
checked without recursion before any recursive pass sees it. Bad input of any kind ends in a
`DiagnosticError`, never in another exception.
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass, fields, is_dataclass, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from aop.input_files import DEFAULT_INPUT_LIMIT_BYTES, InputFileError, read_input

from . import ast, grammar_cache
from .diagnostics import Diagnostic, DiagnosticError, diagnostic
from .scope import bind_names

MAX_DEPTH = 100
"""The deepest nesting of actions, conditions and terms a program may have."""

UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0, "m": 1.0, "cm": 1e-2,
                           "mm": 1e-3, "deg": math.pi / 180.0, "rad": 1.0}
"""Units a number may carry, and the factor to SI base units (seconds, metres, radians)."""

# Tokens that carry meaning; the others (keywords, punctuation) only shape the tree.
_MEANINGFUL = frozenset({"NAME", "VAR", "NUMBER", "STRING", "CMP"})

_CMP_SPELLINGS = {"≤": "<=", "≥": ">=", "≠": "!="}


# ------------------------------------------------------------------ helpers private to the builder


@dataclass(frozen=True, slots=True)
class _Part:
    """A piece of a construct that is not a node of its own (a mode, a parameter list, a section)."""

    kind: str
    value: Any
    span: ast.Span


_NO_MESSAGE = "no-message"


class AstBuilder(Transformer):
    """One method per grammar rule (or alias); each gets the rule's children, tokens included."""

    def __init__(self) -> None:
        super().__init__(visit_tokens=False)
        self.path = "<string>"
        self.lines: list[str] = []
        self.keywords: frozenset[str] = frozenset()

    # -- spans and children

    def _pos(self, item: Any, end: bool) -> tuple[int, int]:
        if isinstance(item, Token):
            return (item.end_line, item.end_column) if end else (item.line, item.column)
        span = item.span
        return (span.end_line, span.end_col) if end else (span.line, span.col)

    def _span(self, children: list) -> ast.Span:
        line, col = self._pos(children[0], end=False)
        end_line, end_col = self._pos(children[-1], end=True)
        return ast.Span(self.path, line, col, end_line, end_col)

    def _token_span(self, token: Token) -> ast.Span:
        return ast.Span(self.path, token.line, token.column, token.end_line, token.end_column)

    @staticmethod
    def _nodes(children: list) -> list:
        """The children that carry meaning: nodes, parts and meaningful tokens."""
        return [c for c in children if not isinstance(c, Token) or c.type in _MEANINGFUL]

    def _name(self, token: Token) -> str:
        """A name as the program means it: without the spaces the paper puts after its dots.

        Keywords are reserved even where the contextual lexer would let them pass as names.
        """
        if token.value in self.keywords:
            raise self._error(f"'{token.value}' is a keyword and cannot be used as a name",
                              self._token_span(token))
        return "".join(token.value.split())

    def _error(self, message: str, span: ast.Span) -> DiagnosticError:
        return DiagnosticError([diagnostic("error", message, span, self.lines)])

    # -- program structure

    def start(self, c):
        return c

    def extern_decl(self, c):
        names = [t for t in c if isinstance(t, Token) and t.type == "NAME"]
        return _Part("externs", [ast.ExternAgent(self._name(t), self._token_span(t)) for t in names],
                     self._span(c))

    def agent(self, c):
        n = self._nodes(c)
        name, period, items = n[0], n[1], n[2:]
        groups: dict[str, list] = {"beliefs": [], "commitments": [], "capabilities": [], "rules": [],
                                   "derived": [], "properties": []}
        actions, macros = [], []
        for item in items:
            if isinstance(item, _Part):
                groups[item.kind].extend(item.value)
            elif isinstance(item, ast.ActionDecl):
                actions.append(item)
            else:
                macros.append(item)
        return ast.Agent(self._name(name), self.number([period]), tuple(groups["beliefs"]),
                         tuple(groups["commitments"]), tuple(groups["capabilities"]),
                         tuple(groups["rules"]), tuple(actions), tuple(macros),
                         self._span(c), self._token_span(name), tuple(groups["derived"]),
                         tuple(groups["properties"]))

    def _section(self, kind: str, c):
        return _Part(kind, self._nodes(c), self._span(c))

    def beliefs_section(self, c):
        return self._section("beliefs", c)

    def commitments_section(self, c):
        return self._section("commitments", c)

    def capabilities_section(self, c):
        return self._section("capabilities", c)

    def rules_section(self, c):
        return self._section("rules", c)

    def derived_section(self, c):
        return self._section("derived", c)

    def properties_section(self, c):
        return self._section("properties", c)

    def never_property(self, c):
        return ast.PropertyDecl("never", self._nodes(c)[0], None, None, None, self._span(c))

    def always_property(self, c):
        return ast.PropertyDecl("always", self._nodes(c)[0], None, None, None, self._span(c))

    def respond_property(self, c):
        kind, within = self._nodes(c)
        return ast.PropertyDecl("respond", None, kind.value, within, None, self._span(c))

    def send_property(self, c):
        to, within = self._nodes(c)
        return ast.PropertyDecl("send", None, None, within, self._name(to), self._span(c))

    def no_deadlock_property(self, c):
        return ast.PropertyDecl("no_deadlock", None, None, None, None, self._span(c))

    def no_runaway_property(self, c):
        return ast.PropertyDecl("no_runaway", None, None, None, None, self._span(c))

    def derived_rule(self, c):
        n = self._nodes(c)
        variables = n[0].value if isinstance(n[0], _Part) else ()
        return ast.DerivedRule(tuple(variables), n[-2], n[-1], self._span(c))

    # -- data bases

    def belief(self, c):
        terms = self._nodes(c)
        if len(terms) == 1:
            return ast.Belief(terms[0], None, None, self._span(c))
        if len(terms) == 2:
            return ast.Belief(terms[0], terms[1], None, self._span(c))
        return ast.Belief(terms[1], terms[2], terms[0], self._span(c))

    def commitment(self, c):
        n = self._nodes(c)
        due = n[2].value if len(n) > 2 else None
        return ast.Commitment(n[0], n[1], self._span(c), due)

    def committed(self, c):
        agent, action = self._nodes(c)
        return ast.Commitment(agent, action, self._span(c))

    def due(self, c):
        return _Part("due", self._nodes(c)[0], self._span(c))

    def capability_rule(self, c):
        n = self._nodes(c)
        variables = n[0].value if isinstance(n[0], _Part) else ()
        return ast.CapabilityRule(tuple(variables), n[-2], n[-1].value, self._span(c))

    def capability_fact(self, c):
        return ast.CapabilityRule((), None, c[0].value, self._span(c))

    def forall(self, c):
        names = [self._name(t) for t in c if isinstance(t, Token) and t.type == "NAME"]
        return _Part("forall", names, self._span(c))

    def can_target(self, c):
        return _Part("can", self._nodes(c)[0], self._span(c))

    def paper_rule(self, c):
        n = self._nodes(c)
        sender, kind, content, beneficiary, action = n[:5]
        due = n[5].value if len(n) > 5 else None
        span = self._span(c)
        if isinstance(content, ast.Send) and kind.value == "INFORM":
            raise self._error("an INFORM pattern takes a fact here, not an INFORM (a REQUEST may "
                              "ask for one)", content.span)
        message = ast.MessageCondition(kind.value, sender, self._content(kind.value, content),
                                       None, span)
        commitment = ast.Commitment(beneficiary, action, span, due)
        return ast.CommitRule((message,), None, (commitment,), "paper", span)

    def agent0_rule(self, c):
        n = self._nodes(c)
        messages = () if n[0] == _NO_MESSAGE else n[0].value
        return ast.CommitRule(messages, n[1], tuple(n[2:]), "agent0", self._span(c))

    def msg_conditions(self, c):
        return _Part("messages", tuple(self._nodes(c)), self._span(c))

    def inform_pattern(self, c):
        n = self._nodes(c)
        value = n[2] if len(n) > 2 else None
        return ast.Send("INFORM", n[0], n[1], value, "past", None, None, False, self._span(c))

    def msg_condition(self, c):
        n = self._nodes(c)
        kind, sender, content = n[0].value, n[1], n[2]
        value = n[3] if len(n) > 3 else None
        if isinstance(content, ast.Send) and kind == "INFORM":
            raise self._error("an INFORM pattern takes a fact here, not an INFORM (a REQUEST may "
                              "ask for one: REQUEST(?sender, INFORM(...)))", content.span)
        if value is not None and kind != "INFORM":
            raise self._error(f"a {kind} pattern takes a sender and an action, not a value",
                              value.span)
        return ast.MessageCondition(kind, sender, self._content(kind, content), value,
                                    self._span(c))

    def no_message(self, c):
        return _NO_MESSAGE

    def msg_kind(self, c):
        return _Part("kind", c[0].value, self._span(c))

    def commit_pair(self, c):
        n = self._nodes(c)
        due = n[2].value if len(n) > 2 else None
        return ast.Commitment(n[0], n[1], self._span(c), due)

    def _content(self, kind: str, term):
        """The content of a message pattern: a fact for INFORM, an action for (UN)REQUEST."""
        if kind == "INFORM" or isinstance(term, ast.Send):
            return term
        if isinstance(term, ast.Symbol):
            return ast.Call(term.name, (), term.span)
        if isinstance(term, ast.Compound):
            return ast.Call(term.functor, term.args, term.span)
        if isinstance(term, ast.Var):
            return term
        raise self._error(f"a {kind} pattern needs an action here (a name, name(args) or ?var)",
                          term.span)

    # -- actions and macros

    def action_decl(self, c):
        n = self._nodes(c)
        params = n[1].value if len(n) > 1 else ()
        return ast.ActionDecl(self._name(n[0]), tuple(params), self._span(c), self._token_span(n[0]))

    def macro(self, c):
        n = self._nodes(c)
        params = n[1].value if len(n) > 2 else ()
        return ast.Macro(self._name(n[0]), tuple(params), n[-1], self._span(c), self._token_span(n[0]))

    def params(self, c):
        return _Part("params", self._nodes(c), self._span(c))

    def param(self, c):
        names = [t for t in c if isinstance(t, Token) and t.type == "NAME"]
        kind = self._name(names[1]) if len(names) > 1 else None
        return ast.Param(self._name(names[0]), kind, self._span(c))

    def seq(self, c):
        return ast.Seq(tuple(self._nodes(c)), self._span(c))

    def else_(self, c):
        return ast.Else(tuple(self._nodes(c)), self._span(c))

    def choice(self, c):
        return ast.Choice(tuple(self._nodes(c)), self._span(c))

    def do_step(self, c):
        return c[1]

    def paren_action(self, c):
        return c[1]

    def refrain(self, c):
        return ast.Refrain(self._nodes(c)[0], self._span(c))

    def believe_action(self, c):
        terms = self._nodes(c)
        if len(terms) == 1:
            return ast.Believe(terms[0], None, None, self._span(c))
        if len(terms) == 2:
            return ast.Believe(terms[0], terms[1], None, self._span(c))
        return ast.Believe(terms[1], terms[2], terms[0], self._span(c))

    def forget_action(self, c):
        return ast.Forget(self._nodes(c)[0], self._span(c))

    def if_step(self, c):
        n = self._nodes(c)
        return ast.If(n[0], n[1], self._span(c))

    def call(self, c):
        n = self._nodes(c)
        return ast.Call(self._name(n[0]), tuple(n[1:]), self._span(c))

    def _send(self, kind: str, c):
        n = self._nodes(c)
        mode = n.pop() if isinstance(n[-1], _Part) else None
        to, content = n[0], n[1]
        value = n[2] if len(n) > 2 else None
        mode_name, timeout, reply, express = mode.value if mode else ("past", None, None, False)
        return ast.Send(kind, to, content, value, mode_name, timeout, reply, express, self._span(c))

    def inform(self, c):
        return self._send("INFORM", c)

    def request(self, c):
        return self._send("REQUEST", c)

    def unrequest(self, c):
        return self._send("UNREQUEST", c)

    @staticmethod
    def _express(c) -> bool:
        return any(isinstance(t, Token) and t.value == "express" for t in c)

    def past_mode(self, c):
        return _Part("mode", ("past", None, None, self._express(c)), self._span(c))

    def now_mode(self, c):
        timeout = self._nodes(c)[0]
        return _Part("mode", ("now", timeout, None, self._express(c)), self._span(c))

    def future_mode(self, c):
        name = next(t for t in c if isinstance(t, Token) and t.type == "NAME")
        return _Part("mode", ("future", None, self._name(name), self._express(c)), self._span(c))

    def express_mode(self, c):
        return _Part("mode", ("past", None, None, True), self._span(c))

    # -- mental conditions

    def or_cond(self, c):
        return ast.Or(tuple(self._nodes(c)), self._span(c))

    def and_cond(self, c):
        return ast.And(tuple(self._nodes(c)), self._span(c))

    def not_cond(self, c):
        return ast.Not(self._nodes(c)[0], self._span(c))

    def capable(self, c):
        return ast.Capable(self._nodes(c)[0], self._span(c))

    def compare(self, c):
        left, op, right = self._nodes(c)
        return ast.Compare(_CMP_SPELLINGS.get(op.value, op.value), _numeric(left), _numeric(right),
                           self._span(c))

    def paren_condition(self, c):
        return c[1]

    def belief_since(self, c):
        n = self._nodes(c)
        return replace(n[0], since=_numeric(n[1]), span=self._span(c))

    # -- terms

    def _chain(self, c):
        """Left-associative arithmetic over `operand (op operand)*`."""
        n = self._nodes(c)
        result = _numeric(n[0])
        for op, operand in zip(n[1::2], n[2::2]):
            span = ast.Span(self.path, result.span.line, result.span.col,
                            operand.span.end_line, operand.span.end_col)
            result = ast.BinOp(op.value, result, _numeric(operand), span)
        return result

    sum = _chain
    product = _chain

    def add_op(self, c):
        return _Part("op", c[0].value, self._span(c))

    mul_op = add_op

    def neg(self, c):
        return ast.Neg(_numeric(c[1]), self._span(c))

    def now(self, c):
        return ast.Now(self._token_span(c[0]))

    def number(self, c):
        token = c[0]
        if ":" in token.value:        # a clock time: seconds since midnight
            parts = [int(p) for p in token.value.split(":")]
            seconds = parts[0] * 3600 + parts[1] * 60 + (parts[2] if len(parts) > 2 else 0)
            return ast.Number(float(seconds), "clock", self._token_span(token))
        digits, unit = re.fullmatch(r"([0-9.eE+-]+)[ \t]*([a-z]*)", token.value).groups()
        value = float(digits) * (UNITS[unit] if unit else 1.0)
        return ast.Number(value, unit or None, self._token_span(token))

    def string(self, c):
        return ast.String(_unescape(c[0].value[1:-1]), self._token_span(c[0]))

    def var(self, c):
        return ast.Var(c[0].value[1:], self._token_span(c[0]))

    def true(self, c):
        return ast.Bool(True, self._token_span(c[0]))

    def false(self, c):
        return ast.Bool(False, self._token_span(c[0]))

    def symbol(self, c):
        return ast.Symbol(self._name(c[0]), self._token_span(c[0]))

    def compound(self, c):
        n = self._nodes(c)
        return ast.Compound(self._name(n[0]), tuple(n[1:]), self._span(c))

    def timeout_fact(self, c):
        """`timeout(name)`: the fact a now-type send's timeout is believed under (docs/interpreter.md)."""
        name = next(t for t in c if isinstance(t, Token) and t.type == "NAME")
        return ast.Compound("timeout", (ast.Symbol(self._name(name), self._token_span(name)),), self._span(c))

    def paren_term(self, c):
        return c[1]





def _numeric(term):
    """A term in arithmetic: a bare name there stands for the value of the belief of that name."""
    if isinstance(term, ast.Symbol):
        return ast.BeliefRef(term.name, term.span)
    return term


def _unescape(body: str) -> str:
    out, i = [], 0
    escapes = {"n": "\n", "t": "\t", '"': '"', "\\": "\\"}
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            out.append(escapes.get(body[i + 1], body[i + 1]))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


# ------------------------------------------------------------------------------- the parser


class _Parser:
    """The cached Lark parser and its builder; parses are serialised because the builder has state."""

    def __init__(self) -> None:
        grammar = resources.files("aop.lang").joinpath("grammar.lark").read_text(encoding="utf-8")
        self.builder = AstBuilder()
        options = dict(parser="lalr", lexer="contextual", keep_all_tokens=True, maybe_placeholders=False)
        # The tables come from the user's cache folder when a trusted copy is there (grammar_cache).
        self.lark = grammar_cache.cached_lark(
            grammar, lambda: Lark(grammar, transformer=self.builder, **options),
            {"transformer": self.builder}, options)
        self.lock = threading.Lock()
        self.terminals = {t.name: t for t in self.lark.terminals}
        name = re.compile(self.terminals["NAME"].pattern.value)
        self.builder.keywords = frozenset(
            t.pattern.value for t in self.lark.terminals
            if t.pattern.type == "str" and name.fullmatch(t.pattern.value))

    def parse(self, text: str, path: str, lines: list[str]) -> list:
        with self.lock:
            self.builder.path = path
            self.builder.lines = lines
            return self.lark.parse(text)


@lru_cache(maxsize=1)
def _parser() -> _Parser:
    return _Parser()


def warm_up() -> None:
    """Build the Lark parser now rather than at the first parse (the build is the cold cost)."""
    _parser()


def parse_source(text: str, path: str = "<string>") -> ast.Program:
    """Parse one file's text into a `Program`; raises `DiagnosticError` on any syntax problem."""
    if text.startswith("\ufeff"):
        text = text[1:]
    # Lark counts lines by "\n" only; make the quoted lines agree with it.
    lines = text.split("\n")
    nul = text.find("\x00")
    if nul >= 0:
        span = _offset_span(text, nul, path)
        raise DiagnosticError([diagnostic("error", "NUL byte in source text", span, lines)])
    _check_parentheses(text, path, lines)
    parser = _parser()
    try:
        items = parser.parse(text, path, lines)
    except UnexpectedInput as exc:
        raise DiagnosticError([_syntax_diagnostic(exc, text, path, lines, parser)]) from None
    except RecursionError:
        span = ast.Span(path, 1, 1, 1, 2)
        raise DiagnosticError([diagnostic("error", "program nested too deeply to parse",
                                          span, lines)]) from None
    agents, externs = [], []
    for item in items:
        if isinstance(item, ast.Agent):
            agents.append(item)
        else:
            externs.extend(item.value)
    _check_depth(agents, lines)
    agents = [_bind_agent(a) for a in agents]
    return ast.Program(path, tuple(agents), tuple(externs), tuple(lines))


def parse_file(path: str | Path, limit_bytes: int = DEFAULT_INPUT_LIMIT_BYTES) -> ast.Program:
    """Read and parse one `.aop` file; unreadable files and bad bytes are `DiagnosticError`s too.
    A file larger than `limit_bytes`, a device or a FIFO is refused without being read whole
    (aop.input_files.read_input)."""
    name = str(path)
    try:
        data = read_input(path, limit_bytes)
    except InputFileError as exc:
        raise DiagnosticError([_file_error(name, str(exc))]) from None
    except IsADirectoryError:
        raise DiagnosticError([_file_error(name, "is a directory, not an .aop file")]) from None
    except FileNotFoundError:
        raise DiagnosticError([_file_error(name, "no such file")]) from None
    except OSError as exc:
        raise DiagnosticError([_file_error(name, f"cannot read: {exc.strerror or exc}")]) from None
    return parse_source(decode_source(data, name), name)


def decode_source(data: bytes, path: str) -> str:
    """Bytes → text as UTF-8; invalid bytes are a located error (line:col of the first bad byte)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        line_start = data.rfind(b"\n", 0, exc.start) + 1
        col = len(data[line_start:exc.start].decode("utf-8", errors="replace")) + 1
        line_end = data.find(b"\n", exc.start)
        text = data[line_start: len(data) if line_end < 0 else line_end]
        shown = text.decode("utf-8", errors="replace")
        span = ast.Span(path, line, col, line, col + 1)
        message = (f"invalid UTF-8: byte 0x{data[exc.start]:02x} at byte offset {exc.start} "
                   "(save the file as UTF-8)")
        lines = [""] * (line - 1) + [shown]
        raise DiagnosticError([diagnostic("error", message, span, lines)]) from None


def _file_error(path: str, message: str) -> Diagnostic:
    return Diagnostic("error", message, path)


def _offset_span(text: str, offset: int, path: str) -> ast.Span:
    line = text.count("\n", 0, offset) + 1
    col = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return ast.Span(path, line, col, line, col + 1)


# ---------------------------------------------------------------------------- syntax messages

_WORDS = {"NAME": "a name", "VAR": "a variable (?x)", "NUMBER": "a number", "STRING": "a string",
          "CMP": "a comparison (<, <=, >, >=, ==, !=)", "$END": "the end of the file",
          # the words of a properties: section (regex terminals, so that they are not reserved)
          "PROPERTIES": "'properties'", "NEVER": "'never'", "ALWAYS": "'always'", "RESPOND": "'respond'",
          "TO": "'to'", "WITHIN": "'within'", "SEND": "'send'", "EVERY": "'every'",
          "NO_DEADLOCK": "'no deadlock'", "NO_RUNAWAY": "'no runaway'"}
# Secondary spellings of one keyword are folded into the first, to keep "expected" lists short.
_SPELLINGS = {"or": "OR", "||": "OR", "∨": "OR", "and": "AND", "&&": "AND", "∧": "AND",
              "not": "NOT", "!": "NOT", "¬": "NOT", "∀": "forall", "→": "->", ";": "THEN"}


def _describe(name: str, parser: _Parser) -> str:
    if name in _WORDS:
        return _WORDS[name]
    terminal = parser.terminals.get(name)
    if terminal is None or terminal.pattern.type != "str":
        return name.lower()
    value = terminal.pattern.value
    return f"'{_SPELLINGS.get(value, value)}'"


def _expected(names, parser: _Parser) -> str:
    # kinds of token ("a name", "a number") first, then the keywords and punctuation
    words = sorted({_describe(n, parser) for n in names if not n.startswith("__IGNORE")},
                   key=lambda w: (w.startswith("'"), w))
    if not words:
        return ""
    if len(words) > 8:
        words = words[:8] + ["…"]
    return "; expected " + (words[0] if len(words) == 1 else "one of " + ", ".join(words))


def _syntax_diagnostic(exc: UnexpectedInput, text: str, path: str, lines: list[str],
                       parser: _Parser):
    if isinstance(exc, UnexpectedToken) and exc.token.type != "$END":
        token = exc.token
        span = ast.Span(path, token.line, token.column, token.end_line or token.line,
                        token.end_column or token.column + 1)
        shown = token.value if len(token.value) <= 40 else token.value[:40] + "…"
        message = f"unexpected {_describe(token.type, parser).split(' (')[0]} '{shown}'" \
            if token.type in _WORDS else f"unexpected '{shown}'"
        message += _expected(exc.expected, parser)
    elif isinstance(exc, (UnexpectedToken, UnexpectedEOF)):
        offset = len(text.rstrip())
        span = _offset_span(text, max(offset - 1, 0), path) if text.strip() else \
            ast.Span(path, 1, 1, 1, 2)
        if not text.strip():
            message = "empty program: expected 'agent' or 'extern'"
        else:
            message = "unexpected end of file" + _expected(exc.expected, parser)
    else:
        assert isinstance(exc, UnexpectedCharacters)
        span = _offset_span(text, exc.pos_in_stream, path)
        char = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        shown = repr(char) if char.isprintable() else f"U+{ord(char):04X}" if char else "end"
        message = f"unexpected character {shown}" + _expected(exc.allowed or (), parser)
    return diagnostic("error", message, span, lines)


# ------------------------------------------------------------------------ depth and scopes

def _children(node) -> list:
    out = []
    for f in fields(node):
        if f.name in ("span", "name_span", "lines"):
            continue
        value = getattr(node, f.name)
        if isinstance(value, tuple):
            out.extend(v for v in value if is_dataclass(v))
        elif is_dataclass(value):
            out.append(value)
    return out


def _check_depth(agents: list[ast.Agent], lines: list[str]) -> None:
    """Reject trees deeper than MAX_DEPTH, without recursion (the later passes do recurse), and
    number literals too large for a float (`1e999` would be infinity)."""
    stack = [(a, 0) for a in agents]
    huge = []
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise DiagnosticError([diagnostic(
                "error", f"nesting too deep (more than {MAX_DEPTH} levels): split this expression",
                node.span, lines)])
        if isinstance(node, ast.Number) and not math.isfinite(node.value):
            huge.append(diagnostic("error", "number too large (it would be infinite)", node.span, lines))
        stack.extend((child, depth + 1) for child in _children(node))
    if huge:
        raise DiagnosticError(sorted(huge, key=lambda d: (d.span.line, d.span.col)))


_SKIPPED_OR_PAREN = re.compile(r'"(?:[^"\\\n]|\\.)*"|#[^\n]*|--[^\n]*|[()]')


def _check_parentheses(text: str, path: str, lines: list[str]) -> None:
    """Reject more than MAX_DEPTH nested parentheses before parsing, at the first one too deep."""
    depth = 0
    for match in _SKIPPED_OR_PAREN.finditer(text):
        token = match.group()
        if token == "(":
            depth += 1
            if depth > MAX_DEPTH:
                span = _offset_span(text, match.start(), path)
                raise DiagnosticError([diagnostic(
                    "error", f"nesting too deep (more than {MAX_DEPTH} parentheses)", span, lines)])
        elif token == ")":
            depth = max(depth - 1, 0)


def _bind_agent(agent: ast.Agent) -> ast.Agent:
    """Turn bare names bound by `forall` and by macro parameters into `Var`s in their scope."""
    capabilities = tuple(
        replace(rule, condition=bind_names(rule.condition, frozenset(rule.variables)),
                action=bind_names(rule.action, frozenset(rule.variables)))
        if rule.variables else rule
        for rule in agent.capabilities)
    macros = tuple(
        replace(m, body=bind_names(m.body, frozenset(p.name for p in m.params)))
        if m.params else m
        for m in agent.macros)
    derived = tuple(
        replace(rule, condition=bind_names(rule.condition, frozenset(rule.variables)),
                belief=bind_names(rule.belief, frozenset(rule.variables)))
        if rule.variables else rule
        for rule in agent.derived)
    return replace(agent, capabilities=capabilities, macros=macros, derived=derived)
