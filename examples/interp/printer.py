"""Primitive actions of the printer agent (printer.aop)."""

from aop.runtime.bindings import Actions
from aop.runtime.channels import delay

actions = Actions("printer")

PAGE_TIME_S = 0.25
"""How long the mechanism takes to print one page (waiting, not CPU time)."""


@actions.primitive("print.page")
def print_page(ctx):
    yield delay(PAGE_TIME_S)
    ctx.believe("paper", ctx.belief("paper") - 1)
    ctx.believe("printed", ctx.belief("printed") + 1)
    if ctx.env is not None:
        ctx.env.append(ctx.now)          # the world sees each page come out
