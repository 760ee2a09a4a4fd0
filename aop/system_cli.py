"""The command-line side of agent-system runs: `aop run FILE.aop... | SYSTEM.toml`.

`aop run` (aop/cli_run.py) registers the flags of `add_arguments` and hands over to
`run_system_command` when `wants_system_run(args)`: its positional arguments are `.aop` files, or
one TOML file whose top-level `kind` is "system". Exit statuses are those of `aop run`: 0 finished,
2 bad input (`error:` lines, no traceback, no output file), 3 deadlock, 4 runaway action, 1 another
simulation failure, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from aop.cli import report_errors
from aop.input_files import why_not_a_file

EXIT_OK = 0
EXIT_SIMULATION_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_DEADLOCK = 3
EXIT_RUNAWAY = 4
EXIT_INTERRUPTED = 130

VEHICLE_ONLY_FLAGS = ("terrain", "fault", "rerun", "spawn", "list")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags `aop run` takes for agent systems (besides --seed, --duration, --trace, --summary)."""
    parser.add_argument("more_files", nargs="*", metavar="FILE.aop",
                        help="an agent system instead: SCENARIO is then a .aop program (with these "
                             "others) or a system TOML (kind = \"system\"); docs/systems.md")
    parser.add_argument("--bindings", action="append", metavar="MODULE_OR_FILE.py",
                        help="agent systems: a Python module or .py file binding primitive actions "
                             "(repeatable). Its code runs: name only code you trust")
    parser.add_argument("--minds", action="store_true",
                        help="agent systems: trace a mind snapshot per agent per tick (for aop inspect)")
    parser.add_argument("--schedule", metavar="S.json",
                        help="take every scheduling, OR and message-loss decision from a schedule file "
                             "(aop verify's counterexamples; docs/verification.md)")
    parser.add_argument("--save-schedule", metavar="OUT.json",
                        help="write the run's decisions as a schedule file")


def _files(args: argparse.Namespace) -> list[str]:
    first = getattr(args, "scenario", None)
    return ([first] if first else []) + list(getattr(args, "more_files", None) or [])


def wants_system_run(args: argparse.Namespace) -> bool:
    """Whether `aop run` was given an agent system: .aop files, several files, or a system TOML."""
    from aop.scenario.system_schema import is_system_scenario

    files = _files(args)
    if _system_flags(args) or len(files) > 1 or any(f.endswith(".aop") for f in files):
        return True       # (system flags with a vehicle scenario: run_system_command says so)
    return bool(files) and Path(files[0]).is_file() and is_system_scenario(files[0])


def _system_flags(args: argparse.Namespace) -> list[str]:
    # --bindings also allows a vehicle scenario's agent module (aop.scenario.trust), and --schedule /
    # --save-schedule a vehicle scenario's decisions (aop verify): not system flags
    return [flag for flag in ("minds",) if getattr(args, flag, None)]


def not_a_vehicle_scenario(path: str, command: str) -> str | None:
    """The `error:` line for an agent program or a system scenario given to `command` where a
    vehicle scenario is expected (None for anything else)."""
    from aop.scenario.system_schema import is_system_scenario

    if path.endswith(".aop"):
        return (f"error: {path} is an agent program, not a vehicle scenario: 'aop {command}' takes a vehicle "
                f"scenario TOML or a bundled name; run the program with 'aop run {path}' "
                f"(docs/systems.md)")
    if Path(path).is_file() and is_system_scenario(path):
        return (f"error: {path} is a system scenario (kind = \"system\"), not a vehicle scenario: run it "
                f"with 'aop run {path}'; 'aop {command}' takes vehicle scenarios")
    return None


def time_flag(text: str) -> float | None:
    """A time given on the command line — seconds (`90`, `1e3`) or with a unit (`2 min`, `07:30`) —
    in seconds, or None when it is not one (aop.scenario.system_schema.parse_time)."""
    from aop.scenario.system_schema import parse_time

    value: object = text
    try:
        value = float(text)
    except ValueError:
        pass
    return parse_time(value)


def _duration(value: object) -> tuple[float | None, str | None]:
    """--duration as seconds, or the problem with it (the vehicle runs' `course` does not apply)."""
    if value is None:
        return None, None
    seconds = time_flag(str(value))
    if seconds is not None and seconds > 0:
        return seconds, None
    if value == "course":
        return None, "error: --duration course flies a terrain to its end; an agent system has none: give seconds"
    return None, f"error: --duration {value}: expected a positive time (seconds, or \"2 min\")"


def _bindings(values: list[str] | None) -> tuple[list, list[str]]:
    """--bindings values as module names and absolute .py paths, and the problems with them."""
    from aop.scenario.system_schema import MODULE_NAME

    out: list = []
    problems: list[str] = []
    for value in values or ():
        if value.endswith(".py") or "/" in value or "\\" in value:
            if Path(value).is_file():
                out.append(Path(value).absolute())
            else:
                problems.append(f"error: --bindings {value}: no such file")
        elif MODULE_NAME.fullmatch(value):
            out.append(value)
        else:
            problems.append(f"error: --bindings {value}: expected a dotted Python module name or a .py file")
    return out, problems


def _problems(args: argparse.Namespace) -> list[str]:
    from aop.cli_run import _output_problems
    from aop.scenario.system_schema import is_system_scenario

    problems = []
    for flag in VEHICLE_ONLY_FLAGS:
        value = getattr(args, flag, None)
        if value:
            problems.append(f"error: --{flag} applies to vehicle scenarios, not to an agent system")
    files = _files(args)
    if not files:
        problems.append("error: give the agent programs (FILE.aop...) or a system scenario (SYSTEM.toml)")
    elif len(files) == 1 and not files[0].endswith(".aop") and not (
            Path(files[0]).is_file() and is_system_scenario(files[0])):
        flags = " and ".join(f"--{flag.replace('_', '-')}" for flag in _system_flags(args))
        return [f"error: {flags} apply to agent systems; {files[0]} is not a system scenario "
                f"(kind = \"system\") nor a .aop program"]
    tomls = [f for f in files if not f.endswith(".aop")]
    if tomls and (len(files) > 1):
        problems.append(f"error: give one system scenario TOML or .aop files, not both ({', '.join(files)})"
                        if len(tomls) < len(files) else "error: give one scenario TOML at a time")
    for f in files:
        why = why_not_a_file(f)
        if why is not None:
            problems.append(f"error: {f}: {why}")
    problems.extend(_output_problems(argparse.Namespace(trace=args.trace, summary=args.summary, rerun=None)))
    return problems


def run_system_command(args: argparse.Namespace) -> int:
    """`aop run` for an agent system; returns the exit status."""
    from aop.lang.diagnostics import DiagnosticError
    from aop.scenario.system_schema import from_programs, load_system
    from aop.scenario.validation import ScenarioError
    from aop.system_bindings import BindingsError
    from aop.system_run import SystemInputError

    problems = _problems(args)
    duration, problem = _duration(getattr(args, "duration", None))
    if problem:
        problems.append(problem)
    extra, binding_problems = _bindings(args.bindings)
    problems.extend(binding_problems)
    if problems:
        return report_errors(problems)
    files = _files(args)
    try:
        if files[0].endswith(".aop"):
            scenario = from_programs(files, duration=duration, seed=args.seed or 0, bindings=extra)
        else:
            scenario = load_system(files[0]).with_overrides(duration=duration, seed=args.seed,
                                                            bindings=extra)
    except ScenarioError as error:
        return report_errors([p.render() for p in error.problems])
    if getattr(args, "minds", False):
        from dataclasses import replace
        scenario = replace(scenario, trace_minds=True)
    try:
        return _run(scenario, args)
    except DiagnosticError as error:
        for d in error.diagnostics:
            print(d.render(), file=sys.stderr)
        return EXIT_BAD_INPUT
    except ScenarioError as error:
        return report_errors([p.render() for p in error.problems])
    except (BindingsError, SystemInputError) as error:
        return report_errors(error.problems)


def _run(scenario, args: argparse.Namespace) -> int:
    from aop.cli_run import report_run_failure
    from aop.scenario.progress import ProgressBar
    from aop.scenario.runner import RunFailure
    from aop.system_run import run_system

    from aop.runtime.errors import ProcessFailed
    from aop.verify.control import Controller, ScheduleError, read_schedule, write_schedule

    controller = None
    if getattr(args, "schedule", None) or getattr(args, "save_schedule", None):
        try:
            controller = Controller(read_schedule(args.schedule) if args.schedule else ())
        except ScheduleError as error:
            return report_errors([f"error: --schedule {error}"])
    bar = ProgressBar(sys.stderr, f"{scenario.name} ") if not args.no_progress and sys.stderr.isatty() else None
    try:
        result = run_system(scenario, trace_path=args.trace, summary_path=args.summary, progress=bar,
                            schedule=controller)
        if args.save_schedule:
            write_schedule(args.save_schedule, controller.decisions, scenario.name)
    except ScheduleError as error:
        return report_errors([f"error: --schedule {error}; no output file was written"])
    except RunFailure as error:
        cause = getattr(error.__cause__, "original", None) if isinstance(error.__cause__, ProcessFailed) else None
        if isinstance(cause, ScheduleError):
            return report_errors([f"error: --schedule {cause}; no output file was written"])
        return report_run_failure(error)
    except KeyboardInterrupt:
        print("error: interrupted; no output file was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as error:
        return report_errors([f"error: cannot write {error.filename or ''}: {error.strerror or error}"])
    finally:
        if bar:
            bar.close()
    print(format_system_summary(result.summary))
    return EXIT_OK


def _percent(fraction: float | None) -> str:
    return "-" if fraction is None else f"{100 * fraction:.3g}%"


def format_system_summary(summary: dict) -> str:
    """A few aligned lines for a person: the run, the messages, each agent's commitments, the CPUs."""
    n = summary
    realtime = "-" if n["realtime_factor"] is None else f"{n['realtime_factor']:.0f}x"
    rows = [("scenario", f"{n['scenario']} (seed {n['seed']})"),
            ("ran", f"{n['sim_time_s']:g} s simulated in {n['wall_time_s']:.2f} s wall ({realtime})"),
            ("messages", f"{n['messages']} ({n['injected']} injected), {n['deadline_misses']} deadline misses")]
    for name, agent in n["agents"].items():
        c = agent["commitments"]
        rows.append((name, f"on {agent['transputer']}: made {c['made']}, refused {c['refused']}, "
                           f"dropped {c['dropped']}, failed {c['failed']}, done {c['done']}; "
                           f"sent {agent['messages_sent']}, received {agent['messages_received']}"))
    for port, counts in n["external"].items():
        rows.append((port, f"external: sent {counts['sent']}, received {counts['received']}"))
    rows.append(("cpu", ", ".join(f"{k} {_percent(v)}" for k, v in n["cpu_utilisation"].items()) or "-"))
    rows.append(("links", ", ".join(f"{k} {_percent(v)}" for k, v in n["link_utilisation"].items()) or "-"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
