"""`aop inspect TRACE.jsonl [--agent NAME] [--at T] [--json]`: an agent's mind at a time of a run.

Rebuilds, from a recorded trace, what the agent believed (with the time and source of each belief),
the commitments it held (with their due times when traced) and, when the run traced `mind`
snapshots (`aop run --minds`), its capabilities — see aop/inspection.py. Without --agent, every
agent of the trace; without --at, the end of the trace. Exit 0, or 2 with `error:` lines for a
trace that cannot be read, an unknown agent or a bad time.
"""

from __future__ import annotations

import argparse
import json

from aop.cli import report_errors

EXIT_OK = 0


def register(subparsers) -> None:
    """Add the `inspect` subcommand to the `aop` command line."""
    parser = subparsers.add_parser(
        "inspect", help="an agent's beliefs, commitments and capabilities at a time of a recorded run",
        description="Rebuild an agent's mental state at a time from a run's trace (aop run --trace): "
                    "beliefs with their times and sources, the commitments held with their due times, "
                    "and the capabilities when the run traced mind snapshots (aop run --minds).")
    parser.add_argument("trace", metavar="TRACE.jsonl", help="a trace written by aop run --trace")
    parser.add_argument("--agent", action="append", metavar="NAME",
                        help="the agent to show (repeatable; default: every agent of the trace)")
    parser.add_argument("--at", metavar="T", help="the time: seconds, or \"2 min\" (default: the end of the trace)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.set_defaults(func=inspect_command)


def inspect_command(args: argparse.Namespace) -> int:
    """Run `aop inspect` with parsed `args`; returns the exit status."""
    from aop.inspection import InspectError, agents_in, mind_at, read_trace
    from aop.system_cli import time_flag

    at = None
    if args.at is not None:
        at = time_flag(args.at)
        if at is None or at < 0:
            return report_errors([f"error: --at {args.at}: expected a time >= 0 (seconds, or \"2 min\")"])
    try:
        events = read_trace(args.trace)
        names = args.agent or agents_in(events)
        if not names:
            return report_errors([f"error: {args.trace}: the trace has no agent events"])
        minds = [mind_at(events, name, at) for name in names]
    except InspectError as error:
        return report_errors(error.problems)
    if args.json:
        out = [m.as_dict() for m in minds]
        print(json.dumps(out[0] if args.agent and len(out) == 1 else out, sort_keys=True, indent=2))
    else:
        print("\n\n".join(m.text() for m in minds))
    return EXIT_OK
