"""Primitive actions bound to Python: the decorator registry and the context an action receives.

An agent's module (`agents/pilot.py` beside `agents/pilot.aop`) holds one registry::

    from aop.runtime.bindings import Actions
    actions = Actions("pilot")

    @actions.primitive("set.pitch")                # action set.pitch(theta) in pilot.aop
    def set_pitch(ctx, theta):
        ctx.env.elevator(theta)                    # the environment object given to the system
        ctx.believe("pitch.command", theta)

    @actions.primitive("search.window", instructions=0)   # charges its own CPU time
    def search_window(ctx):
        yield ctx.compute(flops=2e5)               # a generator may yield kernel commands
        ctx.believe("highest.obstacle", 3.0)

The parameters after `ctx` must be the declared parameters, in order, by name (a `.` or `&` in a
declared name is written `_` in Python). `check_bindings` turns every mismatch into a located
diagnostic at the `.aop` line.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Sequence

from aop.lang import ast
from aop.lang.diagnostics import Diagnostic, DiagnosticError, diagnostic

from .channels import compute
from .errors import RuntimeModelError


@dataclass(frozen=True)
class Binding:
    """One primitive action's Python body. `instructions` is its CPU charge per call (None: the
    interpreter's default per-primitive cost; 0: the body charges its own with `ctx.compute`)."""

    name: str
    fn: Callable
    instructions: float | None
    is_generator: bool

    @property
    def params(self) -> list[str]:
        """The Python parameter names after `ctx`."""
        return list(inspect.signature(self.fn).parameters)[1:]

    @property
    def where(self) -> str:
        """`file:line` of the Python function (for messages)."""
        code = getattr(self.fn, "__code__", None)
        if code is None:
            return getattr(self.fn, "__qualname__", repr(self.fn))
        return f"{Path(code.co_filename).name}:{code.co_firstlineno}"


class Actions:
    """The registry of one agent's primitive actions (`Actions("pilot")`)."""

    def __init__(self, agent: str):
        self.agent = agent
        self.bindings: dict[str, Binding] = {}

    def primitive(self, name: str, *, instructions: float | None = None) -> Callable[[Callable], Callable]:
        """Decorator: bind the declared action `name` to the function (returned unchanged)."""
        def register(fn: Callable) -> Callable:
            if name in self.bindings:
                raise ValueError(f"action {name!r} of agent {self.agent!r} is bound twice "
                                 f"({self.bindings[name].where} and {Binding(name, fn, None, False).where})")
            self.bindings[name] = Binding(name, fn, instructions, inspect.isgeneratorfunction(fn))
            return fn
        return register

    def __contains__(self, name: str) -> bool:
        return name in self.bindings

    def __repr__(self) -> str:
        return f"Actions({self.agent!r}: {', '.join(sorted(self.bindings)) or 'no bindings'})"


def registry_of(source: Actions | ModuleType | None, agent: str) -> Actions:
    """The registry for `agent`: an Actions object, a module holding one (any module attribute that
    is an Actions for `agent`, or its only Actions), or None for an agent without primitives."""
    if source is None:
        return Actions(agent)
    if isinstance(source, Actions):
        return source
    found = [v for v in vars(source).values() if isinstance(v, Actions)]
    for registry in found:
        if registry.agent == agent:
            return registry
    if len(found) == 1:
        return found[0]
    raise ValueError(f"module {source.__name__} holds no Actions registry for agent {agent!r} "
                     f"(write `actions = Actions({agent!r})` in it)")


def python_name(name: str) -> str:
    """A declared parameter name as a Python identifier (`.`, `&` and spaces → `_`)."""
    return re.sub(r"[.&\s]+", "_", name)


def check_bindings(agent: ast.Agent, registry: Actions, lines: Sequence[str] | None) -> dict[str, Binding]:
    """The bindings of `agent`'s declared actions; DiagnosticError listing every problem:
    a declared action without binding, a binding for an undeclared action, a signature mismatch."""
    lines = list(lines or _read_lines(agent.span.file))
    problems: list[Diagnostic] = []
    declared = {decl.name: decl for decl in agent.actions}
    for decl in agent.actions:
        binding = registry.bindings.get(decl.name)
        if binding is None:
            problems.append(diagnostic(
                "error", f"action '{decl.name}' of agent '{agent.name}' has no Python binding "
                         f"(add @actions.primitive(\"{decl.name}\") in the Actions('{registry.agent}') "
                         f"module)", decl.name_span, lines))
            continue
        problem = _signature_problem(decl, binding)
        if problem:
            problems.append(diagnostic("error", problem, decl.span, lines))
    for name, binding in registry.bindings.items():
        if name not in declared:
            problems.append(diagnostic(
                "error", f"Python binding '{name}' ({binding.where}) matches no action declared in "
                         f"agent '{agent.name}' (declare `action {name}(...)` or remove the binding)",
                agent.name_span, lines))
    if problems:
        raise DiagnosticError(problems)
    return {name: registry.bindings[name] for name in declared}


def _signature_problem(decl: ast.ActionDecl, binding: Binding) -> str | None:
    try:
        params = list(inspect.signature(binding.fn).parameters.values())
    except (TypeError, ValueError):
        return f"cannot read the signature of the binding of '{decl.name}' ({binding.where})"
    if not params:
        return (f"binding of '{decl.name}' ({binding.where}) must take the action context as its "
                f"first parameter: def {python_name(decl.name)}(ctx, ...)")
    rest = params[1:]
    if any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD, p.KEYWORD_ONLY) for p in rest):
        return (f"binding of '{decl.name}' ({binding.where}) must take plain positional parameters "
                f"matching the declaration, not *args, **kwargs or keyword-only ones")
    expected = [python_name(p.name) for p in decl.params]
    got = [p.name for p in rest]
    if got != expected:
        want = ", ".join(["ctx", *expected])
        return (f"binding of '{decl.name}' ({binding.where}) takes ({', '.join(['ctx', *got])}) "
                f"but the declaration has {len(expected)} parameter(s): expected def "
                f"{python_name(decl.name)}({want})")
    return None


def _read_lines(path: str) -> list[str]:
    try:
        return Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []


class ActionContext:
    """What a primitive action sees (`ctx`): its agent's beliefs (read and write, with a source),
    the environment object the system was given for this agent (`ctx.env`), the virtual time
    (`ctx.now`), the agent's seeded random generator (`ctx.rng`) and the trace (`ctx.emit`)."""

    __slots__ = ("agent", "env", "_interp", "_kernel")

    def __init__(self, agent: str, env: Any, interpreter: Any, kernel: Any):
        self.agent = agent
        self.env = env
        self._interp = interpreter
        self._kernel = kernel

    @property
    def now(self) -> float:
        """The kernel's virtual time, in seconds."""
        return self._kernel.now

    @property
    def mind(self) -> Any:
        """The agent's MentalState (read-only use is intended; write with `believe`)."""
        return self._interp.mind

    @property
    def rng(self) -> Any:
        """The agent's numpy Generator, derived from the system seed."""
        return self._interp.rng

    def belief(self, fact: Any, default: Any = None) -> Any:
        """The value the agent believes for `fact`, or `default` (a derived fact brought up to date first)."""
        interp = self._interp
        if interp.compiled.derived_keys and (fact[0] if type(fact) is tuple else fact) in interp.compiled.derived_keys:
            interp.derive()
        return self._interp.mind.beliefs.value(fact, default)

    def believes(self, fact: Any, value: Any = ...) -> bool:
        """Whether the agent believes `fact` (with `value`, when given)."""
        interp = self._interp
        if interp.compiled.derived_keys and (fact[0] if type(fact) is tuple else fact) in interp.compiled.derived_keys:
            interp.derive()
        return self._interp.mind.believes(fact, value)

    def believe(self, fact: Any, value: Any = True, *, at: Any = None, source: str = "self") -> None:
        """Believe `fact` has `value` now (newest wins); `at` is the belief's own time index.

        A derived belief (one the agent's belief rules give) cannot be set from Python."""
        if (fact[0] if type(fact) is tuple else fact) in self._interp.compiled.derived_keys:
            raise RuntimeModelError(f"agent {self.agent}: {fact!r} is a derived belief (its belief "
                                    "rules give it); a primitive action cannot set it")
        self._interp.believe(fact, value, source, at)

    def forget(self, fact: Any) -> None:
        """Stop believing anything about `fact` (not a derived one: its belief rules decide)."""
        if (fact[0] if type(fact) is tuple else fact) in self._interp.compiled.derived_keys:
            raise RuntimeModelError(f"agent {self.agent}: {fact!r} is a derived belief (its belief "
                                    "rules give it); a primitive action cannot forget it")
        self._interp.forget(fact)

    def emit(self, kind: str, **fields: Any) -> None:
        """Record a trace event (nothing when the system has no trace)."""
        trace = self._kernel.trace
        if trace is not None:
            trace.emit(kind, agent=self.agent, **fields)

    @staticmethod
    def compute(seconds: float = 0.0, instructions: float = 0.0, flops: float = 0.0) -> Any:
        """The kernel command charging CPU time: `yield ctx.compute(flops=...)` in a generator action."""
        return compute(seconds=seconds, instructions=instructions, flops=flops)
