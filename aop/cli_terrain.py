"""`aop terrain`: make a bed profile of a terrain kind, describe the kinds, list the bundled corpus.

    aop terrain make KIND --seed N --out F.csv [--set PARAM=VALUE]...
    aop terrain kinds [KIND]
    aop terrain corpus [PATTERN]

`make` writes the profile as a terrain CSV (`x,depth`, metres, depth positive down) atomically: bad
input — an unknown kind or parameter, a bad value, a flag missing — is one `error: ...` line per
problem, exit 2, and no file. docs/terrain.md describes the kinds, their parameters and the corpus.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from aop.cli import report_errors

EXIT_OK = 0


def register(subparsers) -> None:
    """Add the `terrain` subcommand (with make, kinds, corpus) to the `aop` command line."""
    parser = subparsers.add_parser(
        "terrain", help="make a terrain CSV of a kind (ridge field, canyon, ...); list kinds and the corpus",
        description="Terrain kinds and the bundled terrain corpus (docs/terrain.md).")
    parser.set_defaults(func=_missing)
    commands = parser.add_subparsers(dest="terrain_command", metavar="make|kinds|corpus",
                                     parser_class=type(parser))
    make = commands.add_parser("make", help="write a profile of a terrain kind to a CSV file",
                               description="Draw a bed profile of KIND with seed N and write it as a "
                                           "terrain CSV (header x,depth). Exit 2 for bad input, writing nothing.")
    make.add_argument("kind", metavar="KIND", help="a terrain kind (see 'aop terrain kinds')")
    make.add_argument("--seed", required=True, metavar="N", help="the generator's seed (an integer >= 0)")
    make.add_argument("--out", required=True, metavar="F.csv", help="the CSV file to write")
    make.add_argument("--set", action="append", default=[], dest="settings", metavar="PARAM=VALUE",
                      help="a parameter of the kind (MIN,MAX for a range, true/false for a flag); repeat")
    make.set_defaults(func=make_command)
    kinds = commands.add_parser("kinds", help="list the terrain kinds, or describe one",
                                description="List the terrain kinds, or show one kind's parameters.")
    kinds.add_argument("kind", nargs="?", metavar="KIND", help="the kind to describe")
    kinds.set_defaults(func=kinds_command)
    corpus = commands.add_parser("corpus", help="list the bundled corpus's profiles",
                                 description="List the profiles of the bundled terrain corpus "
                                             "(a sweep runs them with --terrain corpus:PATTERN).")
    corpus.add_argument("pattern", nargs="?", default="", metavar="PATTERN",
                        help="vehicle, tank, or a pattern such as 'vehicle/steep-*' (default: all)")
    corpus.set_defaults(func=corpus_command)


def _missing(args: argparse.Namespace) -> int:
    return report_errors(["error: aop terrain: give a command: make, kinds or corpus "
                          "(try 'aop terrain --help')"])


def parse_make(args: argparse.Namespace) -> tuple[dict, list[str]]:
    """The kind, seed and parameters of `aop terrain make`, and every problem with them."""
    from aop.plants import terrain_kinds

    problems: list[str] = []
    inputs: dict = {"kind": args.kind, "seed": None, "params": {}}
    try:
        kind = terrain_kinds.get(args.kind)
    except terrain_kinds.TerrainKindError as error:
        problems += error.problems
        kind = None
    try:
        inputs["seed"] = int(args.seed, 10)
        if inputs["seed"] < 0:
            raise ValueError
    except ValueError:
        problems.append(f"--seed: expected an integer >= 0, got {args.seed!r}")
    if Path(args.out).suffix.lower() != ".csv":
        problems.append(f"--out {args.out}: a terrain is written as CSV; give a .csv file")
    for text in args.settings:
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            problems.append(f"--set: expected PARAM=VALUE, got {text!r}")
            continue
        if name in inputs["params"]:
            problems.append(f"--set {name}: given twice")
            continue
        if kind is None:
            continue
        try:
            inputs["params"][name] = terrain_kinds.parse_value(kind.param(name), value)
        except terrain_kinds.TerrainKindError as error:
            problems += [f"--set {line}" if line.startswith(name) else line for line in error.problems]
    if kind is not None and problems:   # the values that parsed are checked too: all problems at once
        try:
            kind.resolve(inputs["params"])
        except terrain_kinds.TerrainKindError as error:
            problems += error.problems
    return inputs, problems


def make_command(args: argparse.Namespace) -> int:
    """Run `aop terrain make`; returns the exit status."""
    from aop.plants import terrain_kinds
    from aop.sweep.results import AtomicOutput

    inputs, problems = parse_make(args)
    if problems:
        return report_errors(problems)
    try:
        bed = terrain_kinds.make(inputs["kind"], inputs["seed"], **inputs["params"])
    except terrain_kinds.TerrainKindError as error:
        return report_errors(error.problems)
    try:
        output = AtomicOutput(args.out)
    except OSError as error:
        return report_errors([f"cannot write {error.filename}: {error.strerror or error}"])
    try:
        bed.to_csv(output.tmp)
        output.commit()
    except OSError as error:
        return report_errors([f"cannot write {args.out}: {error.strerror or error}"])
    finally:
        output.discard()
    x0, x1 = bed.x_range
    print(f"wrote {args.out}: {inputs['kind']} seed {inputs['seed']}, {x1 - x0:g} m, "
          f"{bed.profile_x.size} vertices, depth {bed.profile_depth.min():.2f}-{bed.profile_depth.max():.2f} m")
    return EXIT_OK


def kinds_command(args: argparse.Namespace) -> int:
    """Run `aop terrain kinds [KIND]`: one line per kind, or one kind's parameters."""
    from aop.plants import terrain_kinds

    if args.kind is None:
        for name in terrain_kinds.names():
            kind = terrain_kinds.KINDS[name]
            print(f"{name:<12} {kind.scale:<8} {kind.summary}")
        return EXIT_OK
    try:
        kind = terrain_kinds.get(args.kind)
    except terrain_kinds.TerrainKindError as error:
        return report_errors(error.problems)
    room = terrain_kinds.ROOM[kind.scale]
    print(f"{kind.name} ({kind.scale}): {kind.summary}")
    print(f"source: {kind.source}")
    print(f"shallowest point: {kind.shallowest_text} >= {room.min_depth_m:g} m (z0 {room.z0_m:g} m "
          f"+ {room.margin_m:g} m)")
    for p in kind.params:
        unit = f" {p.unit}" if p.unit else ""
        bounds = f" {p.bounds_text()}" if p.bounds_text() else ""
        print(f"  {p.name}={p.default_text()}{unit}{bounds}: {p.doc}")
    return EXIT_OK


def corpus_command(args: argparse.Namespace) -> int:
    """Run `aop terrain corpus [PATTERN]`: one line per profile."""
    from aop.scenario import corpus

    try:
        found = corpus.select(args.pattern)
    except corpus.CorpusError as error:
        return report_errors([str(error)])
    for p in found:
        print(f"{corpus.PREFIX}{p.name:<24} {p.length_m:>7g} m  depth {p.min_depth_m:6.2f}-{p.max_depth_m:6.2f} m  "
              f"{p.path}")
    return EXIT_OK
