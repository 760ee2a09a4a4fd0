"""The system scenario: a TOML file that runs any agent system — no vehicle, no sea bed.

A system scenario says which `.aop` programs run, which Python modules bind their primitive actions,
where each agent runs (transputers and links, the `[network]` table of the vehicle scenarios), what
an outside user sends the agents and when (`[[inject]]`, a scripted test bench), and how long to run::

    kind = "system"                       # what tells it from a vehicle scenario
    name = "shop"
    duration = "30 s"                     # a number of seconds, or "500 ms", "30 s", "2 min", "1 h"
    programs = ["customer.aop", "shopkeeper.aop"]
    bindings = []                         # Python modules or .py files: code that will run

    [agents.customer]
    transputer = "t0"
    [agents.shopkeeper]
    transputer = "t1"

    [network]
    processors = { t0 = {}, t1 = {} }
    links = [["t0", "t1"]]

    [[inject]]
    at = "10 s"
    to = "shopkeeper"
    act = "REQUEST"
    content = "sell(cake)"

It is validated as strictly as a vehicle scenario (aop.scenario.validation: every problem of the file
at once, `path:line: error: key: message`). docs/systems.md is the reference.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType, SimpleNamespace
from typing import Any, Literal

from aop.scenario.schema import MAX_TOML_DEPTH, TOO_DEEP, NetworkSection, route_problems
from aop.input_files import read_input
from aop.scenario.toml_locate import (KeyPath, format_key_path, line_deeper_than, line_of, locate_keys,
                                       toml_error_position)
from aop.scenario.validation import (INVALID, Builder, Param, Problem, ScenarioError, internal, option,
                                     toml_type_name)

SYSTEM_KIND = "system"
"""The value of the top-level `kind` key that marks a system scenario."""

DEFAULT_SENDER = "user"
"""The external port injected messages come from when `[[inject]]` names no `sender`."""

Act = Literal["INFORM", "REQUEST", "UNREQUEST", "REFRAIN"]

_TIME = re.compile(r"\s*([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?|\.[0-9]+)\s*(ms|s|min|h)\s*")
_UNIT_S = {"ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0}
_AGENT_NAME = r"[A-Za-z_][A-Za-z0-9_.&]*"
_PORT_NAME = r"[A-Za-z_][A-Za-z0-9_.&]*"
MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def parse_time(value: object) -> float | None:
    """Seconds from a number of seconds or a string `"<number> <unit>"` (ms, s, min, h); None if
    it is neither (booleans and non-finite numbers included)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value) if value == value and abs(value) != float("inf") else None
    if isinstance(value, str):
        found = _TIME.fullmatch(value)
        if found:
            return float(found.group(1)) * _UNIT_S[found.group(2)]
    return None


def _time(*, positive: bool):
    def convert(builder: Builder, value: object, path: KeyPath) -> object:
        seconds = parse_time(value)
        if seconds is None:
            return builder.error(path, f"expected a time: a number of seconds or a string such as "
                                       f"\"30 s\", \"500 ms\", \"2 min\", \"1 h\"; got {toml_type_name(value)} "
                                       f"{value!r}")
        if positive and seconds <= 0:
            return builder.error(path, f"must be greater than 0 s, got {value!r}")
        if seconds < 0:
            return builder.error(path, f"must not be negative, got {value!r}")
        return seconds
    return convert


def _programs(builder: Builder, value: object, path: KeyPath) -> object:
    if not isinstance(value, list) or not value:
        return builder.error(path, f"expected a non-empty array of .aop files, got {toml_type_name(value)}")
    out = []
    for index, item in enumerate(value):
        if not isinstance(item, str) or not item.endswith(".aop"):
            out.append(builder.error(path + (index,), f"expected a .aop file name, got {item!r}"))
            continue
        out.append(builder.convert_path(item, {"must_exist": True}, path + (index,)))
    return INVALID if any(p is INVALID for p in out) else tuple(out)


def _bindings(builder: Builder, value: object, path: KeyPath) -> object:
    """Each item a dotted module name, or a `.py` file relative to the scenario's folder."""
    if not isinstance(value, list):
        return builder.error(path, f"expected an array of Python modules or .py files, got {toml_type_name(value)}")
    out: list[object] = []
    for index, item in enumerate(value):
        out.append(binding_source(builder, item, path + (index,)))
    return INVALID if any(b is INVALID for b in out) else tuple(out)


def binding_source(builder: Builder, item: object, path: KeyPath) -> object:
    """A bindings item: a Path for a `.py` file (which must exist), a str for a module name."""
    if isinstance(item, str) and (item.endswith(".py") or "/" in item or "\\" in item):
        return builder.convert_path(item, {"must_exist": True}, path)
    if isinstance(item, str) and MODULE_NAME.fullmatch(item):
        return item
    return builder.error(path, f"expected a dotted Python module name or a .py file, got {item!r}")


@dataclass(frozen=True, kw_only=True)
class SystemAgent:
    """`[agents.NAME]`: where one agent of the programs runs, and its tick."""

    transputer: str | None = option(None, doc="Processor the agent runs on (a name in network.processors)")
    period: float | None = option(None, doc="Tick period (none: the period the program declares)",
                                  unit="s", convert=_time(positive=True))
    cpu_budget: float | None = option(None, doc="Virtual CPU one primitive action may charge before it is "
                                                "stopped as a runaway (none: 10 tick periods)",
                                      unit="s", convert=_time(positive=True))


@dataclass(frozen=True, kw_only=True)
class Injection:
    """`[[inject]]`: one message the outside world sends an agent at a given time."""

    at: float = option(doc="When the message is sent (virtual time)", unit="s", convert=_time(positive=False))
    to: str = option(doc="The agent it is sent to")
    act: Act = option(doc="The speech act", what="speech act")
    content: str = option(doc="INFORM: the fact; REQUEST / UNREQUEST / REFRAIN: the action — written "
                              "as in a .aop program, e.g. \"sell(bread)\"")
    value: Param | None = option(None, doc="INFORM only: the fact's value (a number, boolean, or a term "
                                           "as a string); default true")
    sender: str = option(DEFAULT_SENDER, doc="The external port it comes from (agents see it as the sender)")
    express: bool = option(False, doc="Send it as an express message (handled at the next action boundary)")

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        act, content = values.get("act"), values.get("content")
        if values.get("value") is not None and act is not None and act != "INFORM":
            yield ("value",), f"a value goes with an INFORM, not a {act}"
        if isinstance(content, str) and act is not None:
            try:
                message_content(act, content, values.get("value"))
            except ValueError as error:
                yield ("content",), str(error)
        if isinstance(values.get("sender"), str) and not re.fullmatch(_PORT_NAME, values["sender"]):
            yield ("sender",), f"invalid port name {values['sender']!r}"

    def payload(self) -> Any:
        """The message content as the interpreter reads it (see `message_content`)."""
        return message_content(self.act, self.content, self.value)


def message_content(act: str, content: str, value: object = None) -> Any:
    """The content of an injected message as a value: an INFORM's `(fact, value)`, another act's
    action value — read with the language's own parser. Raises ValueError saying what is wrong."""
    from aop.lang import parse_source
    from aop.lang.diagnostics import DiagnosticError
    from aop.runtime import compile as c

    if "\n" in content:
        raise ValueError("must fit on one line")
    if act == "INFORM":
        written = content if value is None else f"{content}, {_term_text(value)}"
        source = f"agent inject period 1 s\nbeliefs:\n    B({written})\n"
    else:
        source = f"agent inject period 1 s\ncommitments:\n    OBL(inject, {content})\n"
    try:
        agent = parse_source(source, "<inject>").agents[0]
    except DiagnosticError as error:
        what = "a fact" if act == "INFORM" else "an action"
        raise ValueError(f"cannot read {content!r} as {what}: {error.diagnostics[0].message}") from None
    try:
        if act == "INFORM":
            belief = agent.beliefs[0]
            if belief.time is not None or (value is None and belief.value is not None):
                raise ValueError(f"{content!r}: give the fact alone in content and its value in `value`")
            fact = c.constant(belief.fact)
            return fact, True if belief.value is None else c.constant(belief.value)
        return c.constant(c.action_term(agent.commitments[0].action))
    except c.Unbound as error:
        raise ValueError(f"{content!r} must be ground: {error} is a variable") from None


def _term_text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)          # a number, or a string already written as a term


@dataclass(frozen=True, kw_only=True)
class SystemScenario:
    """A validated system scenario; build one with `load_system`, `parse_system` or `from_programs`."""

    kind: Literal["system"] = option(doc="Marks a system scenario (a vehicle scenario has no `kind`)",
                                     what="scenario kind")
    name: str = option("", doc="Scenario name (the summary's `scenario`; default: the file's name)")
    description: str = option("", doc="What the system shows")
    seed: int = option(0, doc="Root seed of every random draw", ge=0)
    duration: float = option(doc="Simulated time to run", unit="s", convert=_time(positive=True))
    programs: tuple[Path, ...] = option(doc="The .aop files, relative to the scenario; every agent they "
                                            "define runs", convert=_programs)
    bindings: tuple[Path | str, ...] = option((), doc="Python modules or .py files (relative to the "
                                                      "scenario) binding the primitive actions: this "
                                                      "code runs", convert=_bindings)
    agents: Mapping[str, SystemAgent] = option(default_factory=lambda: MappingProxyType({}),
                                               doc="Placement and tick of the agents, by name",
                                               key_pattern=_AGENT_NAME)
    network: NetworkSection | None = option(None, doc="The transputers and links (none: one transputer "
                                                      "per agent, in a chain)")
    externals: tuple[str, ...] = option((), doc="External ports besides the senders of [[inject]] (names "
                                                "agents may send to)")
    inject: tuple[Injection, ...] = option((), doc="Messages from outside, at given times")
    choice: Literal["first", "random"] = option("first", doc="How DO a OR b chooses among capable "
                                                             "alternatives (random: seeded)",
                                                what="choice policy")
    trace_minds: bool = option(False, doc="Trace a `mind` snapshot of every agent at every tick "
                                          "(capabilities for `aop inspect`; a much longer trace)")

    source: str = internal("<string>")
    base_dir: Path = internal(Path("."))
    lines: Mapping[KeyPath, int] = internal(default_factory=lambda: MappingProxyType({}))

    @classmethod
    def invariants(cls, values: Mapping[str, object]) -> Iterable[tuple[KeyPath, str]]:
        network, agents = values.get("network"), values.get("agents") or {}
        if network is None:
            for name, agent in agents.items():
                if agent.transputer is not None:
                    yield ("agents", name, "transputer"), "placing an agent needs a [network] table"
            return
        if not isinstance(network, NetworkSection):
            return
        declared = ", ".join(network.processors)
        used = []
        for name, agent in agents.items():
            if agent.transputer is None:
                yield ("agents", name), "missing required key: transputer (a [network] is given)"
            elif agent.transputer not in network.processors:
                yield ("agents", name, "transputer"), f"unknown processor {agent.transputer!r}; declared: {declared}"
            else:
                used.append(agent.transputer)
        yield from route_problems(network, used)

    # -- what the runner needs ---------------------------------------------------------------------

    def line(self, path: KeyPath) -> int:
        """The line of the key at `path` in the file (its nearest table's line; 0 if unknown)."""
        return line_of(self.lines, path)

    def problem(self, path: KeyPath, message: str) -> ScenarioError:
        """A ScenarioError about the key at `path`, located in this file."""
        return ScenarioError([Problem(self.source, self.line(path), format_key_path(path), message)])

    def senders(self) -> list[str]:
        """The external ports: the senders of the injections, then `externals`, each once."""
        return list(dict.fromkeys([i.sender for i in self.inject] + list(self.externals)))

    def network_for_build(self) -> SimpleNamespace:
        """A view with the attributes aop.scenario.build.network_of reads (network, agents, plant)."""
        return SimpleNamespace(network=self.network, agents=self.agents,
                               plant=SimpleNamespace(transputer=None))

    def with_overrides(self, *, duration: float | None = None, seed: int | None = None,
                       bindings: Iterable[Path | str] = ()) -> SystemScenario:
        """This scenario with the command line's --duration, --seed and --bindings applied."""
        changes: dict[str, Any] = {}
        if duration is not None:
            changes["duration"] = duration
        if seed is not None:
            changes["seed"] = seed
        extra = tuple(bindings)
        if extra:
            changes["bindings"] = tuple(dict.fromkeys(self.bindings + extra))
        return replace(self, **changes)


def is_system_scenario(path: str | Path) -> bool:
    """Whether the file at `path` is TOML whose top-level `kind` is "system" (False when it cannot
    be read or parsed: the vehicle-scenario loader then reports the problem)."""
    try:
        raw = tomllib.loads(read_input(path).decode("utf-8").removeprefix("\ufeff"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        return False
    return raw.get("kind") == SYSTEM_KIND


def parse_system(text: str, path: str | Path = "<string>") -> SystemScenario:
    """Validate the TOML `text` of a system scenario. Raises ScenarioError listing every problem."""
    source = str(path)
    base_dir = Path(path).absolute().parent
    text = text.removeprefix("\ufeff")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        line, message = toml_error_position(error, text)
        raise ScenarioError([Problem(source, line, "", f"invalid TOML: {message}")]) from None
    except RecursionError:
        raise ScenarioError([Problem(source, line_deeper_than(text, MAX_TOML_DEPTH), "", TOO_DEEP)]) from None
    lines = locate_keys(text)
    builder = Builder(lines, source, base_dir)
    if "inject" in raw and isinstance(raw["inject"], dict):   # [inject] instead of [[inject]]
        builder.error(("inject",), "write each injection as an [[inject]] table (double brackets)")
        raise ScenarioError(builder.problems)
    scenario = builder.build(SystemScenario, raw, ())
    if builder.problems or scenario is INVALID:
        raise ScenarioError(builder.problems)
    name = scenario.name or Path(path).stem
    return replace(scenario, name=name, source=source, base_dir=base_dir,
                   lines=MappingProxyType(dict(lines)))


def load_system(path: str | Path) -> SystemScenario:
    """Read and validate the system scenario at `path` (UTF-8 TOML). Raises ScenarioError."""
    source = str(path)
    try:
        data = read_input(path)
    except OSError as error:
        raise ScenarioError([Problem(source, 0, "", f"cannot read the scenario: {error.strerror or error}")]) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise ScenarioError([Problem(source, line, "", f"invalid UTF-8: byte 0x{data[error.start]:02x}")]) from None
    return parse_system(text, path)


DEFAULT_DURATION_S = 10.0
"""How long `aop run FILE.aop...` runs without --duration."""


def from_programs(paths: Iterable[str | Path], *, duration: float | None = None, seed: int = 0,
                  bindings: Iterable[Path | str] = ()) -> SystemScenario:
    """The system scenario of `aop run FILE.aop...`: those programs, one transputer per agent in a
    chain, no injections, `duration` (default DEFAULT_DURATION_S)."""
    programs = tuple(Path(p) for p in paths)
    return SystemScenario(kind="system", name=programs[0].stem if len(programs) == 1 else "system",
                          seed=seed, duration=duration if duration is not None else DEFAULT_DURATION_S,
                          programs=programs, bindings=tuple(bindings), source="<command line>",
                          base_dir=Path(".").absolute())


__all__ = ["DEFAULT_DURATION_S", "DEFAULT_SENDER", "Injection", "MODULE_NAME", "SYSTEM_KIND", "SystemAgent",
           "SystemScenario", "binding_source", "from_programs", "is_system_scenario", "load_system",
           "message_content", "parse_system", "parse_time"]

