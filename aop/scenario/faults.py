"""Fault injection: parse fault specs and apply them to a built system (docs/faults.md).

The spec grammar (one fault per spec; times and delays in simulated seconds, probabilities in
[0, 1]):

    kill:AGENT@T             the transputer hosting AGENT stops at time T: its processes end and
                             every message sent to an agent on it from then on is lost
    drop:A->B:P              each message from A to B is lost with probability P
    delay:A->B:S             each message from A to B goes on the wire S seconds after it was sent
    sonar:BEAM:dropout:P     at each ping beam BEAM's reading is lost with probability P: flagged
                             invalid (the transducer's built-in test), no range, no echo
    sonar:BEAM:miss:P        at each ping an echo of beam BEAM is missed with probability P, the
                             reading still valid ("no echo within range", as in open water)
    sonar:BEAM:stuck@T       from time T beam BEAM reports the range (and echo) of its last ping before T

A and B are agents of the scenario or `plant` (the echo-sounder driver's port); BEAM is a beam's
angle in degrees as the scenario lists it (`60`, `90.0`) or its transducer name (`b2`, the third
beam). `parse_fault(text)` checks the syntax and the numbers; `check_faults(specs, scenario)` also
checks the names against the scenario. Both raise `FaultSpecError` naming the spec.

`FaultInjector(built, faults, seed)` applies them: message faults tap the sender's queue
(`MessageBus.tap`), kills are timed world processes calling `Kernel.kill_processor` and
`MessageBus.lose_messages_to`, sonar faults filter the World's pings. Every random draw comes from
the scenario seed's "faults" stream, one child Generator per fault in spec order. Each activation,
lost message, invalid reading and missed or stuck echo is traced as kind "fault"; `summary()` gives the summary's
`faults` list.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

KINDS = ("kill", "drop", "delay", "sonar")
EXTERNAL_SENDERS = ("plant",)

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_PATTERNS = {
    "kill": re.compile(rf"kill:(?P<agent>{_NAME})@(?P<time>{_NUMBER})"),
    "drop": re.compile(rf"drop:(?P<sender>{_NAME})->(?P<receiver>{_NAME}):(?P<p>{_NUMBER})"),
    "delay": re.compile(rf"delay:(?P<sender>{_NAME})->(?P<receiver>{_NAME}):(?P<delay>{_NUMBER})"),
    "dropout": re.compile(rf"sonar:(?P<beam>{_NUMBER}|b\d+):dropout:(?P<p>{_NUMBER})"),
    "miss": re.compile(rf"sonar:(?P<beam>{_NUMBER}|b\d+):miss:(?P<p>{_NUMBER})"),
    "stuck": re.compile(rf"sonar:(?P<beam>{_NUMBER}|b\d+):stuck@(?P<time>{_NUMBER})"),
}
_SONAR_FORMS = "sonar:BEAM:dropout:P, sonar:BEAM:miss:P or sonar:BEAM:stuck@T"
_GRAMMAR = f"kill:AGENT@T, drop:A->B:P, delay:A->B:S, {_SONAR_FORMS}"
BEAM_KINDS = ("dropout", "miss", "stuck")


class FaultSpecError(ValueError):
    """A fault spec that cannot be injected: `spec` (as written), `message`, and where it came from
    (`source`, `line`: the scenario file and line of its [[faults]] entry; "" and 0 for --fault).

    `str(error)` is `source:line: error: fault 'SPEC': message` (`error: fault ...` without a source).
    """

    def __init__(self, spec: str, message: str, source: str = "", line: int = 0):
        self.spec, self.message, self.source, self.line = spec, message, source, line
        super().__init__(self.render())

    def render(self) -> str:
        """The one-line diagnostic."""
        where = f"{self.source}:{self.line}: " if self.source and self.line else \
            f"{self.source}: " if self.source else ""
        return f"{where}error: fault {self.spec!r}: {self.message}"

    def located(self, source: str, line: int) -> "FaultSpecError":
        """The same error located in a scenario file."""
        return FaultSpecError(self.spec, self.message, source, line)


@dataclass(frozen=True)
class Fault:
    """One parsed fault. `kind` is kill, drop, delay, dropout, miss or stuck; the fields it uses are
    set: `agent` (kill), `sender`/`receiver` (drop, delay), `beam` (dropout, miss, stuck: as written),
    `probability` (drop, dropout, miss), `delay_s` (delay), `time_s` (kill, stuck: when it starts)."""

    spec: str
    kind: str
    agent: str | None = None
    sender: str | None = None
    receiver: str | None = None
    beam: str | None = None
    probability: float | None = None
    delay_s: float | None = None
    time_s: float = 0.0

    def describe(self) -> dict[str, Any]:
        """The fault's own fields for the summary (spec, kind and the parameters of its kind)."""
        out: dict[str, Any] = {"spec": self.spec, "kind": self.kind}
        for key in ("agent", "sender", "receiver", "beam", "probability", "delay_s"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        if self.kind in ("kill", "stuck"):
            out["time_s"] = self.time_s
        return out


def parse_fault(text: object) -> Fault:
    """Parse one spec (syntax and numbers only). Raises FaultSpecError naming it."""
    if not isinstance(text, str):
        raise FaultSpecError(str(text), f"expected a string, got {type(text).__name__}")
    spec = text.strip()
    if not spec:
        raise FaultSpecError(text, f"empty fault spec; use {_GRAMMAR}")
    kind = spec.split(":", 1)[0]
    if kind not in KINDS:
        raise FaultSpecError(spec, f"unknown fault kind {kind!r}; kinds: {', '.join(KINDS)} ({_GRAMMAR})")
    candidates = BEAM_KINDS if kind == "sonar" else (kind,)
    for name in candidates:
        match = _PATTERNS[name].fullmatch(spec)
        if match:
            return _fault_of(spec, name, match.groupdict())
    forms = {"kill": "kill:AGENT@T", "drop": "drop:A->B:P", "delay": "delay:A->B:S",
             "sonar": _SONAR_FORMS}
    raise FaultSpecError(spec, f"malformed {kind} fault; expected {forms[kind]}")


def _fault_of(spec: str, kind: str, groups: dict[str, str]) -> Fault:
    values: dict[str, Any] = {}
    if "p" in groups:
        p = float(groups["p"])
        if not 0.0 <= p <= 1.0:
            raise FaultSpecError(spec, f"probability {groups['p']} is outside [0, 1]")
        values["probability"] = p
    if "time" in groups:
        t = float(groups["time"])
        if not (math.isfinite(t) and t >= 0):
            raise FaultSpecError(spec, f"time {groups['time']} must be a non-negative number of seconds")
        values["time_s"] = t
    if "delay" in groups:
        d = float(groups["delay"])
        if not (math.isfinite(d) and d >= 0):
            raise FaultSpecError(spec, f"delay {groups['delay']} must be a non-negative number of seconds")
        values["delay_s"] = d
    for key in ("agent", "sender", "receiver", "beam"):
        if key in groups:
            values[key] = groups[key]
    if values.get("sender") is not None and values["sender"] == values.get("receiver"):
        raise FaultSpecError(spec, f"sender and receiver are both {values['sender']!r}: a fault is on "
                                   "messages between two different agents")
    return Fault(spec, kind, **values)


def beam_index(beam: str, beams_deg: Sequence[float]) -> int | None:
    """The index of `beam` (an angle in degrees or a transducer name `bN`) in `beams_deg`, or None."""
    if beam.startswith("b"):
        index = int(beam[1:])
        return index if index < len(beams_deg) else None
    angle = float(beam)
    for index, value in enumerate(beams_deg):
        if math.isclose(value, angle, abs_tol=1e-9):
            return index
    return None


def check_fault(fault: Fault, agents: Sequence[str], beams_deg: Sequence[float]) -> None:
    """Check `fault`'s names against the scenario's agents and beams. Raises FaultSpecError."""
    known = list(agents)
    if fault.kind == "kill" and fault.agent not in known:
        raise FaultSpecError(fault.spec, f"unknown agent {fault.agent!r}; agents: {', '.join(known)}")
    if fault.kind in ("drop", "delay"):
        ends = known + list(EXTERNAL_SENDERS)
        for end in (fault.sender, fault.receiver):
            if end not in ends:
                raise FaultSpecError(fault.spec, f"unknown agent {end!r}; agents: {', '.join(ends)}")
    if fault.kind in BEAM_KINDS and beam_index(str(fault.beam), beams_deg) is None:
        names = ", ".join(f"{a:g} (b{i})" for i, a in enumerate(beams_deg))
        raise FaultSpecError(fault.spec, f"unknown beam {fault.beam!r}; beams: {names}")


def check_faults(scenario: Any, extra: Sequence[str] = ()) -> list[Fault]:
    """Every fault of `scenario` (its [[faults]], located at their lines) then of `extra` (the
    command line's --fault), parsed and checked. Raises the first FaultSpecError."""
    agents = list(scenario.agents)
    beams = scenario.sonar.beams_deg
    out: list[Fault] = []
    for index, entry in enumerate(scenario.faults):
        line = scenario.lines.get(("faults", index, "spec"), 0) or scenario.lines.get(("faults", index), 0) \
            or scenario.lines.get(("faults",), 0)
        try:
            fault = parse_fault(entry.spec)
            check_fault(fault, agents, beams)
            _check_one_per_pair(fault, out)
        except FaultSpecError as error:
            raise error.located(scenario.source, line) from None
        out.append(fault)
    for text in extra:
        fault = parse_fault(text)
        check_fault(fault, agents, beams)
        _check_one_per_pair(fault, out)
        out.append(fault)
    return out


def _check_one_per_pair(fault: Fault, earlier: Sequence[Fault]) -> None:
    """A message pair carries one drop or delay fault: the bus holds one tap per pair, so a second
    would silently replace the first. FaultSpecError naming the earlier one."""
    if fault.kind not in ("drop", "delay"):
        return
    for other in earlier:
        if other.kind in ("drop", "delay") and (other.sender, other.receiver) == (fault.sender, fault.receiver):
            raise FaultSpecError(fault.spec, f"a second fault on {fault.sender}->{fault.receiver} (after "
                                             f"{other.spec!r}): give one drop or delay fault per sender->receiver pair")


# --------------------------------------------------------------------------------------- applying

@dataclass
class _Active:
    """A fault being applied: its activation time (None until it acts) and its counters."""

    fault: Fault
    rng: np.random.Generator
    activated_at: float | None = None
    counts: dict[str, int] = field(default_factory=dict)

    def count(self, key: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1


class FaultInjector:
    """Applies `faults` to a BuiltSystem (aop.scenario.build): call `install()` before the run.

    `seed` is the scenario's "faults" SeedSequence; each fault gets its own child Generator, in
    spec order, so adding a fault does not change the draws of those before it.
    """

    def __init__(self, built: Any, faults: Sequence[Fault], seed: np.random.SeedSequence,
                 schedule: Any = None):
        self.built = built
        self.schedule = schedule    # an aop.verify Controller: a drop's lose-or-keep is its decision
        children = seed.spawn(len(faults)) if faults else []
        self.active = [_Active(f, np.random.default_rng(s)) for f, s in zip(faults, children)]

    # -- the trace ---------------------------------------------------------------------------

    def _emit(self, active: _Active, effect: str, **fields: Any) -> None:
        trace = self.built.kernel.trace
        if trace is not None:
            trace.emit("fault", spec=active.fault.spec, fault=active.fault.kind, effect=effect, **fields)

    def _activate(self, active: _Active) -> None:
        if active.activated_at is None:
            active.activated_at = float(self.built.kernel.now)
            self._emit(active, "activated")

    # -- installing ----------------------------------------------------------------------------

    def install(self) -> None:
        """Tap the message pairs, time the kills and stuck beams, hook the sonar faults."""
        kernel = self.built.kernel
        for active in self.active:
            kind = active.fault.kind
            if kind in ("drop", "delay"):
                self._tap(active)
            elif kind == "kill":
                kernel.spawn(self._kill_at(active), f"fault.{active.fault.spec}", daemon=True, channels=())
            elif kind == "stuck":
                kernel.spawn(self._stuck_at(active), f"fault.{active.fault.spec}", daemon=True, channels=())
        beam_faults = [a for a in self.active if a.fault.kind in BEAM_KINDS]
        if beam_faults:
            self.built.world.ping_filter = self._beam_filter(beam_faults)

    def _tap(self, active: _Active) -> None:
        fault = active.fault
        bus = self.built.system.bus
        if not bus.connected(fault.sender, fault.receiver):
            return              # they never talk: nothing to drop or delay
        self._activate_now(active)

        if fault.kind == "drop":
            pair, schedule = f"{fault.sender}->{fault.receiver}", self.schedule

            def verdict(msg, active=active, p=fault.probability):
                lose = active.rng.random() < p       # drawn always, so a controlled run draws the same
                if schedule is not None and 0.0 < p < 1.0:
                    lose = schedule.drop(pair, lose)
                if lose:
                    active.count("lost")
                    self._emit(active, "lost", id=msg.msg_id)
                    return None
                return msg.sent_at
        else:
            def verdict(msg, active=active, d=fault.delay_s):
                active.count("delayed")
                return msg.sent_at + d
        bus.tap(fault.sender, fault.receiver, verdict)

    def _activate_now(self, active: _Active) -> None:
        """A fault active from t = 0: traced when the run starts."""
        def start():
            self._activate(active)
            return
            yield
        self.built.kernel.spawn(start(), f"fault.{active.fault.spec}", daemon=True, channels=())

    def _kill_at(self, active: _Active):
        from aop.runtime import after

        yield after(active.fault.time_s)
        system, kernel = self.built.system, self.built.kernel
        node = kernel.network.node_of(active.fault.agent)
        victims = kernel.kill_processor(node)
        dead = sorted(name for name, port in system.bus.ports.items()
                      if port.processor is not None and kernel.network.node_of(port.processor) == node)
        for name in dead:
            system.bus.lose_messages_to(name)
        active.counts["processes_killed"] = len(victims)
        active.activated_at = float(kernel.now)
        self._emit(active, "activated", processor=node, agents=dead)

    def _stuck_at(self, active: _Active):
        from aop.runtime import after

        yield after(active.fault.time_s)
        self._activate(active)

    def _beam_filter(self, faults: list[_Active]):
        """The World's ping filter: (time, ranges, echo, valid) → (ranges, echo, valid) with the beam
        faults, in spec order. A dropout loses the reading whatever the beam saw (range = maximum
        range, no echo, invalid); a miss loses an echo the beam had (range = maximum range, no echo,
        still valid); a stuck beam repeats its whole reading of the last ping before its time."""
        beams = self.built.scenario.sonar.beams_deg
        indexed = [(a, beam_index(str(a.fault.beam), beams)) for a in faults]
        held: dict[int, tuple[float, bool, bool]] = {}
        for active in faults:
            if active.fault.kind in ("dropout", "miss"):
                self._activate_now(active)

        def apply(time: float, ranges: np.ndarray, echo: np.ndarray, valid: np.ndarray,
                  max_ranges: Sequence[float]):
            ranges, echo, valid = ranges.copy(), echo.copy(), valid.copy()
            for active, i in indexed:
                kind = active.fault.kind
                if kind == "dropout":
                    if active.rng.random() < active.fault.probability:
                        ranges[i], echo[i], valid[i] = max_ranges[i], False, False
                        active.count("invalid")
                        self._emit(active, "invalid", beam=i)
                elif kind == "miss":
                    if active.rng.random() < active.fault.probability and echo[i]:
                        ranges[i], echo[i] = max_ranges[i], False
                        active.count("missed")
                        self._emit(active, "missed", beam=i)
                elif active.activated_at is not None and time >= active.fault.time_s:
                    if i in held:
                        ranges[i], echo[i], valid[i] = held[i]
                        active.count("stuck_pings")
                else:
                    held[i] = (float(ranges[i]), bool(echo[i]), bool(valid[i]))
            return ranges, echo, valid

        return apply

    # -- the summary ---------------------------------------------------------------------------

    def summary(self) -> list[dict[str, Any]]:
        """The summary's `faults`: per fault its spec, kind, parameters, `activated_at` (s, None
        if it never acted in the run) and its counters (lost, delayed, invalid, missed, stuck_pings,
        processes_killed)."""
        return [{**a.fault.describe(), "activated_at": a.activated_at, **dict(sorted(a.counts.items()))}
                for a in self.active]
