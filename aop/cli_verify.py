"""`aop verify SYSTEM [--properties P] [--until T] [--max-runs N] [--no-reduction] [--counterexample PREFIX]`:
explore the schedules of an agent system and check its properties on every run (docs/verification.md).

Exit status: 0 every schedule up to the horizon satisfies the properties; 1 a property is violated
(the shortest counterexample found is reported, and written with --counterexample); 2 bad input;
3 the search was cut by --max-runs before it covered every schedule, with no violation found;
130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from aop.cli import report_errors

EXIT_VERIFIED = 0
EXIT_VIOLATED = 1
EXIT_BAD_INPUT = 2
EXIT_INCOMPLETE = 3
EXIT_INTERRUPTED = 130


def register(subparsers) -> None:
    parser = subparsers.add_parser("verify", help="explore every schedule of an agent system and check properties",
                                   description="Explore the schedules of an agent system (a system TOML or "
                                               ".aop files) by stateless re-execution and check properties "
                                               "on every run: no deadlock, no runaway, and those of "
                                               "--properties. docs/verification.md")
    parser.add_argument("files", nargs="+", metavar="SYSTEM",
                        help="a system scenario TOML, .aop programs, or a vehicle scenario (a TOML or a "
                             "bundled name)")
    parser.add_argument("--fault", action="append", metavar="SPEC",
                        help="vehicle scenarios: inject a fault (as aop run --fault); a drop fault's "
                             "loss of each message is a choice the search explores")
    parser.add_argument("--properties", "--props", metavar="FILE.props",
                        help="the properties to check (never/always/respond lines)")
    parser.add_argument("--until", metavar="T", help="explore up to this virtual time (default: the duration)")
    parser.add_argument("--max-runs", type=int, metavar="N", help="stop after N runs (the result is then incomplete)")
    parser.add_argument("--no-reduction", action="store_true",
                        help="explore every interleaving: no partial-order reduction, no state pruning "
                             "(the same as --reduction none)")
    parser.add_argument("--reduction", choices=("static", "dpor", "none"), default="static",
                        help="static: footprints by process role and pruning of states seen before "
                             "(default); dpor: dynamic partial-order reduction with sleep sets; none")
    parser.add_argument("--counterexample", metavar="PREFIX",
                        help="on a violation, write PREFIX.schedule.json and PREFIX.jsonl (its trace)")
    parser.add_argument("--rerun", metavar="OUT.rrd",
                        help="vehicle scenarios: with --counterexample, also a rerun recording of it")
    parser.add_argument("--json", metavar="OUT.json", help="write the search's report as JSON")
    parser.add_argument("--executor", choices=("local", "dask"), default="local",
                        help="local: this process; dask: the static search's open subtrees on Dask workers")
    parser.add_argument("--workers", type=int, metavar="N", help="--executor dask: a LocalCluster of N "
                                                                "processes (default 2)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="--executor dask: an existing cluster's "
                                                               "scheduler (tcp://host:8786)")
    parser.add_argument("--bindings", action="append", metavar="MODULE_OR_FILE.py",
                        help="a Python module or .py file binding primitive actions (its code runs)")
    parser.add_argument("--seed", type=int, metavar="N", help="root seed")
    parser.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    parser.set_defaults(func=verify_command)


def _load(args: argparse.Namespace) -> tuple[object | None, list[str]]:
    from aop.scenario.system_schema import from_programs, is_system_scenario, load_system
    from aop.scenario.validation import ScenarioError
    from aop.system_cli import _bindings

    from aop.scenario import bundled_names

    if len(args.files) == 1 and not args.files[0].endswith(".aop") and (
            args.files[0] in bundled_names() or Path(args.files[0]).is_file()
            and not is_system_scenario(args.files[0])):
        return _load_vehicle(args)
    if args.fault:
        return None, ["error: --fault applies to a vehicle scenario (agent systems have no fault injection)"]
    problems = [f"error: {f}: no such file" for f in args.files if not Path(f).is_file()]
    extra, more = _bindings(args.bindings)
    problems.extend(more)
    tomls = [f for f in args.files if not f.endswith(".aop")]
    if tomls and len(args.files) > 1:
        problems.append("error: give one scenario TOML (a system or a vehicle) or .aop files, not both")
    if problems:
        return None, problems
    try:
        if tomls:
            return load_system(tomls[0]).with_overrides(duration=None, seed=args.seed, bindings=extra), []
        return from_programs(args.files, duration=None, seed=args.seed or 0, bindings=extra), []
    except ScenarioError as error:
        return None, [p.render() for p in error.problems]


def _properties(args: argparse.Namespace, scenario: object) -> list:
    """The properties to check: the --properties file's, then the programs' own properties: sections
    (checked the same way; one written in both is checked once). DiagnosticError when bad."""
    from aop.lang import check_files
    from aop.lang.diagnostics import DiagnosticError
    from aop.verify.properties import check_agents, load_properties, program_properties

    properties = load_properties(args.properties) if args.properties else []
    vehicle = hasattr(scenario, "duration_s")
    paths = ([str(a.program) for a in scenario.agents.values()] if vehicle
             else [str(p) for p in scenario.programs])
    programs, diagnostics = check_files(list(dict.fromkeys(paths)))
    errors = [d for d in diagnostics if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    if args.properties:
        names = [a.name for p in programs for a in p.agents]
        text = Path(args.properties).read_text(encoding="utf-8")
        check_agents(properties, names, args.properties, text.split("\n"),
                     receivers=("plant",) if vehicle else ())
    seen = {p.describe() for p in properties}
    return properties + [p for p in program_properties(programs) if p.describe() not in seen]


def load_search(args: argparse.Namespace) -> tuple[object, list]:
    """The scenario and the properties of a search, as `aop verify` loads them (its workers too).
    Raises ValueError with the `error:` lines, or the loaders' own bad-input errors."""
    scenario, problems = _load(args)
    if problems:
        raise ValueError("\n".join(problems))
    return scenario, _properties(args, scenario)


def _load_vehicle(args: argparse.Namespace) -> tuple[object | None, list[str]]:
    """A vehicle scenario (a TOML or a bundled name), its --fault specs checked."""
    from aop.scenario import ScenarioError, load
    from aop.scenario.faults import FaultSpecError, check_faults

    if args.bindings:
        return None, ["error: --bindings applies to agent systems; a vehicle scenario names its agents' modules"]
    try:
        scenario = load(args.files[0])
        if args.seed is not None:
            scenario = scenario.with_overrides({"seed": args.seed})
        check_faults(scenario, tuple(args.fault or ()))
    except ScenarioError as error:
        return None, [p.render() for p in error.problems]
    except FaultSpecError as error:
        return None, [error.render()]
    return scenario, []


def verify_command(args: argparse.Namespace) -> int:
    from aop.lang.diagnostics import DiagnosticError
    from aop.scenario.system_schema import parse_time
    from aop.scenario.validation import ScenarioError
    from aop.system_bindings import BindingsError
    from aop.plants.errors import InputError
    from aop.scenario.build import RunInputError
    from aop.scenario.faults import FaultSpecError
    from aop.system_run import SystemInputError
    from aop.verify.explore import Explorer
    from aop.verify.properties import check_agents, load_properties, program_properties

    _progress.last = -10.0                    # type: ignore[attr-defined]
    problems = []
    if args.executor == "dask":
        if args.reduction == "dpor" and not args.no_reduction:
            problems.append("error: --executor dask splits the static search; --reduction dpor runs on this "
                            "machine (its backtrack sets are learnt across subtrees)")
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            problems.append("error: --executor dask needs the dask extra: pip install 'aop[dask]'")
    if args.workers is not None and args.workers < 1:
        problems.append("error: --workers must be at least 1")
    if args.scheduler is not None and args.executor != "dask":
        problems.append("error: --scheduler needs --executor dask")
    until = None
    if args.until is not None:
        value = args.until
        try:
            value = float(value)
        except ValueError:
            pass
        until = parse_time(value)
        if until is None or until <= 0:
            problems.append(f"error: --until {args.until}: expected a positive time (seconds, or \"2 min\")")
    if args.max_runs is not None and args.max_runs < 1:
        problems.append("error: --max-runs must be at least 1")
    if args.rerun and not args.counterexample:
        problems.append("error: --rerun records the counterexample: give --counterexample PREFIX too")
    if problems:
        return report_errors(problems)
    scenario, problems = _load(args)
    if not problems and args.rerun and not hasattr(scenario, "duration_s"):
        problems.append("error: --rerun records a vehicle scenario's run; an agent system's counterexample "
                        "is its trace (aop inspect)")
    if problems:
        return report_errors(problems)
    try:
        properties = _properties(args, scenario)
        explorer = Explorer(scenario, properties, until=until, max_runs=args.max_runs,
                            reduction=not args.no_reduction and args.reduction != "none",
                            dpor=args.reduction == "dpor" and not args.no_reduction,
                            faults=tuple(args.fault or ()),
                            progress=None if args.no_progress else _progress)
        outputs = _open_outputs(args)
        try:
            if args.executor == "dask":
                from aop.verify.distributed import SearchSpec, explore_on_dask
                spec = SearchSpec(tuple(args.files), args.seed, tuple(args.bindings or ()), tuple(args.fault or ()),
                                  args.properties, until, explorer.por, explorer.hashing)
                report = explore_on_dask(spec, explorer, args.workers or 2, args.scheduler)
            else:
                report = explorer.explore()
            if not args.no_progress and sys.stderr.isatty():
                print(file=sys.stderr)
            status = _finish(args, explorer, report, outputs)
        finally:
            for out in outputs.values():
                out.discard()
        return status
    except DiagnosticError as error:
        for d in error.diagnostics:
            print(d.render(), file=sys.stderr)
        return EXIT_BAD_INPUT
    except ScenarioError as error:
        return report_errors([p.render() for p in error.problems])
    except (BindingsError, SystemInputError) as error:
        return report_errors(error.problems)
    except (InputError, RunInputError, FaultSpecError) as error:     # a vehicle scenario's bad input
        if hasattr(error, "problems"):
            return report_errors([p.render() for p in error.problems])
        return report_errors([error.render()])
    except OSError as error:
        return report_errors([f"error: cannot write {error.filename or ''}: {error.strerror or error}"])
    except KeyboardInterrupt:
        print("error: interrupted; no output file was written", file=sys.stderr)
        return EXIT_INTERRUPTED


def _open_outputs(args: argparse.Namespace) -> dict:
    """The output files, created at once (an unwritable one fails before the search) and renamed into
    place only when written."""
    from aop.outputs import AtomicFile

    outputs: dict = {}
    try:
        if args.counterexample:
            outputs["schedule"] = AtomicFile(f"{args.counterexample}.schedule.json")
            outputs["trace"] = AtomicFile(f"{args.counterexample}.jsonl")
        if args.json:
            outputs["json"] = AtomicFile(args.json)
    except OSError:
        for out in outputs.values():
            out.discard()
        raise
    return outputs


def _progress(report) -> None:
    """A progress line on stderr: rewritten in place on a terminal, one line every few seconds otherwise."""
    line = (f"verify {report.system}: {report.runs} runs, {report.pruned} pruned, {report.states} states, "
            f"depth {report.max_depth}, {report.violations} violating, {report.wall_s:.1f} s")
    if sys.stderr.isatty():
        print(f"\r{line}", end="", file=sys.stderr, flush=True)
    elif report.wall_s - getattr(_progress, "last", -10.0) >= 5.0:
        _progress.last = report.wall_s        # type: ignore[attr-defined]
        print(line, file=sys.stderr, flush=True)


def _finish(args: argparse.Namespace, explorer, report, outputs: dict) -> int:
    from aop.verify.control import schedule_json

    cx = report.counterexample
    how = ("with dynamic partial-order reduction and sleep sets" if report.dpor
           else "with reduction" if report.reduction else "without reduction")
    cut = (f"{report.pruned} stopped with every ready process asleep" if report.dpor else
           f"{report.pruned} pruned at a state seen before, {report.states} states hashed")
    print(f"explored {report.runs} runs ({cut}), {report.decisions} decisions, deepest {report.max_depth}, "
          f"up to t={report.horizon_s:g} s, {how}, in {report.wall_s:.2f} s")
    checked = ["no deadlock", "no runaway"] + [p for p in report.properties if p not in ("no deadlock", "no runaway")]
    print("properties: " + "; ".join(checked))
    if cx is not None:
        print(f"VIOLATED: {cx.violation.message}")
        print(f"counterexample: {len(cx.decisions)} decisions ({sum(1 for d in cx.decisions if d.pick)} not the "
              f"first option), {report.violations} violating runs found")
        if "schedule" in outputs:
            recorder = None
            if args.rerun:
                from aop.viz.recording import RunRecorder
                recorder = RunRecorder(args.rerun)
            try:
                replay = explorer.run_once([d.pick for d in cx.decisions], trace_stream=outputs["trace"].file,
                                           stop_on_violation=False, prune=False, recorder=recorder)
            except BaseException:
                if recorder is not None:
                    recorder.abort()
                raise
            if recorder is not None:
                recorder.close()
            outputs["schedule"].file.write((json.dumps(schedule_json(replay.decisions, report.system), indent=1)
                                            + "\n").encode("utf-8"))
            outputs["schedule"].commit()
            outputs["trace"].commit()
            if args.rerun:
                print(f"wrote {args.rerun}: a rerun recording of the counterexample")
            print(f"wrote {args.counterexample}.schedule.json and {args.counterexample}.jsonl; replay with "
                  f"aop run {' '.join(args.files)} --schedule {args.counterexample}.schedule.json "
                  f"--duration {report.horizon_s:g}" + "".join(f" --fault '{f}'" for f in args.fault or ()))
        status = EXIT_VIOLATED
    elif not report.complete:
        print(f"INCOMPLETE: --max-runs {args.max_runs} reached before every schedule was explored; "
              "no violation found so far")
        status = EXIT_INCOMPLETE
    else:
        print(f"VERIFIED: every schedule up to t={report.horizon_s:g} s satisfies the properties")
        status = EXIT_VERIFIED
    if "json" in outputs:
        outputs["json"].file.write((json.dumps(report.summary(), indent=2) + "\n").encode("utf-8"))
        outputs["json"].commit()
    return status
