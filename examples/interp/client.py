"""Primitive actions of the client agent (client.aop)."""

from aop.runtime.bindings import Actions

actions = Actions("client")


@actions.primitive("mark.ordered")
def mark_ordered(ctx):
    ctx.believe("ordered", True)


@actions.primitive("mark.cancelled")
def mark_cancelled(ctx):
    ctx.believe("cancelled", True)
