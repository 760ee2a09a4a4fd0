"""`aop sweep SCENARIO`: many runs of a scenario — settings × seeds × terrains — one row each.

    aop sweep SCENARIO --seeds A-B [--set KEY=V1,V2,...]... [--terrain CSV|GLOB|corpus:PATTERN...]...
              [--duration S|course] [--executor local|dask] [--scheduler ADDRESS] [--workers N]
              --out RESULTS.csv|.parquet [--no-progress] [--table] [--plot OUT.png]

Exit status 0 when the sweep finished (failed runs are rows of the results, with their error), 2 for
bad input with one `error: ...` line per problem on stderr — found before any run starts, leaving no
output file —, 130 when interrupted (Ctrl-C). docs/sweeps.md describes the rows and the executors.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from aop.cli import report_errors

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
MAX_FAILURE_NOTES = 5


def register(subparsers) -> None:
    """Add the `sweep` subcommand to the `aop` command line."""
    parser = subparsers.add_parser(
        "sweep", help="run a scenario over settings x seeds x terrains, one results row per run",
        description="Run a scenario for every combination of --set values, seeds and terrains, on this "
                    "machine's cores or a Dask cluster, and write one row per run (CSV or Parquet). "
                    "Exit 0 when the sweep finished (a failed run is a row with its error), 2 for bad input.")
    parser.add_argument("scenario", metavar="SCENARIO", help="a scenario .toml file, or a bundled name")
    parser.add_argument("--seeds", required=True, metavar="A-B", help="the seeds A to B inclusive (or one seed N)")
    parser.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=V1,V2,...",
                        help="a scenario key and the values to sweep (TOML values; repeat for a product)")
    parser.add_argument("--terrain", action="append", nargs="+", default=[], dest="terrains",
                        metavar="CSV", help="terrain CSVs to run on (header x,depth): files, glob patterns "
                                            "('beds/*.csv') or corpus:vehicle, corpus:tank, "
                                            "corpus:vehicle/steep-* (the bundled corpus)")
    parser.add_argument("--duration", metavar="S|course",
                        help="simulated seconds of every run (the scenario's duration_s), or 'course'")
    parser.add_argument("--executor", default="local", metavar="local|dask",
                        help="local: a process pool on this machine (default); dask: a Dask cluster")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="the Dask scheduler to use (default: start a LocalCluster)")
    parser.add_argument("--workers", metavar="N", help="worker processes (default: the machine's cores)")
    parser.add_argument("--out", required=True, metavar="RESULTS.csv|.parquet", help="the results file")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--table", action="store_true", help="print the metrics by setting (mean ± std)")
    parser.add_argument("--plot", metavar="OUT.png", help="draw the metrics by setting to a PNG")
    from aop.scenario import trust
    trust.add_arguments(parser)
    parser.set_defaults(func=sweep_command)


def parse_arguments(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """The sweep's inputs from the parsed flags, and every problem with them (`error: ...` lines)."""
    from aop.sweep.executors import check_executor
    from aop.sweep.plan import SweepError, parse_seed_range, parse_setting
    from aop.sweep.results import check_output_path

    problems: list[str] = []
    inputs: dict = {"seeds": [], "settings": {}, "workers": None}
    try:
        inputs["seeds"] = parse_seed_range(args.seeds)
    except SweepError as error:
        problems.extend(error.problems)
    for text in args.settings:
        try:
            key, values = parse_setting(text)
        except SweepError as error:
            problems.extend(error.problems)
            continue
        if key in inputs["settings"]:
            problems.append(f"error: --set {key}: given twice; list all its values in one --set")
        inputs["settings"][key] = values
    if args.workers is not None:
        try:
            inputs["workers"] = int(args.workers, 10)
        except ValueError:
            inputs["workers"] = args.workers   # check_executor reports it
    inputs["duration"] = None
    if args.duration is not None:
        inputs["duration"] = parse_duration(args.duration)
        if inputs["duration"] is None:
            problems.append(f"error: --duration: expected a positive number of seconds or 'course', "
                            f"got {args.duration!r}")
        if "duration_s" in inputs["settings"]:
            problems.append("error: --duration and --set duration_s: give one of them")
    problems.extend(check_executor(args.executor, args.scheduler, inputs["workers"]))
    problems.extend(check_output_path(args.out))
    if args.plot is not None:
        if Path(args.plot).suffix.lower() != ".png":
            problems.append(f"error: --plot {args.plot}: the plot is a PNG; give a .png file")
        else:
            try:
                import matplotlib  # noqa: F401
            except ImportError:
                problems.append("error: --plot needs matplotlib: pip install 'aop[figures]'")
    return inputs, problems


def parse_duration(text: str) -> float | str | None:
    """`--duration`'s value: a positive finite number of seconds, or "course" (run until the course
    is flown; the scenario validates it); None when it is neither."""
    if text.strip() == "course":
        return "course"
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) and value > 0 else None


def sweep_command(args: argparse.Namespace) -> int:
    """Run `aop sweep` with parsed `args`; returns the exit status."""
    from aop import outputs
    from aop.scenario import ScenarioError, load, trust
    from aop.sweep.plan import SweepError, plan

    from aop.system_cli import not_a_vehicle_scenario
    if (wrong := not_a_vehicle_scenario(args.scenario, "sweep")) is not None:
        return report_errors([wrong])
    inputs, problems = parse_arguments(args)
    try:   # the flags' problems and the plan's are reported together
        scenario = load(args.scenario)
        if inputs["duration"] is not None:
            scenario = scenario.with_overrides({"duration_s": inputs["duration"]})
        terrains = [name for group in args.terrains for name in group]
        with trust.allowing(args.bindings):   # the runs carry what is allowed to their workers
            specs = plan(scenario, seeds=inputs["seeds"] or [scenario.seed], settings=inputs["settings"],
                         terrains=terrains or None)
    except ScenarioError as error:
        return report_errors(problems + [p.render() for p in error.problems])
    except SweepError as error:
        return report_errors(list(dict.fromkeys(problems + error.problems)))
    problems.extend(outputs.check_distinct({"--out": args.out, "--plot": args.plot},
                                           [*outputs.inputs_of(scenario),
                                            *{spec.terrain_path for spec in specs if spec.terrain_path}]))
    if problems:
        return report_errors(list(dict.fromkeys(problems)))
    return _sweep(specs, args, inputs["workers"])


def _sweep(specs, args: argparse.Namespace, workers: int | None) -> int:
    from aop.sweep.executors import run
    from aop.sweep.plan import SweepError
    from aop.sweep.progress import SweepProgress
    from aop.sweep.results import AtomicOutput, write_to
    from aop.sweep.table import format_table, summary_table

    outputs: list[AtomicOutput] = []
    bar = None
    try:
        try:   # create the outputs' temporary files now: an unwritable path fails before any run
            results_file = AtomicOutput(args.out)
            outputs.append(results_file)
            plot_file = AtomicOutput(args.plot) if args.plot is not None else None
            if plot_file is not None:
                outputs.append(plot_file)
        except OSError as error:
            return report_errors([f"error: cannot write {error.filename}: {error.strerror or error}"])
        if not args.no_progress and sys.stderr.isatty():
            bar = SweepProgress(sys.stderr, f"{specs[0].name} ")
        try:
            rows = run(specs, args.executor, scheduler=args.scheduler, workers=workers, progress=bar)
        except SweepError as error:
            if bar:
                bar.close()
            return report_errors(error.problems)
        if bar:
            bar.close()
        table = summary_table(rows)
        try:                            # both files written, then both moved into place: all or none
            write_to(rows, results_file, commit=False)
            if plot_file is not None:
                from aop.sweep.plot import draw_to
                draw_to(table, plot_file, title=f"{specs[0].name}: mean ± std over seeds and terrains",
                        commit=False)
            for output in outputs:
                output.commit()
        except OSError as error:        # a full disk: named, and no temporary left (finally below)
            return report_errors([f"error: cannot write {error.filename}: {error.strerror or error}"])
    except KeyboardInterrupt:
        if bar:
            bar.close()
        print("error: interrupted; no output file was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        for output in outputs:
            output.discard()
    _report(rows, args)
    if args.table:
        print(format_table(table))
    return EXIT_OK


def _report(rows: list[dict], args: argparse.Namespace) -> None:
    """One line for the results on stdout; the first distinct errors of failed runs on stderr."""
    failed = [row for row in rows if row["status"] != "ok"]
    outputs = args.out if args.plot is None else f"{args.out}, {args.plot}"
    print(f"{len(rows)} runs, {len(failed)} failed: {outputs}")
    errors = list(dict.fromkeys(row["error"] for row in failed))
    for error in errors[:MAX_FAILURE_NOTES]:
        runs = [str(row["run"]) for row in failed if row["error"] == error]
        print(f"note: run{'s' if len(runs) > 1 else ''} {', '.join(runs)} failed: {error}", file=sys.stderr)
    if len(errors) > MAX_FAILURE_NOTES:
        print(f"note: {len(errors) - MAX_FAILURE_NOTES} more distinct errors; see the error column",
              file=sys.stderr)
