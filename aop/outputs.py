"""Output files, written atomically: every file the package writes for a user goes through here.

    output = AtomicFile("run.jsonl")        # the temporary file is made now, beside the target
    output.file.write(b"...")               # or write to `output.tmp` by name (AtomicFile(..., stream=False))
    output.commit()                          # rename into place; or output.discard() on failure

The rules (docs/security.md):
- an existing target must be a regular file: a device, FIFO, folder or socket is refused
  (`OutputError`), never replaced by a regular file;
- the temporary file is `.<name>.<host>.<pid>.<random>.tmp` in the target's folder, so the rename is
  atomic and a failed or interrupted run leaves the older file of that name untouched;
- the committed file gets the mode a newly created file gets (0o666 less the user's umask);
- a write error (a full disk) names the target, not the temporary file, and `discard` never fails;
- temporaries of a crashed run (this host, a process that no longer exists, older than this one)
  are removed when the same target is written again;
- `check_distinct` finds outputs that name the same file or one of the run's inputs;
- `RunOutputs` is a run's trace and summary, committed together when the run succeeded.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import socket
import stat
import tempfile
import time
from pathlib import Path
from typing import BinaryIO, Iterable, Iterator, Mapping

# When this process started, as the file system's clock sees it: only temporaries older than this
# (of dead processes) are stale.
_STARTED = time.time()


class OutputError(OSError):
    """An output path that must not be written (`str()` is the reason, `filename` the path)."""


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def creation_mode() -> int:
    """The mode a file newly created by the user gets: 0o666 less the umask."""
    return 0o666 & ~_umask()


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname())[:32] or "host"


def _temporary_pattern(name: str) -> re.Pattern[str]:
    """Our temporaries of target `name`: `.<name>.<host>.<pid>.<mkstemp's random part>.tmp`."""
    return re.compile(rf"\.{re.escape(name)}\.(?P<host>[A-Za-z0-9_-]+)\.(?P<pid>\d+)\.[A-Za-z0-9_]+\.tmp")


def check_target(path: str | os.PathLike[str], *, folder_must_exist: bool = True) -> None:
    """Raise OutputError when `path` exists and is not a regular file (a symbolic link counts as
    what it points to), or (`folder_must_exist`) its folder does not exist."""
    target = Path(path)
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        if not folder_must_exist:
            return
        folder = target.parent if str(target.parent) else Path(".")
        if not folder.is_dir():
            raise OutputError(errno.ENOENT, f"no such folder {str(folder)!r}", str(target)) from None
        return
    except OSError as error:
        raise OutputError(error.errno, error.strerror, str(target)) from None
    if stat.S_ISDIR(mode):
        raise OutputError(errno.EISDIR, "is a directory; give a file name", str(target))
    if not stat.S_ISREG(mode):
        raise OutputError(errno.EEXIST, "exists and is not a regular file (a device, FIFO or socket "
                                        "is never replaced); give another path", str(target))


def remove_stale_temporaries(path: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries of `path` left by crashed runs on this host: our name pattern only,
    of a process that no longer exists, last modified before this process started. Returns them."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    pattern = _temporary_pattern(target.name)
    host = _host()
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match is None or match["host"] != host or int(match["pid"]) == os.getpid():
            continue
        try:
            info = entry.stat(follow_symlinks=False)
            if not stat.S_ISREG(info.st_mode) or info.st_uid != os.geteuid() or info.st_mtime >= _STARTED:
                continue
            if _process_exists(int(match["pid"])):
                continue
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            continue
    return removed


def _process_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


class OutputWriteError(OSError):
    """Writing an output file failed (a full disk): `filename` is the target, not the temporary."""


class _NamedWriter:
    """The temporary file's stream; an OSError from writing (ENOSPC) names the target file."""

    def __init__(self, raw: BinaryIO, target: Path):
        self._raw = raw
        self._target = str(target)

    def write(self, data: bytes) -> int:
        try:
            return self._raw.write(data)
        except OSError as error:
            raise OutputWriteError(error.errno, error.strerror, self._target) from None

    def flush(self) -> None:
        try:
            self._raw.flush()
        except OSError as error:
            raise OutputWriteError(error.errno, error.strerror, self._target) from None

    def close(self) -> None:
        try:
            self._raw.close()
        except OSError as error:
            raise OutputWriteError(error.errno, error.strerror, self._target) from None

    @property
    def closed(self) -> bool:
        return self._raw.closed

    def fileno(self) -> int:
        return self._raw.fileno()

    def abandon(self) -> None:
        """Close without caring whether buffered data reach the disk (the file is being removed)."""
        try:
            self._raw.close()
        except OSError:
            pass


class AtomicFile:
    """A file written under a temporary name beside `path`, renamed into place by `commit`.

    The temporary file is created at once, so an unwritable folder or a refused target fails
    (OSError naming `path`) before any work starts. `stream=True` opens it for binary writing as
    `file`; with `stream=False` a writer fills `tmp` by name (a library that opens paths itself).
    """

    def __init__(self, path: str | os.PathLike[str], *, stream: bool = True):
        self.path = Path(path)
        check_target(self.path, folder_must_exist=False)   # a missing folder: mkstemp's ENOENT
        remove_stale_temporaries(self.path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.{_host()}.{os.getpid()}.", suffix=".tmp",
                                       dir=folder)
        except OSError as error:  # name the file the user asked for, not our temporary one
            raise OSError(error.errno, error.strerror, str(self.path)) from None
        self.tmp = Path(tmp)
        self.file: _NamedWriter | None = None
        if stream:
            self.file = _NamedWriter(os.fdopen(fd, "wb"), self.path)
        else:
            os.close(fd)
        self._done = False

    @contextlib.contextmanager
    def filling(self) -> Iterator[Path]:
        """For a writer that fills `tmp` by name: the temporary path, and any OSError the writer
        raises (a full disk) re-raised naming `path`, the file the user asked for."""
        try:
            yield self.tmp
        except OutputError:
            raise
        except OSError as error:
            raise OSError(error.errno, error.strerror, str(self.path)) from None

    def commit(self) -> Path:
        """Close the stream and move the temporary file to `path` with the user's creation mode;
        OSError (naming `path`) when the data cannot be flushed or the file moved — `discard` after."""
        if self.file is not None:
            self.file.close()
        try:
            check_target(self.path, folder_must_exist=False)   # still a regular file or a new path at the last moment
            os.chmod(self.tmp, creation_mode())
            os.replace(self.tmp, self.path)
        except OutputError:
            raise
        except OSError as error:
            raise OSError(error.errno, error.strerror, str(self.path)) from None
        self._done = True
        return self.path

    def discard(self) -> None:
        """Remove the temporary file (nothing once committed); never raises."""
        if self._done:
            return
        if self.file is not None:
            self.file.abandon()
        try:
            self.tmp.unlink(missing_ok=True)
        except OSError:
            pass


# ------------------------------------------------------------------------------ several outputs

class RunOutputs:
    """The files of one run: a trace streamed while it runs and a JSON summary written at its end,
    each an AtomicFile made at once (an unwritable path fails before the run starts) and committed
    together by `commit(summary)` only when the run succeeded. Leaving the `with` block without
    committing — bad input, a failure, Ctrl-C, a signal — removes both temporaries.

        with RunOutputs(trace_path, summary_path) as outputs:
            trace = Trace(stream=outputs.trace_stream)
            ...                                        # the run
            outputs.commit(summary)
    """

    def __init__(self, trace_path: str | os.PathLike[str] | None = None,
                 summary_path: str | os.PathLike[str] | None = None):
        self._files: list[AtomicFile] = []
        try:
            self.trace = self._add(trace_path)
            self.summary = self._add(summary_path)
        except BaseException:
            self.discard()
            raise

    def _add(self, path: str | os.PathLike[str] | None) -> AtomicFile | None:
        if path is None:
            return None
        output = AtomicFile(path)
        self._files.append(output)
        return output

    @property
    def trace_stream(self) -> BinaryIO | None:
        """Where the trace is written as the run goes (None without a trace file)."""
        return self.trace.file if self.trace is not None else None   # type: ignore[return-value]

    def commit(self, summary: Mapping[str, object]) -> None:
        """Write `summary` (JSON, indented, in its own key order) and move every file into place."""
        if self.summary is not None:
            self.summary.file.write((json.dumps(summary, indent=2) + "\n").encode("utf-8"))  # type: ignore[union-attr]
        for output in self._files:
            output.commit()
        self._files.clear()

    def discard(self) -> None:
        """Remove the temporaries not yet committed; never raises."""
        for output in self._files:
            output.discard()
        self._files.clear()

    def __enter__(self) -> "RunOutputs":
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()


def inputs_of(scenario: object) -> list[Path]:
    """The files a scenario run reads: the scenario file, its agents' programs, its terrain CSV."""
    files = [Path(scenario.source)] if Path(scenario.source).is_file() else []   # type: ignore[attr-defined]
    files += [Path(agent.program) for agent in scenario.agents.values()]   # type: ignore[attr-defined]
    if scenario.terrain.csv is not None:   # type: ignore[attr-defined]
        files.append(Path(scenario.terrain.csv))   # type: ignore[attr-defined]
    return files


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def check_distinct(outputs: Mapping[str, str | os.PathLike[str] | None]
                   | Iterable[tuple[str, str | os.PathLike[str] | None]],
                   inputs: Iterable[str | os.PathLike[str] | None] = ()) -> list[str]:
    """`error: ...` lines for outputs that are refused (check_target), name the same file as
    another output, or name one of `inputs` (the scenario, its programs, its terrain...).
    `outputs` maps a flag (`--trace`) to its path, or is (flag, path) pairs; None paths are skipped."""
    problems: list[str] = []
    pairs = outputs.items() if isinstance(outputs, Mapping) else outputs
    given = [(flag, Path(path)) for flag, path in pairs if path is not None]
    sources = [Path(path) for path in inputs if path is not None]
    for i, (flag, path) in enumerate(given):
        try:
            check_target(path, folder_must_exist=False)   # a missing folder: found on creating it
        except OutputError as error:
            problems.append(f"error: {flag} {path}: {error.strerror}")
            continue
        for other_flag, other in given[:i]:
            if _same(path, other):
                problems.append(f"error: {flag} {path}: the same file as {other_flag}; give each output "
                                f"its own file")
                break
        for source in sources:
            if _same(path, source):
                problems.append(f"error: {flag} {path}: is an input of the run; an output never "
                                f"overwrites an input")
                break
    return problems
