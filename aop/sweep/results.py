"""The rows of a sweep and their files.

One row per run, a flat dict: `run` (its index in the plan), `scenario`, `seed`, `terrain` (the CSV
as named, or None for the scenario's own), `set.KEY` for each swept setting, `status` ("ok" or
"failed"), `error` (None, or the error's text without traceback), then the run's summary
(docs/running.md) flattened with dotted keys: `state_time_s.q0`, …; `faults` as JSON text. A failed
run has None in every summary column. `wall_time_s` and `realtime_factor` are the only columns that
differ between two sweeps of the same plan (WALL_TIME_COLUMNS).

Files are written atomically (a temporary name in the same folder, renamed into place): CSV with the
csv module, Parquet with pyarrow. `read_results` reads either back to the same rows.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from aop.outputs import AtomicFile
from aop.sweep.plan import RunSpec, SweepError

WALL_TIME_COLUMNS = ("wall_time_s", "realtime_factor")
"""Columns that depend on the wall clock: leave them out when comparing sweeps."""

SUMMARY_COLUMNS = ("sim_time_s", "wall_time_s", "realtime_factor", "distance_m", "collided",
                   "collision_time_s", "min_clearance_m", "mean_altitude_m", "altitude_rms_error_m",
                   "pitch_reversals", "messages", "deadline_misses", "faults", "trace_sha256",
                   "hull_radius_m", "surfaced", "surface_time_s", "altitude_p05_m", "altitude_p50_m", "altitude_p95_m",
                   "max_pitch_deg", "course_fraction")
"""The summary keys a row holds besides `scenario`, `seed` and the flattened `state_time_s`."""

STATES = ("q0", "q1", "q2", "q3")
"""The maneuver states of Fig. 7; each has a `state_time_s.` column (0.0 when never entered)."""

FORMATS = (".csv", ".parquet")
TEXT_COLUMNS = frozenset({"scenario", "terrain", "status", "error", "faults", "trace_sha256"})
"""Columns read back as text whatever they hold (`from_cell`)."""


def ok_row(spec: RunSpec, summary: Mapping[str, Any]) -> dict[str, Any]:
    """The row of a finished run: the spec's columns, status "ok", the summary flattened."""
    row = _spec_columns(spec, "ok", None)
    for key in SUMMARY_COLUMNS:
        value = summary.get(key)   # a summary of an older version lacks the newest keys: None
        row[key] = json.dumps(value) if key == "faults" else value
    state_time = dict(summary["state_time_s"])
    for state in [*STATES, *sorted(set(state_time) - set(STATES))]:
        row[f"state_time_s.{state}"] = float(state_time.get(state, 0.0))
    for key, value in summary.items():   # keys a newer summary may add: kept, flattened
        if key not in _KNOWN_SUMMARY_KEYS:
            row.update(_flatten(key, value))
    return row


_KNOWN_SUMMARY_KEYS = frozenset({"scenario", "seed", "state_time_s", *SUMMARY_COLUMNS})


def _flatten(key: str, value: Any) -> dict[str, Any]:
    """`{key: value}` with a dict value spread over dotted keys and a list as JSON text."""
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for inner, item in value.items():
            out.update(_flatten(f"{key}.{inner}", item))
        return out
    return {key: json.dumps(value) if isinstance(value, list | tuple) else value}


def failed_row(spec: RunSpec, error: str) -> dict[str, Any]:
    """The row of a run that failed: the spec's columns, status "failed", `error`, no summary."""
    row = _spec_columns(spec, "failed", error)
    row.update({key: None for key in SUMMARY_COLUMNS})
    row.update({f"state_time_s.{state}": None for state in STATES})
    return row


def _spec_columns(spec: RunSpec, status: str, error: str | None) -> dict[str, Any]:
    row: dict[str, Any] = {"run": spec.index, "scenario": spec.name, "seed": spec.seed,
                           "terrain": spec.terrain}
    row.update({f"set.{key}": value for key, value in spec.settings.items()})
    row["status"] = status
    row["error"] = error
    return row


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Every column of `rows`, in the order they first appear."""
    return list(dict.fromkeys(key for row in rows for key in row))


def comparable(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """`rows` without the wall-clock columns: equal for two sweeps of one plan on any executor."""
    return [{k: v for k, v in row.items() if k not in WALL_TIME_COLUMNS} for row in rows]


# -------------------------------------------------------------------------------------------- files

def check_output_path(path: str | os.PathLike[str]) -> list[str]:
    """Problems (`error: ...` lines) with writing results to `path`: its extension must be .csv or
    .parquet (Parquet needs pyarrow); whether the folder is writable is found by `ResultsFile`."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        return [f"error: --out {path}: unknown results format {suffix or '(none)'!r}; "
                f"use a .csv or .parquet file"]
    if suffix == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            return [f"error: --out {path}: Parquet needs pyarrow (pip install 'aop[sweep]'); or use .csv"]
    return []


class AtomicOutput(AtomicFile):
    """A file written under a temporary name beside `path` (`tmp`, filled by name) and renamed into
    place by `commit` (aop.outputs.AtomicFile's rules: refused targets, the user's umask, cleanup)."""

    def __init__(self, path: str | os.PathLike[str]):
        super().__init__(path, stream=False)


def write_results(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write `rows` to `path` atomically, as CSV or Parquet by its extension; returns the path.
    Raises SweepError for a bad extension, OSError when the file cannot be written."""
    problems = check_output_path(path)
    if problems:
        raise SweepError(problems)
    output = AtomicOutput(path)
    try:
        write_to(rows, output)
    finally:
        output.discard()
    return output.path


def write_to(rows: Sequence[Mapping[str, Any]], output: AtomicOutput, *, commit: bool = True) -> None:
    """Write `rows` to the temporary file of `output` in its path's format, then commit it (unless
    `commit=False`: the caller commits it with other outputs, all or none)."""
    with output.filling() as tmp:             # a full disk names the results file, not its temporary
        if output.path.suffix.lower() == ".parquet":
            _write_parquet(rows, tmp)
        else:
            _write_csv(rows, tmp)
    if commit:
        output.commit()


def read_results(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a results file written by `write_results` (CSV or Parquet, by extension)."""
    if Path(path).suffix.lower() == ".parquet":
        import pyarrow.parquet as pq
        return pq.read_table(path).to_pylist()
    with open(path, newline="", encoding="utf-8") as stream:
        return [{key: from_cell(key, cell) for key, cell in record.items()}
                for record in csv.DictReader(stream)]


def _write_csv(rows: Sequence[Mapping[str, Any]], target: Path) -> None:
    names = columns(rows)
    text = io.StringIO(newline="")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        writer.writerow([to_cell(row.get(name)) for name in names])
    target.write_text(text.getvalue(), encoding="utf-8", newline="")


def to_cell(value: Any) -> str:
    """A CSV cell: empty for None, true/false, the shortest repr of a float (exact round trip), JSON
    for a list or dict, else the text."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | dict):
        return json.dumps(value)
    return str(value)


def from_cell(column: str, cell: str, text_columns: frozenset[str] = TEXT_COLUMNS) -> Any:
    """The value of a CSV cell written by `to_cell`: None for an empty cell, the text itself in
    `text_columns`, else a bool, int, float or JSON list, else the text."""
    if cell == "":
        return None
    if column in text_columns:
        return cell
    if cell in ("true", "false"):
        return cell == "true"
    for kind in (int, float):
        try:
            return kind(cell)
        except ValueError:
            pass
    if cell.startswith("["):
        try:
            return json.loads(cell)
        except ValueError:
            pass
    return cell


def _write_parquet(rows: Sequence[Mapping[str, Any]], target: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = columns(rows)
    arrays, fields = [], []
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _arrow_type(values)
        if kind == pa.string():
            values = [None if v is None else v if isinstance(v, str) else to_cell(v) for v in values]
        arrays.append(pa.array(values, type=kind))
        fields.append(pa.field(name, kind))
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), target)


def _arrow_type(values: list[Any]):
    """One Arrow type for a column: bool, int64, float64 (ints and floats), else string."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if not present:
        return pa.string()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def is_number(value: Any) -> bool:
    """True for a finite int or float that is not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
