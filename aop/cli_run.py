"""`aop run SCENARIO` (and `aop-run`): run a scenario, print a short summary, write outputs.

    aop run SCENARIO [--terrain CSV|corpus:NAME] [--seed N] [--duration S|course] [--set KEY=VALUE]...
                     [--fault SPEC]... [--trace OUT.jsonl] [--summary OUT.json] [--rerun OUT.rrd [--spawn]]
                     [--no-progress]
    aop run --list

SCENARIO is a scenario TOML file or the name of a bundled one. Exit status 0 when the run finished
(a collision is a result), 2 for bad input with one `error: ...` line per problem on stderr, 3 when
the simulated agent system deadlocked (the report, with the wait-for cycle, on stderr), 4 when an
agent's action ran away (over its virtual-CPU budget), 5 when the plant left the envelope where its
model holds (it diverged: the numbers past that point would mean nothing), 1 when the simulation
failed otherwise (a bug), 130 when interrupted (Ctrl-C); no output file is left by a run that did
not finish.
docs/running.md describes the outputs, docs/faults.md the faults and these statuses.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from aop import system_cli
from aop.cli import report_errors
from aop.input_files import why_not_a_file

EXIT_OK = 0
EXIT_SIMULATION_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_DEADLOCK = 3
EXIT_RUNAWAY = 4
EXIT_DIVERGED = 5
EXIT_INTERRUPTED = 130


def _seed(text: str) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _duration(text: str) -> float | str:
    if text == "course":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds or 'course', got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds or 'course', got {text!r}")
    return value


def register(subparsers) -> None:
    """Add the `run` subcommand to the `aop` command line."""
    parser = subparsers.add_parser(
        "run", help="run a scenario (a TOML file or a bundled name)",
        description="Run a scenario: the agents on their transputers closing the loop around the plant. "
                    "Prints a short summary; exit 0 when the run finished (a collision is a result), "
                    "2 for bad input.")
    parser.add_argument("scenario", nargs="?", metavar="SCENARIO",
                        help="a scenario .toml file, or a bundled name (see --list)")
    parser.add_argument("--list", action="store_true", help="print the bundled scenario names and exit")
    parser.add_argument("--terrain", metavar="CSV", help="replace the terrain by a CSV file (header x,depth) "
                                                         "or a corpus profile, corpus:NAME (aop terrain corpus)")
    parser.add_argument("--seed", type=_seed, metavar="N", help="root seed (non-negative integer)")
    parser.add_argument("--duration", type=_duration, metavar="S", help="simulated seconds to run, or 'course': "
                             "until the plant has passed the terrain's end (docs/scenarios.md)")
    parser.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE",
                        help="set a scenario key (repeatable), e.g. guidance.z0_m=8 or terrain.seed=7")
    parser.add_argument("--fault", action="append", metavar="SPEC", help="inject a fault (repeatable): kill:AGENT@T, drop:A->B:P, delay:A->B:S, "
                             "sonar:BEAM:dropout:P, sonar:BEAM:miss:P, sonar:BEAM:stuck@T (docs/faults.md)")
    parser.add_argument("--trace", metavar="OUT.jsonl", help="write the trace (JSON Lines)")
    parser.add_argument("--summary", metavar="OUT.json", help="write the summary (JSON)")
    parser.add_argument("--rerun", metavar="OUT.rrd", help="write a rerun recording (docs/recording.md)")
    parser.add_argument("--spawn", action="store_true", help="open the rerun viewer on the recording")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    # FILE.aop... | SYSTEM.toml: any agent system (docs/systems.md); --bindings serves both kinds of run
    system_cli.add_arguments(parser)
    parser.set_defaults(func=run_command)


def _output_problems(args: argparse.Namespace) -> list[str]:
    """`error: ...` lines for output paths that cannot be written, found before the run starts."""
    problems = []
    for flag in ("trace", "summary", "rerun"):
        path = getattr(args, flag)
        if path is None:
            continue
        if Path(path).is_dir():
            problems.append(f"error: --{flag} {path}: is a directory; give a file name")
        elif not Path(path).absolute().parent.is_dir():
            problems.append(f"error: --{flag} {path}: no such folder {str(Path(path).parent)!r}")
    return problems


def run_command(args: argparse.Namespace) -> int:
    """Run `aop run` with parsed `args`; returns the exit status."""
    from aop.lang.diagnostics import DiagnosticError
    from aop.plants.errors import InputError
    from aop.scenario import ScenarioError, bundled_names, load
    from aop.scenario.build import RunInputError

    if system_cli.wants_system_run(args):
        return system_cli.run_system_command(args)
    if args.list:
        for name in bundled_names():
            print(name)
        return EXIT_OK
    problems = []
    if args.spawn and args.rerun is None:
        problems.append("error: --spawn needs --rerun OUT.rrd")
    from aop.scenario.faults import FaultSpecError, parse_fault
    for spec in args.fault or ():
        try:
            parse_fault(spec)
        except FaultSpecError as error:
            problems.append(error.render())
    if args.scenario is None:
        problems.append("error: give a SCENARIO (a .toml file or a bundled name; see 'aop run --list')")
    terrain_path = _terrain_path(args.terrain, problems) if args.terrain is not None else None
    problems.extend(_output_problems(args))
    settings = _settings(args, problems)
    if problems:
        return report_errors(problems)
    try:
        scenario = load(args.scenario)
        overrides: dict[str, object] = dict(settings)
        if args.seed is not None:
            overrides["seed"] = args.seed
        if args.duration is not None:
            overrides["duration_s"] = args.duration
        if terrain_path is not None:
            overrides["terrain.csv"] = str(terrain_path.absolute())
        if overrides:
            scenario = scenario.with_overrides(overrides)
    except ScenarioError as error:
        return report_errors([p.render() for p in error.problems])
    from aop import outputs
    from aop.scenario import trust
    bindings = args.bindings or []
    problems = trust.module_name_problems(bindings)
    problems += outputs.check_distinct({f"--{flag}": getattr(args, flag) for flag in ("trace", "summary", "rerun")},
                                       outputs.inputs_of(scenario))
    if problems:
        return report_errors(problems)
    with trust.allowing(bindings):
        return _run(scenario, args, (InputError, DiagnosticError, RunInputError, ScenarioError, FaultSpecError))


def _terrain_path(terrain: str, problems: list[str]) -> Path | None:
    """The file `--terrain` names: a CSV path, or `corpus:SCALE/KIND-SEED`, one profile of the
    bundled corpus (a pattern naming several is an error: a run flies one terrain)."""
    from aop.scenario import corpus

    if corpus.is_reference(terrain):
        try:
            found = corpus.expand(terrain)
        except corpus.CorpusError as error:
            problems.append(f"error: --terrain: {error}")
            return None
        if len(found) != 1:
            problems.append(f"error: --terrain {terrain}: names {len(found)} corpus profiles; a run flies one "
                            f"(e.g. {found[0]}); aop sweep takes several")
            return None
        return corpus.resolve(found[0])
    why = why_not_a_file(terrain)
    if why is not None:
        problems.append(f"error: --terrain {terrain}: {why}")
        return None
    return Path(terrain)


# The keys that have their own flag: a --set of one of them too would be ambiguous.
_FLAG_KEYS = {"seed": "seed", "duration_s": "duration", "terrain.csv": "terrain"}


def _settings(args: argparse.Namespace, problems: list[str]) -> dict[str, object]:
    """The --set KEY=VALUE overrides, read as `aop sweep --set` reads them (aop.sweep.plan's
    parse_setting) but with exactly one value each; problems are appended as `error: ...` lines."""
    from aop.sweep.plan import SweepError, parse_setting

    settings: dict[str, object] = {}
    for text in args.settings:
        try:
            key, values = parse_setting(text)
        except SweepError as error:
            problems.extend(error.problems)
            continue
        if len(values) != 1:
            problems.append(f"error: --set {key}: aop run takes one value, got {len(values)} "
                            f"(a list is written [a, b]; several runs are 'aop sweep')")
        elif key in settings:
            problems.append(f"error: --set {key}: given twice")
        elif key in _FLAG_KEYS and getattr(args, _FLAG_KEYS[key]) is not None:
            problems.append(f"error: --set {key}: also given as --{_FLAG_KEYS[key]}; give one")
        else:
            settings[key] = values[0]
    return settings


def _run(scenario, args: argparse.Namespace, bad_input: tuple) -> int:
    from aop.lang.diagnostics import DiagnosticError
    from aop.scenario.faults import FaultSpecError
    from aop.scenario.progress import ProgressBar
    from aop.scenario.runner import RunFailure, run_scenario

    bar = ProgressBar(sys.stderr, f"{scenario.name} ") if not args.no_progress and sys.stderr.isatty() else None
    recorder = None
    if args.rerun is not None:
        from aop.viz.recording import RecordingError, RunRecorder
        try:
            recorder = RunRecorder(args.rerun)
        except RecordingError as error:
            return report_errors([f"error: {error}"])
        except OSError as error:
            return report_errors([f"error: cannot write {args.rerun}: {error.strerror or error}"])
    from aop.runtime.errors import ProcessFailed
    from aop.verify.control import Controller, ScheduleError, read_schedule, write_schedule
    controller = None
    if getattr(args, "schedule", None) or getattr(args, "save_schedule", None):
        try:            # the decisions of aop verify (docs/verification.md)
            controller = Controller(read_schedule(args.schedule) if args.schedule else ())
        except ScheduleError as error:
            return report_errors([f"error: --schedule {error}"])
    try:
        result = run_scenario(scenario, trace_path=args.trace, summary_path=args.summary, progress=bar,
                              recorder=recorder, faults=tuple(args.fault or ()), schedule=controller)
        if getattr(args, "save_schedule", None):
            write_schedule(args.save_schedule, controller.decisions, scenario.name)
    except ScheduleError as error:
        if bar:
            bar.close()
        return report_errors([f"error: --schedule {error}; no output file was written"])
    except RunFailure as error:
        if bar:
            bar.close()
        cause = getattr(error.__cause__, "original", None) if isinstance(error.__cause__, ProcessFailed) else None
        if isinstance(cause, ScheduleError):
            return report_errors([f"error: --schedule {cause}; no output file was written"])
        return report_run_failure(error)
    except KeyboardInterrupt:
        if bar:
            bar.close()
        print("error: interrupted; no output file was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as error:
        if bar:
            bar.close()
        where = error.filename or ""
        return report_errors([f"error: cannot write {where}: {error.strerror or error}"])
    except bad_input as error:
        if bar:
            bar.close()
        if isinstance(error, DiagnosticError):
            for d in error.diagnostics:
                print(d.render(), file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(error, FaultSpecError):
            return report_errors([error.render()])
        if hasattr(error, "problems"):
            return report_errors([p.render() for p in error.problems])
        if hasattr(error, "items") and not hasattr(error, "render"):
            return report_errors(str(error).splitlines())
        return report_errors([error.render()])
    if bar:
        bar.close()
    print(format_summary(result.summary))
    if args.spawn:
        from aop.viz.recording import open_viewer
        if not open_viewer(args.rerun):
            print(f"note: no display here; open the recording with: rerun {args.rerun}", file=sys.stderr)
    return EXIT_OK


def report_run_failure(error: Exception) -> int:
    """Print a failed simulation's report (a RunFailure: first line as `error:`, the rest indented,
    then that no output was written) on stderr; returns its exit status (3 deadlock, 4 runaway,
    5 diverged, 1 otherwise). Shared by vehicle and agent-system runs."""
    from aop.scenario.runner import PlantDiverged, RunawayAgent, SimulationDeadlock

    lines = error.report.splitlines()            # type: ignore[attr-defined]
    print(f"error: {lines[0]}", file=sys.stderr)
    for line in lines[1:]:
        print(f"  {line}", file=sys.stderr)
    print("error: no output file was written", file=sys.stderr)
    if isinstance(error, SimulationDeadlock):
        return EXIT_DEADLOCK
    if isinstance(error, PlantDiverged):
        return EXIT_DIVERGED
    return EXIT_RUNAWAY if isinstance(error, RunawayAgent) else EXIT_SIMULATION_FAILED


def _number(value, spec: str) -> str:
    """`value` formatted with `spec`, or "-" when the summary holds null (a non-finite metric)."""
    return "-" if value is None else format(value, spec)


def _fault_line(fault: dict) -> str:
    """`kill:mapper@5 (acted at 5.0 s; processes_killed 6)`: a fault, when it acted and its counters."""
    acted = fault.get("activated_at")
    counters = [f"{k} {v}" for k, v in fault.items()
                if k in ("lost", "delayed", "invalid", "missed", "stuck_pings", "processes_killed")]
    when = "never acted" if acted is None else f"acted at {_number(acted, '.1f')} s"
    return f"{fault['spec']} ({'; '.join([when, *counters])})"


def format_summary(summary: dict) -> str:
    """A few aligned lines for a person: outcome, surfacing, clearance, altitude, pitch, course,
    fluttering, states, faults, messages."""
    n = summary
    if n["collided"]:
        outcome = f"COLLIDED at t = {_number(n['collision_time_s'], '.1f')} s"
    else:
        outcome = "no collision"
    if n.get("surfaced"):
        surface = f"SURFACED: {_number(n['surface_time_s'], '.1f')} s at the sea surface"
    else:
        surface = "never surfaced"
    percentiles = [n.get(f"altitude_p{p}_m") for p in ("05", "50", "95")]
    spread = "no sample in water" if percentiles[0] is None else \
        "p05 / p50 / p95 " + " / ".join(_number(v, ".2f") for v in percentiles) + " m in water"
    course = "-" if n.get("course_fraction") is None else \
        f"{100 * n['course_fraction']:.0f} % of the terrain's length flown"
    states = ", ".join(f"{k} {_number(v, '.1f')} s" for k, v in n["state_time_s"].items()) or "-"
    faults = [_fault_line(f) for f in n.get("faults") or ()]
    rows = [
        ("scenario", f"{n['scenario']} (seed {n['seed']})"),
        ("outcome", f"{outcome} after {_number(n['sim_time_s'], '.1f')} s, "
                    f"{_number(n['distance_m'], '.1f')} m travelled"),
        ("surface", surface),
        ("min clearance", f"{_number(n['min_clearance_m'], '.2f')} m"
                          + (f" (hull radius {_number(n['hull_radius_m'], '.2f')} m)" if "hull_radius_m" in n else "")),
        ("mean altitude", f"{_number(n['mean_altitude_m'], '.2f')} m "
                          f"(rms error {_number(n['altitude_rms_error_m'], '.2f')} m)"),
        ("altitude", spread),
        ("max pitch", f"{_number(n.get('max_pitch_deg'), '.1f')} deg"),
        ("course", course),
        ("pitch reversals", str(n["pitch_reversals"])),
        ("time per state", states),
        ("faults", faults[0] if faults else "none"),
        *(("", line) for line in faults[1:]),
        ("messages", f"{n['messages']} ({n['deadline_misses']} deadline misses)"),
        ("realtime factor", f"{_number(n['realtime_factor'], '.0f')}x ({_number(n['wall_time_s'], '.2f')} s wall)"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
