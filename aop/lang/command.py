"""`aop check FILE.aop...`: parse and check agent programs together, report every diagnostic."""

from __future__ import annotations

import argparse
import os
import stat
import sys

from aop.input_files import DEFAULT_INPUT_LIMIT_BYTES

from .checker import check_files

EXIT_CLEAN = 0
EXIT_DIAGNOSTICS = 2


def register(subparsers) -> None:
    """Add the `check` subcommand to the `aop` command line."""
    parser = subparsers.add_parser(
        "check", help="check .aop agent programs",
        description="Parse and check agent programs together (agents may name each other across "
                    "files). Diagnostics go to stderr; exit 0 when there is no error, 2 otherwise.")
    parser.add_argument("files", nargs="+", metavar="FILE.aop", help="programs to check together")
    parser.add_argument("--strict", action="store_true", help="treat warnings as errors (exit 2)")
    parser.set_defaults(func=run_check)


def unreadable_inputs(paths: list[str]) -> list[str]:
    """`path: error: ...` for each file that must not be read: a device (/dev/zero reads for ever), a
    FIFO (its open blocks), a file over DEFAULT_INPUT_LIMIT_BYTES. Found with stat, nothing opened."""
    problems = []
    for path in paths:
        try:
            info = os.stat(path)
        except OSError:
            continue                                # the parser reports a missing file itself
        if stat.S_ISDIR(info.st_mode):
            continue
        if not stat.S_ISREG(info.st_mode):
            problems.append(f"{path}: error: not a regular file (a device, FIFO or socket); give an .aop file")
        elif info.st_size > DEFAULT_INPUT_LIMIT_BYTES:
            problems.append(f"{path}: error: too large: {info.st_size} bytes, more than the limit of "
                            f"{DEFAULT_INPUT_LIMIT_BYTES} bytes")
    return problems


def run_check(args: argparse.Namespace) -> int:
    """Check `args.files`; print diagnostics and a count to stderr; return the exit status."""
    refused = unreadable_inputs(args.files)
    if refused:
        for line in refused:
            print(line, file=sys.stderr)
        return EXIT_DIAGNOSTICS
    _, diagnostics = check_files(args.files)
    for d in diagnostics:
        print(d.render(), file=sys.stderr)
    errors = sum(d.is_error for d in diagnostics)
    warnings = len(diagnostics) - errors
    if diagnostics:
        print(f"{errors} error{'s' * (errors != 1)} and {warnings} warning{'s' * (warnings != 1)} "
              f"in {len(args.files)} file{'s' * (len(args.files) != 1)}", file=sys.stderr)
    failed = errors > 0 or (args.strict and warnings > 0)
    return EXIT_DIAGNOSTICS if failed else EXIT_CLEAN
