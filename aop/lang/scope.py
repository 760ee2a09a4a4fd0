"""Name binding: inside a `forall` rule or a macro with parameters, bare bound names become `Var`s.

`forall maneuver: B(maneuver, safe) -> CAN(maneuver)` and `macro go.to(x, z): DO set.target(x, z)`
name their variables without `?`; after binding, the AST says `Var` wherever a bound name is used,
so the interpreter never has to know about scopes.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass, replace
from typing import TypeVar

from . import ast

N = TypeVar("N")


def bind_names(node: N, names: frozenset[str]) -> N:
    """`node` with every bare use of a name in `names` replaced by a `Var` of that name.

    A bare use is a `Symbol`, a `BeliefRef` (a name in arithmetic) or a `Call` without arguments.
    `None` and nodes without such names come back unchanged.
    """
    if node is None or not names:
        return node
    if isinstance(node, (ast.Symbol, ast.BeliefRef)) and node.name in names:
        return ast.Var(node.name, node.span)  # type: ignore[return-value]
    if isinstance(node, ast.Call) and not node.args and node.name in names:
        return ast.Var(node.name, node.span)  # type: ignore[return-value]
    if not is_dataclass(node):
        return node
    changes = {}
    for f in fields(node):
        if f.name in ("span", "name_span"):
            continue
        value = getattr(node, f.name)
        if isinstance(value, tuple):
            new = tuple(bind_names(v, names) for v in value)
            if any(a is not b for a, b in zip(new, value)):
                changes[f.name] = new
        elif is_dataclass(value):
            new = bind_names(value, names)
            if new is not value:
                changes[f.name] = new
    return replace(node, **changes) if changes else node
