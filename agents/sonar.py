"""The sonar operator's primitive action (agents/sonar.aop): turn the latest ping into `data`.

The echo-sounder driver on the plant's transputer INFORMs the operator of every ping (the belief
`ping`, a `SonarData` of the scenario wiring: ranges, echo flags, beam angles and the navigation
estimate). `read.echo.sounders` believes the newest one as `data`, which the commitment
`ping&inform` then INFORMs to the pilot and the mapper.
"""

from __future__ import annotations

from typing import Any

from aop.runtime.bindings import Actions

actions = Actions("sonar")


def believed_data(ctx) -> Any | None:
    """The sonar `data` an agent believes (the newest ping INFORMed to it), or None before the first
    ping. Before its first ping the operator's `INFORM(pilot, data)` carries the bare fact (an
    INFORM of a fact not believed sends the value true), so a reader of `data` must not take every
    believed value for a ping: a lost or late first ping (`drop:plant->sonar:P`,
    `delay:plant->sonar:S`) would otherwise hand it `True`."""
    data = ctx.belief("data")
    return data if hasattr(data, "ranges") else None


@actions.primitive("read.echo.sounders", instructions=400)
def read_echo_sounders(ctx) -> bool:
    """Believe `data` = the newest ping (nothing to do before the first one arrives)."""
    ping = ctx.belief("ping")
    if ping is None:
        return False
    if ctx.belief("data") is not ping:
        ctx.believe("data", ping)
    return True
