"""Make the bundled terrain corpus and the generated parts of docs/terrain.md.

    python scripts/make_corpus.py            # rewrite aop/scenario/corpus/ and docs/terrain.md's tables
    python scripts/make_corpus.py --check    # exit 1 (naming what differs) if a fresh generation differs

Every profile is `aop.plants.terrain_kinds.make(kind, seed, **params)` for an entry of `CORPUS`
below, written with `Terrain.to_csv`; `manifest.json` records each entry with its SHA-256 and depth
range. The tables of docs/terrain.md between `<!-- generated:NAME -->` and `<!-- end:NAME -->` come
from the kinds registry and the manifest, so every number there comes from this script.
Deterministic: the same package version writes the same bytes.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

from aop.plants import terrain_kinds
from aop.sweep.results import AtomicOutput

ROOT = Path(__file__).resolve().parent.parent
CORPUS_DIR = ROOT / "aop" / "scenario" / "corpus"
DOC = ROOT / "docs" / "terrain.md"

# Vehicle courses of 500, 1000, 1500 and 2000 m (seeds 1-4) and tank courses of 30-60 m, with the
# variants that make a kind's hard case: climbing onto a shelf, falling scarps, descending stairs.
VEHICLE_LENGTHS = {1: 500.0, 2: 1000.0, 3: 1500.0, 4: 2000.0}
TANK_LENGTHS = {1: 30.0, 2: 40.0, 3: 50.0, 4: 60.0}
VARIANTS: dict[tuple[str, int], dict[str, Any]] = {
    ("shelf_break", 2): {"ascending": True},
    ("shelf_break", 4): {"ascending": True},
    ("escarpment", 3): {"n_cliffs": 2, "base_depth": 100.0},
    ("escarpment", 4): {"rising": False, "n_cliffs": 2},
    ("stairs", 3): {"ascending": False},
    ("canyon", 3): {"n_canyons": 2},
    ("canyon", 4): {"n_canyons": 3},
    ("seamount", 4): {"summit_fraction": (0.5, 0.8)},
    ("ridge_field", 4): {"n_ridges": 12},
    ("fractal", 1): {"hurst": 0.5},
    ("fractal", 3): {"hurst": 0.85},
    ("tank_walls", 4): {"n_walls": 5},
    ("tank_hills", 4): {"n_hills": 4},
}


def corpus_entries() -> list[dict[str, Any]]:
    """Every profile of the corpus: name, scale, kind, seed and the parameters given to `make`."""
    entries = []
    for kind in terrain_kinds.names():
        scale = terrain_kinds.KINDS[kind].scale
        lengths = VEHICLE_LENGTHS if scale == "vehicle" else TANK_LENGTHS
        for seed, length in lengths.items():
            params = {"length": length, **VARIANTS.get((kind, seed), {})}
            entries.append({"name": f"{scale}/{kind}-{seed}", "scale": scale, "kind": kind, "seed": seed,
                            "params": params})
    return entries


def write_corpus(folder: Path) -> list[dict[str, Any]]:
    """Write every profile's CSV and `manifest.json` under `folder` (atomically, each file); remove
    CSV files no entry makes. Returns the manifest's records."""
    records = []
    for entry in corpus_entries():
        bed = terrain_kinds.make(entry["kind"], entry["seed"], **entry["params"])
        target = folder / f"{entry['name']}.csv"
        target.parent.mkdir(parents=True, exist_ok=True)
        _write(target, lambda tmp, bed=bed: bed.to_csv(tmp))
        records.append({**entry, "params": {k: list(v) if isinstance(v, tuple) else v
                                            for k, v in entry["params"].items()},
                        "sha256": hashlib.sha256(target.read_bytes()).hexdigest(),
                        "length_m": float(bed.profile_x[-1] - bed.profile_x[0]),
                        "min_depth_m": float(bed.profile_depth.min()),
                        "max_depth_m": float(bed.profile_depth.max()),
                        "vertices": int(bed.profile_x.size)})
    wanted = {folder / f"{r['name']}.csv" for r in records}
    for scale in terrain_kinds.ROOM:
        for stale in sorted((folder / scale).glob("*.csv")):
            if stale not in wanted:
                stale.unlink()
    text = json.dumps({"generator": "scripts/make_corpus.py", "profiles": records}, indent=1) + "\n"
    _write(folder / "manifest.json", lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return records


def kinds_table() -> str:
    """The Markdown tables of every kind: its scale, shape, parameters (default, bounds), room bound."""
    lines = []
    for name in terrain_kinds.names():
        kind = terrain_kinds.KINDS[name]
        lines += [f"### `{name}` ({kind.scale})", "", f"{kind.summary[0].upper()}{kind.summary[1:]}.",
                  f"Source: {kind.source}.", "",
                  f"Shallowest point allowed: {kind.shallowest_text} = "
                  f"{kind.shallowest(kind.resolve({})):g} m with the defaults "
                  f"(must be at least {terrain_kinds.ROOM[kind.scale].min_depth_m:g} m).", "",
                  "| parameter | default | bounds | unit | meaning |", "|---|---|---|---|---|"]
        for p in kind.params:
            lines.append(f"| `{p.name}` | `{p.default_text()}` | {p.bounds_text()} | {p.unit} | {p.doc} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def corpus_table(records: list[dict[str, Any]]) -> str:
    """The Markdown table of the corpus: one row per profile, with its command line."""
    lines = [f"{len(records)} profiles: "
             + ", ".join(f"{sum(r['scale'] == s for r in records)} {s}" for s in terrain_kinds.ROOM) + ".", "",
             "| profile | length (m) | vertices | depth range (m) | made by |", "|---|---|---|---|---|"]
    for r in records:
        options = " ".join(f"--set {k}={terrain_kinds.format_value(v)}" for k, v in r["params"].items())
        lines.append(f"| `{r['name']}` | {r['length_m']:g} | {r['vertices']} | "
                     f"{r['min_depth_m']:.2f}–{r['max_depth_m']:.2f} | "
                     f"`aop terrain make {r['kind']} --seed {r['seed']} {options}` |")
    return "\n".join(lines) + "\n"


def render_doc(text: str, records: list[dict[str, Any]]) -> str:
    """`text` (docs/terrain.md) with its generated sections replaced by fresh ones."""
    for name, body in (("kinds", kinds_table()), ("corpus", corpus_table(records))):
        pattern = re.compile(rf"(<!-- generated:{name} -->\n).*?(<!-- end:{name} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"error: {DOC} lacks the markers <!-- generated:{name} --> ... <!-- end:{name} -->")
        text = pattern.sub(lambda m: m.group(1) + body + m.group(2), text)
    return text


def _write(path: Path, fill) -> None:
    output = AtomicOutput(path)
    try:
        fill(output.tmp)
        output.commit()
    finally:
        output.discard()


def differences(corpus_dir: Path = CORPUS_DIR, doc: Path = DOC) -> list[str]:
    """What a fresh generation would change: one line per differing or missing file."""
    problems = []
    with tempfile.TemporaryDirectory() as scratch:
        fresh = Path(scratch)
        records = write_corpus(fresh)
        for new in sorted(fresh.rglob("*")):
            if new.is_file():
                old = corpus_dir / new.relative_to(fresh)
                if not old.is_file() or old.read_bytes() != new.read_bytes():
                    problems.append(f"{old.relative_to(ROOT) if old.is_relative_to(ROOT) else old}: differs "
                                    "from a fresh generation")
        for old in sorted(corpus_dir.rglob("*.csv")):
            if not (fresh / old.relative_to(corpus_dir)).is_file():
                problems.append(f"{old}: no corpus entry makes this file")
    text = doc.read_text(encoding="utf-8")
    if render_doc(text, records) != text:
        problems.append(f"{doc}: its generated tables are stale")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report what a generation would change")
    args = parser.parse_args(argv)
    if args.check:
        problems = differences()
        for line in problems:
            print(f"error: {line}; run scripts/make_corpus.py", file=sys.stderr)
        return 1 if problems else 0
    records = write_corpus(CORPUS_DIR)
    text = DOC.read_text(encoding="utf-8")
    _write(DOC, lambda tmp: tmp.write_text(render_doc(text, records), encoding="utf-8"))
    print(f"wrote {len(records)} profiles to {CORPUS_DIR.relative_to(ROOT)} and the tables of "
          f"{DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
