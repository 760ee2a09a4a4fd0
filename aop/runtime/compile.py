"""AST terms and conditions compiled once, at load time, into closures the cycle calls.

- `term(node)` → `fn(env, beliefs) -> value` evaluates a term (raises `Unbound` on a free variable;
  a `BeliefRef` reads the belief's value and raises `Unbound` when it is not believed; `now` reads
  the clock the interpreter gives the beliefs);
- `pattern(node)` → `fn(value, env) -> env | None` matches a value against a term (unification of a
  pattern with a ground value: variables already bound must agree, free ones bind; `env` is never
  mutated — a binding returns a new dict);
- `condition(node)` → `fn(env, mind) -> iterator of envs`, one per way the condition holds
  (AND joins left to right, OR tries in order, NOT is negation as failure, comparisons fail when a
  side is not a number or not known).

Action ASTs are turned into terms (`action_term`) so that action values (commitments, REQUEST
contents, capability patterns) use the same evaluation and matching.
"""

from __future__ import annotations

import operator
from typing import Any, Callable, Iterator

from aop.lang import ast

Env = dict
TermFn = Callable[[Env, Any], Any]
PatternFn = Callable[[Any, Env], "Env | None"]
ConditionFn = Callable[[Env, Any], Iterator[Env]]


class Unbound(Exception):
    """A term could not be evaluated: a free variable, or a belief that is not held."""


_ARITH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}
_COMPARE = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
            "==": operator.eq, "!=": operator.ne}


def same(a: Any, b: Any) -> bool:
    """Value equality that keeps booleans apart from numbers (`true` is not `1`)."""
    return a == b and (type(a) is bool) == (type(b) is bool)


def action_term(action: Any) -> ast.Term:
    """An action AST as a term: `f(a)` → Compound f(a), `f` → Symbol f, combinators → tagged compounds."""
    if isinstance(action, ast.Call):
        return ast.Compound(action.name, action.args, action.span) if action.args else \
            ast.Symbol(action.name, action.span)
    if isinstance(action, ast.Var):
        return action
    if isinstance(action, ast.Send):
        content = action.content if action.kind == "INFORM" else action_term(action.content)
        # INFORM without a value: INFORM(to, fact), whose value is the sender's belief when sent
        args = (action.to, content) if action.value is None else (action.to, content, action.value)
        return ast.Compound(action.kind, args, action.span)
    if isinstance(action, ast.Refrain):
        return ast.Compound("REFRAIN", (action_term(action.action),), action.span)
    if isinstance(action, ast.Believe):
        # BELIEVE(fact, value[, at]): the value is true when not written
        value = action.value if action.value is not None else ast.Bool(True, action.span)
        args = (action.fact, value) if action.time is None else (action.fact, value, action.time)
        return ast.Compound("BELIEVE", args, action.span)
    if isinstance(action, ast.Forget):
        return ast.Compound("FORGET", (action.fact,), action.span)
    if isinstance(action, ast.If):
        raise TypeError("IF is a step of a macro, not an action value")
    tag = {ast.Choice: "OR", ast.Else: "ELSE", ast.Seq: "THEN"}[type(action)]
    items = action.steps if isinstance(action, ast.Seq) else action.alternatives
    return ast.Compound(tag, tuple(action_term(a) for a in items), action.span)


def variables(node: Any) -> set[str]:
    """Names of the variables in a term (or action) node."""
    if isinstance(node, ast.Var):
        return {node.name}
    out: set[str] = set()
    for child in _children(node):
        out |= variables(child)
    return out


def _children(node: Any) -> list:
    if isinstance(node, ast.Compound):
        return list(node.args)
    if isinstance(node, ast.BinOp):
        return [node.left, node.right]
    if isinstance(node, ast.Neg):
        return [node.operand]
    return []


def constant(node: Any) -> Any:
    """The value of a ground term without belief references (raises Unbound otherwise)."""
    return term(node)({}, None)


# ------------------------------------------------------------------------------------------ terms


def term(node: Any) -> TermFn:
    """Compile a term into `fn(env, beliefs) -> value`."""
    if isinstance(node, (ast.Number, ast.String, ast.Bool)):
        value = node.value
        return lambda env, beliefs: value
    if isinstance(node, ast.Symbol):
        name = node.name
        return lambda env, beliefs: name
    if isinstance(node, ast.Var):
        name = node.name

        def var(env: Env, beliefs: Any) -> Any:
            try:
                return env[name]
            except KeyError:
                raise Unbound(f"?{name}") from None
        return var
    if isinstance(node, ast.Now):
        def now(env: Env, beliefs: Any) -> Any:
            clock = beliefs.clock if beliefs is not None else None
            if clock is None:
                raise Unbound("now")
            return clock()
        return now
    if isinstance(node, ast.BeliefRef):
        name = node.name

        def belief_ref(env: Env, beliefs: Any) -> Any:
            record = beliefs.records.get(name) if beliefs is not None else None
            if record is None:
                raise Unbound(name)
            return record.value
        return belief_ref
    if isinstance(node, ast.Compound):
        functor = node.functor
        args = tuple(term(a) for a in node.args)
        return lambda env, beliefs: (functor, *[a(env, beliefs) for a in args])
    if isinstance(node, ast.BinOp):
        op, left, right = _ARITH[node.op], term(node.left), term(node.right)

        def arith(env: Env, beliefs: Any) -> Any:
            a, b = left(env, beliefs), right(env, beliefs)
            if not _is_number(a) or not _is_number(b):
                raise Unbound(f"{a!r} {node.op} {b!r} is not arithmetic on numbers")
            try:
                return op(a, b)
            except ZeroDivisionError:
                raise Unbound("division by zero") from None
        return arith
    if isinstance(node, ast.Neg):
        operand = term(node.operand)

        def neg(env: Env, beliefs: Any) -> Any:
            a = operand(env, beliefs)
            if not _is_number(a):
                raise Unbound(f"-{a!r} is not a number")
            return -a
        return neg
    return term(action_term(node))


def _is_number(x: Any) -> bool:
    t = type(x)
    return t is float or t is int or (t is not bool and isinstance(x, (int, float)))


is_number = _is_number
"""Whether a value is a number (a bool is not)."""


# --------------------------------------------------------------------------------------- patterns


def pattern(node: Any) -> PatternFn:
    """Compile a term into a matcher `fn(value, env) -> env | None`."""
    if not isinstance(node, (ast.Number, ast.String, ast.Bool, ast.Symbol, ast.Var, ast.Compound,
                             ast.BeliefRef, ast.Now, ast.BinOp, ast.Neg)):
        node = action_term(node)
    if isinstance(node, ast.Var):
        name = node.name

        def var(value: Any, env: Env) -> Env | None:
            if name in env:
                return env if same(env[name], value) else None
            bound = dict(env)
            bound[name] = value
            return bound
        return var
    if isinstance(node, ast.Compound):
        functor, n = node.functor, len(node.args) + 1
        args = tuple(pattern(a) for a in node.args)

        def compound(value: Any, env: Env) -> Env | None:
            if type(value) is not tuple or len(value) != n or value[0] != functor:
                return None
            for arg, v in zip(args, value[1:]):
                env = arg(v, env)
                if env is None:
                    return None
            return env
        return compound
    if isinstance(node, (ast.Number, ast.String, ast.Bool, ast.Symbol)):
        const = constant(node)
        return lambda value, env: env if same(value, const) else None
    # arithmetic or a belief reference: evaluate, then compare (beliefs not reachable here)
    evaluate = term(node)

    def computed(value: Any, env: Env) -> Env | None:
        try:
            return env if same(value, evaluate(env, None)) else None
        except Unbound:
            return None
    return computed


# ------------------------------------------------------------------------------------- conditions


def condition(node: Any) -> ConditionFn:
    """Compile a mental condition into `fn(env, mind) -> iterator of envs`."""
    if isinstance(node, ast.Bool):
        if node.value:
            return lambda env, mind: iter((env,))
        return lambda env, mind: iter(())
    if isinstance(node, ast.Belief):
        return _belief_condition(node)
    if isinstance(node, ast.Compare):
        return _compare_condition(node)
    if isinstance(node, ast.And):
        items = [condition(i) for i in node.items]

        def conj(env: Env, mind: Any) -> Iterator[Env]:
            return _join(items, 0, env, mind)
        return conj
    if isinstance(node, ast.Or):
        items = [condition(i) for i in node.items]

        def disj(env: Env, mind: Any) -> Iterator[Env]:
            for item in items:
                yield from item(env, mind)
        return disj
    if isinstance(node, ast.Not):
        inner = condition(node.item)

        def negation(env: Env, mind: Any) -> Iterator[Env]:
            for _ in inner(env, mind):
                return
            yield env
        return negation
    if isinstance(node, ast.Commitment):
        return _committed_condition(node)
    if isinstance(node, ast.Capable):
        action = term(action_term(node.action))

        def capable(env: Env, mind: Any) -> Iterator[Env]:
            try:
                value = action(env, mind.beliefs)
            except Unbound:
                return
            if mind.capable(value):
                yield env
        return capable
    raise TypeError(f"not a condition: {node!r}")


def _join(items: list, k: int, env: Env, mind: Any) -> Iterator[Env]:
    if k == len(items):
        yield env
        return
    for solution in items[k](env, mind):
        yield from _join(items, k + 1, solution, mind)


def _belief_condition(node: ast.Belief) -> ConditionFn:
    fact_vars = variables(node.fact)
    fact_term, fact_pattern = term(node.fact), pattern(node.fact)
    if node.value is None:
        def value_ok(value: Any, env: Env) -> Env | None:
            return env if value is not False and value is not None else None
    else:
        value_ok = pattern(node.value)
    time_pattern = pattern(node.time) if node.time is not None else None
    since_pattern = pattern(node.since) if node.since is not None else None

    def check(record: Any, env: Env) -> Env | None:
        env = value_ok(record.value, env)
        if env is not None and time_pattern is not None:
            # B(t, fact, v) is about a time: a belief about no particular time does not match it
            env = None if record.at is None else time_pattern(record.at, env)
        if env is not None and since_pattern is not None:
            env = since_pattern(record.time, env)
        return env

    def belief(env: Env, mind: Any) -> Iterator[Env]:
        beliefs = mind.beliefs
        if not fact_vars or fact_vars.issubset(env):
            try:
                key = fact_term(env, beliefs)
            except Unbound:
                return
            record = beliefs.records.get(key)
            if record is not None:
                solution = check(record, env)
                if solution is not None:
                    yield solution
                    return
            if time_pattern is not None:   # an earlier time: look in the history
                for old in reversed(beliefs.histories.get(key, ())):
                    solution = check(old, env)
                    if solution is not None:
                        yield solution
            return
        for record in list(beliefs.records.values()):
            bound = fact_pattern(record.fact, env)
            if bound is not None:
                solution = check(record, bound)
                if solution is not None:
                    yield solution
    return belief


def _compare_condition(node: ast.Compare) -> ConditionFn:
    op, left, right = _COMPARE[node.op], term(node.left), term(node.right)
    ordering = node.op not in ("==", "!=")

    equal = node.op == "=="

    def compare(env: Env, mind: Any) -> Iterator[Env]:
        # a test binds nothing: the answer is a tuple of at most one env (no generator to drive)
        beliefs = mind.beliefs
        try:
            a, b = left(env, beliefs), right(env, beliefs)
        except Unbound:
            return ()
        if ordering:
            ta, tb = a.__class__, b.__class__      # the plain int / float case without a call
            if not ((ta is float or ta is int) and (tb is float or tb is int)) and not (
                    _is_number(a) and _is_number(b)):
                return ()
            return (env,) if op(a, b) else ()
        return (env,) if same(a, b) == equal else ()
    return compare


def _committed_condition(node: ast.Commitment) -> ConditionFn:
    agent, action = pattern(node.agent), pattern(action_term(node.action))

    def committed(env: Env, mind: Any) -> Iterator[Env]:
        for c in list(mind.commitments.held):
            if c.kind != "do":
                continue
            bound = agent(c.to, env)
            if bound is not None:
                bound = action(c.action, bound)
                if bound is not None:
                    yield bound
    return committed


def holds(cond: ConditionFn | None, env: Env, mind: Any) -> Env | None:
    """The first solution of `cond` (None: no condition — `env` itself), or None when it fails."""
    if cond is None:
        return env
    for solution in cond(env, mind):
        return solution
    return None
