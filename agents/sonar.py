"""The sonar operator's primitive action (agents/sonar.aop): turn the latest ping into `data`.

The echo-sounder driver on the plant's transputer INFORMs the operator of every ping (the belief
`ping`, a `SonarData` of the scenario wiring: ranges, echo flags, beam angles and the navigation
estimate). `read.echo.sounders` believes the newest one as `data`, which the commitment
`ping&inform` then INFORMs to the pilot and the mapper.
"""

from __future__ import annotations

from aop.runtime.bindings import Actions

actions = Actions("sonar")


@actions.primitive("read.echo.sounders", instructions=400)
def read_echo_sounders(ctx) -> bool:
    """Believe `data` = the newest ping (nothing to do before the first one arrives)."""
    ping = ctx.belief("ping")
    if ping is None:
        return False
    if ctx.belief("data") is not ping:
        ctx.believe("data", ping)
    return True
