"""Choice points as decisions: the controller the kernel and the interpreter consult, and schedule files.

The kernel has one nondeterministic choice point, the process to resume when several are ready at
the same instant (where its "random" policy draws); the interpreter has one, the capable alternative
a `DO a OR b` takes (where its "random" choice policy draws). A `Controller` answers both: it
replays a given prefix of picks and then takes the first option (the FIFO order, the "first" policy),
recording every decision with its options. `Kernel(schedule=controller)` and
`System(choice=controller)` plug it in; both ask it through an object with the `integers(n)` method
of a numpy Generator, so the hot paths are unchanged.

A schedule file is JSON: {"format": "aop-schedule/1", "system": NAME, "decisions": [{"kind",
"n", "pick", "t", "who", "options"}, ...]}. Replaying it gives the same run, byte for byte in the trace.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

SCHEDULE_FORMAT = "aop-schedule/1"

READY = "ready"     # which of the processes ready at the same instant runs next (kernel)
OR = "or"           # which capable alternative of an OR runs (interpreter)
DROP = "drop"       # whether a message under a `drop` fault is kept or lost (aop.scenario.faults)
DROP_OPTIONS = ("keep", "lose")
KINDS = (READY, OR, DROP)


class ScheduleError(ValueError):
    """A schedule file that cannot be read, or a run that does not follow it; the message is an
    `error:` line's text."""


@dataclass(frozen=True)
class Decision:
    """One choice: its `kind` (READY or OR), the number of options `n`, the option taken `pick`,
    the virtual time `t`, who chose (`who`: the agent of an OR, "kernel" for READY), the options'
    names, and `explore`: the options the explorer must try here (all of them without reduction)."""

    kind: str
    n: int
    pick: int
    t: float
    who: str
    options: tuple[str, ...]
    explore: tuple[int, ...] = ()

    def to_json(self) -> dict:
        return {"kind": self.kind, "n": self.n, "pick": self.pick, "t": self.t, "who": self.who,
                "options": list(self.options)}


Reducer = Callable[[Any, list], tuple[int, ...]]
"""(kernel, ready processes) -> the indices of the options worth exploring at a READY decision
(a persistent set holding option 0); aop.verify.reduction.persistent_set is the one used."""


class Controller:
    """Replays `prefix` (picks, or Decisions checked for kind and option count), then picks 0.

    `decisions` is every decision of the run, in order. `reducer` (optional) fills each new READY
    decision's `explore`; without it every option is to be explored. `on_decision(decision)` is
    called after each one (the explorer counts them)."""

    def __init__(self, prefix: Sequence[int | Decision] = (), *, reducer: Reducer | None = None,
                 on_decision: Callable[[Decision], None] | None = None):
        self.prefix = list(prefix)
        self.decisions: list[Decision] = []
        self.kernel: Any = None
        self.reducer = reducer
        self.on_decision = on_decision

    # ----- the hooks -------------------------------------------------------------------------
    def bind_kernel(self, kernel: Any) -> "_Port":
        """Called by Kernel(schedule=controller): the object its scheduling loop draws from."""
        self.kernel = kernel
        return _Port(self._ready_pick)

    def bind_or(self, agent: str) -> "_Port":
        """Called by each agent's Interpreter(choice=controller): the object an OR draws from."""
        return _Port(lambda n: self._or_pick(agent, n))

    def drop(self, pair: str, lose: bool) -> bool:
        """Called by a `drop` fault (aop.scenario.faults) for each message of `pair` ("A->B"):
        whether it is lost. `lose` is the fault's own seeded draw, the pick beyond the prefix, so
        that a controller with an empty prefix runs exactly the uncontrolled run."""
        return self._decide(DROP, 2, pair, DROP_OPTIONS, None, default=int(lose)) == 1

    # ----- decisions -------------------------------------------------------------------------
    def _ready_pick(self, n: int) -> int:
        procs = [p for p, _ in self.kernel._ready]
        options = tuple(p.name for p in procs)
        explore = None
        if len(self.decisions) >= len(self.prefix):
            explore = self.reducer(self.kernel, procs) if self.reducer is not None else None
        return self._decide(READY, n, "kernel", options, explore)

    def _or_pick(self, agent: str, n: int) -> int:
        return self._decide(OR, n, agent, tuple(str(i) for i in range(n)), None)

    def _decide(self, kind: str, n: int, who: str, options: tuple[str, ...],
                explore: tuple[int, ...] | None, default: int = 0) -> int:
        i = len(self.decisions)
        now = self.kernel.now if self.kernel is not None else 0.0
        pick = default
        if i < len(self.prefix):
            want = self.prefix[i]
            if isinstance(want, Decision):
                if want.kind != kind or want.n != n or (kind == READY and want.options != options) \
                        or (kind == DROP and want.who != who):
                    raise ScheduleError(
                        f"the run left the schedule at decision {i + 1} (t={now:g} s): the schedule "
                        f"has a {_what(want.kind, want.who)} among {want.n} ({', '.join(want.options)}), "
                        f"the run a {_what(kind, who)} among {n} ({', '.join(options)}); was it made "
                        "for another system or version?")
                want = want.pick
            if not 0 <= want < n:
                raise ScheduleError(f"decision {i + 1} (t={now:g} s) picks option {want} of {n}")
            pick = want
        decision = Decision(kind, n, pick, now, who, options,
                            tuple(range(n)) if explore is None else explore)
        self.decisions.append(decision)
        if self.on_decision is not None:
            self.on_decision(decision)
        return pick

    @property
    def followed(self) -> bool:
        """Whether the run made at least as many decisions as the prefix held."""
        return len(self.decisions) >= len(self.prefix)


def _what(kind: str, who: str) -> str:
    return f"{kind} choice of {who}" if kind == DROP else f"{kind} choice"


class _Port:
    """What the kernel or an interpreter holds: the `integers(n)` of a numpy Generator."""

    __slots__ = ("integers",)

    def __init__(self, pick: Callable[[int], int]):
        self.integers = pick


# ----- schedule files ----------------------------------------------------------------------------

def schedule_json(decisions: Sequence[Decision], system: str) -> dict:
    return {"format": SCHEDULE_FORMAT, "system": system, "decisions": [d.to_json() for d in decisions]}


def write_schedule(path: str | Path, decisions: Sequence[Decision], system: str) -> None:
    """Write a schedule file atomically (nothing is left behind on failure)."""
    from aop.outputs import AtomicFile

    out = AtomicFile(path)
    try:
        out.file.write((json.dumps(schedule_json(decisions, system), indent=1) + "\n").encode("utf-8"))
        out.commit()
    finally:
        out.discard()


def read_schedule(path: str | Path) -> list[Decision]:
    """The decisions of a schedule file; ScheduleError (naming the file) when it is not one."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScheduleError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScheduleError(f"{path}: cannot read: {error}") from None
    except json.JSONDecodeError as error:
        raise ScheduleError(f"{path}:{error.lineno}:{error.colno}: not JSON: {error.msg}") from None
    if not isinstance(data, dict) or data.get("format") != SCHEDULE_FORMAT:
        raise ScheduleError(f"{path}: not a schedule file (expected \"format\": \"{SCHEDULE_FORMAT}\")")
    items = data.get("decisions")
    if not isinstance(items, list):
        raise ScheduleError(f"{path}: \"decisions\" must be a list")
    out = []
    for i, item in enumerate(items):
        try:
            kind, n, pick = item["kind"], item["n"], item["pick"]
            options = tuple(str(o) for o in item.get("options", ()))
            ok = kind in KINDS and type(n) is int and type(pick) is int and 0 <= pick < n
        except (TypeError, KeyError):
            ok = False
        if not ok:
            raise ScheduleError(f"{path}: decision {i + 1}: expected {{\"kind\": \"ready\"|\"or\"|\"drop\", "
                                "\"n\": N, \"pick\": 0..N-1, ...}")
        out.append(Decision(kind, n, pick, float(item.get("t", 0.0)), str(item.get("who", "")),
                            options if kind == READY else DROP_OPTIONS if kind == DROP
                            else tuple(str(j) for j in range(n))))
    return out


__all__ = ["Controller", "DROP", "Decision", "OR", "READY", "SCHEDULE_FORMAT", "ScheduleError", "read_schedule",
           "schedule_json", "write_schedule"]
