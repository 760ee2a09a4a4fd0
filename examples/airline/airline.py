"""Primitive actions of the airline agent (airline.aop)."""

from aop.runtime.bindings import Actions

actions = Actions("airline")


@actions.primitive("print.boarding.pass")
def print_boarding_pass(ctx, c, f):
    """The gate printer: the world (the environment, a list) sees each pass as (time, passenger, flight)."""
    if ctx.env is not None:
        ctx.env.append((ctx.now, c, f))
