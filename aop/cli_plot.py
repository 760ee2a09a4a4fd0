"""`aop plot TRACE.jsonl`: draw the paper's kinds of figure from a run's trace, as PNG.

    aop plot TRACE.jsonl [--summary S.json] --out DIR|FILE.png [--kind trajectory|pitch|ranges|state|all]

`--out DIR` writes `DIR/<trace stem>-<kind>.png` for each kind; `--out FILE.png` writes one figure
(one `--kind`). `--kind` may be repeated (default: all). Bad input (a missing file, a file that is
not a trace, a trace without sample events, a bad summary) prints `error: ...` and exits 2, and no
PNG is written. docs/recording.md describes the figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def register(subparsers) -> None:
    """Add the `plot` subcommand to the `aop` command line."""
    from aop.viz.plots import KINDS

    parser = subparsers.add_parser(
        "plot", help="draw figures of a run from its trace (PNG)",
        description="Draw the paper's figures (trajectory over the terrain, pitch, slant ranges, "
                    "maneuver state) from the trace of `aop run --trace`.")
    parser.add_argument("trace", metavar="TRACE.jsonl", help="the trace of a run (aop run --trace)")
    parser.add_argument("--summary", metavar="S.json", help="the run's summary (aop run --summary): "
                                                            "title and figures on the plots")
    parser.add_argument("--out", metavar="DIR|FILE.png", required=True,
                        help="a folder for one PNG per kind, or a .png file for a single kind")
    parser.add_argument("--kind", action="append", choices=(*KINDS, "all"), metavar="KIND",
                        help=f"figure to draw: {', '.join(KINDS)} or all (default; may be repeated)")
    parser.set_defaults(func=plot_command)


def plot_command(args: argparse.Namespace) -> int:
    """Run `aop plot` with parsed `args`; returns the exit status."""
    import matplotlib
    matplotlib.use("Agg")                       # files only: never open a window
    from aop.viz.plots import PlotInputError, expand_kinds, load_run, load_summary, output_paths, write_figures

    from aop import outputs

    kinds = expand_kinds(args.kind or ["all"])
    try:
        paths = output_paths(args.out, kinds, Path(args.trace).stem or "run")
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    # A figure never replaces a device or FIFO, nor the trace or summary it is drawn from.
    problems = outputs.check_distinct([("--out", path) for path in paths.values()], [args.trace, args.summary])
    if problems:
        for line in problems:
            print(line, file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        run = load_run(args.trace)
        summary = load_summary(args.summary) if args.summary else None
        paths = write_figures(run, args.out, kinds, summary)
    except PlotInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:
        print(f"error: cannot write {error.filename or args.out}: {error.strerror or error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for path in paths:
        print(path)
    return EXIT_OK
