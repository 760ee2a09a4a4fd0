"""The `aop` command line: a dispatcher over subcommands.

    aop check FILE.aop...      check agent programs (exit 0 when clean, 2 with errors)

Subcommands live in small modules. `check` is `aop.lang.command`; any other module named
`aop/cli_<name>.py` is found automatically and must define

    def register(subparsers) -> None:
        parser = subparsers.add_parser("<name>", help="...")
        parser.add_argument(...)
        parser.set_defaults(func=<function taking the parsed args and returning an exit status>)

Usage errors print one `error: ...` line on stderr and exit 2; no command prints a traceback for
bad input.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

import aop

BUILTIN_COMMAND_MODULES = ("aop.lang.command",)
USAGE_ERROR = 2


class UsageError(Exception):
    """Bad command-line usage; the message is shown as `error: message`."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that reports usage errors by raising instead of printing usage and exiting."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(message)


def command_modules() -> list[str]:
    """The modules that register subcommands: the built-in ones, then `aop.cli_*` in name order."""
    found = sorted(m.name for m in pkgutil.iter_modules(aop.__path__, "aop.")
                   if m.name.startswith("aop.cli_"))
    return list(BUILTIN_COMMAND_MODULES) + found


def report_errors(lines: Sequence[str]) -> int:
    """Print each problem as one `error: ...` line on stderr (located lines as they are); returns 2."""
    for line in lines:
        print(line if line.startswith("error: ") or ": error: " in line else f"error: {line}", file=sys.stderr)
    return USAGE_ERROR


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = _Parser(prog="aop", description="Agent-oriented programs on a simulated transputer "
                                             "network.")
    parser.add_argument("--version", action="version", version=f"aop {aop.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in command_modules():
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run `aop` with `argv` (default: the process arguments); returns the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(args_list)
        if getattr(args, "func", None) is None:
            choices = ", ".join(sorted(parser._subparsers._group_actions[0].choices))  # type: ignore[union-attr]
            raise UsageError(f"missing command (choose from {choices}); try 'aop --help'")
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    from aop.signals import terminating_as_interrupt
    from aop.terminal import SafeStream, quiet_broken_pipe

    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = SafeStream(out), SafeStream(err)   # show a scenario's escapes, never obey them
    try:
        with terminating_as_interrupt() as received:
            status = int(args.func(args))
            sys.stdout.flush()                  # a closed pipe shows here, not at the interpreter's exit
    except BrokenPipeError:                     # `aop ... | head`: end quietly, as Unix tools do
        return quiet_broken_pipe()
    finally:
        sys.stdout, sys.stderr = out, err
    return 128 + received.signum if received.signum is not None else status


def run_main(argv: Sequence[str] | None = None) -> int:
    """`aop-run ARGS` is `aop run ARGS`."""
    return main(["run", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
