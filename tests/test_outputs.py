"""Output files: never replace what is not a regular file, never overwrite an input or each other,
the user's umask, a full disk named and cleaned up, SIGTERM/SIGHUP like Ctrl-C, stale temporaries
of a crashed run removed, escape sequences shown and not obeyed."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import time
from importlib import resources

import pytest

from aop import outputs
from aop.cli import main
from aop.scenario import bundled_dir
from full_disk import fill_disk

SHORT = ["--duration", "2", "--no-progress"]


def run(capsys, *argv):
    status = main(["run", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_a_fifo_given_as_trace_is_refused_and_kept(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    status, out, err = run(capsys, "tank-test1", *SHORT, "--trace", str(fifo))
    assert status == 2 and f"--trace {fifo}: exists and is not a regular file" in err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_the_atomic_file_never_replaces_a_device():
    with pytest.raises(outputs.OutputError, match="not a regular file"):
        outputs.AtomicFile("/dev/null")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_trace_and_summary_naming_one_file_is_an_error(tmp_path, capsys):
    same = tmp_path / "out.json"
    status, _, err = run(capsys, "tank-test1", *SHORT, "--trace", str(same), "--summary", str(same))
    assert status == 2 and f"--summary {same}: the same file as --trace" in err
    assert list(tmp_path.iterdir()) == []


def test_an_output_naming_an_input_is_an_error_and_the_input_is_kept(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    text = (bundled_dir() / "tank-test1.toml").read_text()
    program = tmp_path / "pilot.aop"
    program.write_text((resources.files("aop.agents") / "pilot.aop").read_text())
    scenario.write_text(text.replace('program = "pilot"', f'program = "{program}"'))
    before = scenario.read_bytes(), program.read_bytes()
    for flag, target in (("--trace", scenario), ("--summary", program), ("--rerun", scenario)):
        status, _, err = run(capsys, str(scenario), *SHORT, flag, str(target))
        assert status == 2 and f"{flag} {target}: is an input of the run" in err
    assert (scenario.read_bytes(), program.read_bytes()) == before


def test_a_summary_naming_the_terrain_csv_is_an_error(tmp_path, capsys):
    bed = tmp_path / "bed.csv"
    bed.write_text("x,depth\n0,30\n1000,30\n")
    status, _, err = run(capsys, "tank-test1", *SHORT, "--terrain", str(bed), "--summary", str(bed))
    assert status == 2 and "is an input of the run" in err and bed.read_text().startswith("x,depth")


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_outputs_get_the_users_umask(tmp_path, capsys, mask):
    old = os.umask(mask)
    try:
        status, _, _ = run(capsys, "tank-test1", *SHORT, "--trace", str(tmp_path / "t.jsonl"),
                           "--summary", str(tmp_path / "s.json"), "--rerun", str(tmp_path / "r.rrd"))
    finally:
        os.umask(old)
    assert status == 0
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
    assert modes == {"t.jsonl": 0o666 & ~mask, "s.json": 0o666 & ~mask, "r.rrd": 0o666 & ~mask}


@pytest.fixture
def full_disk(monkeypatch):
    fill_disk(monkeypatch)


def test_a_full_disk_names_the_file_and_leaves_no_temporary(tmp_path, capsys, full_disk):
    status, out, err = run(capsys, "tank-test1", *SHORT, "--trace", str(tmp_path / "t.jsonl"),
                           "--summary", str(tmp_path / "s.json"))
    assert status == 2 and out == "" and "Traceback" not in err
    assert f"error: cannot write {tmp_path / 't.jsonl'}: No space left on device" in err
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_under_the_recording_is_an_error_not_a_traceback(tmp_path, capsys, monkeypatch):
    from aop.viz import recording

    def refuse(self, **_):
        raise RuntimeError("File-writer thread shut down prematurely")
    monkeypatch.setattr(type(recording._rerun().RecordingStream("x")), "flush", refuse)
    status, out, err = run(capsys, "tank-test1", *SHORT, "--rerun", str(tmp_path / "r.rrd"))
    assert status == 2 and "Traceback" not in err
    assert f"error: cannot write {tmp_path / 'r.rrd'}: the recording could not be written" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_leave_no_partial_trace(tmp_path, signum):
    process = subprocess.Popen([sys.executable, "-m", "aop", "run", "sim-steep-cooperative", "--no-progress",
                                "--trace", "t.jsonl", "--summary", "s.json"], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:     # wait until the trace's temporary file holds data
        temporaries = [p for p in tmp_path.iterdir() if p.name.startswith(".t.jsonl.")]
        if temporaries and temporaries[0].stat().st_size > 10000:
            break
        time.sleep(0.05)
    else:
        pytest.fail("the run wrote no trace")
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signum
    assert "interrupted; no output file was written" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_stale_temporaries_of_a_crashed_run_are_removed_and_live_ones_kept(tmp_path):
    target = tmp_path / "t.jsonl"
    host = outputs._host()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".t.jsonl.{host}.{dead.pid}.abcd1234.tmp"
    live = tmp_path / f".t.jsonl.{host}.{os.getppid()}.abcd1234.tmp"        # a process that exists
    other_host = tmp_path / f".t.jsonl.elsewhere.{dead.pid}.abcd1234.tmp"
    not_ours = tmp_path / f".t.jsonl.{host}.{dead.pid}.abcd1234.tmp.keep"
    for path in (stale, live, other_host, not_ours):
        path.write_text("partial")
        os.utime(path, (outputs._STARTED - 60, outputs._STARTED - 60))
    fresh = tmp_path / f".t.jsonl.{host}.{dead.pid}.efgh5678.tmp"    # newer than this process
    fresh.write_text("partial")
    output = outputs.AtomicFile(target)
    output.file.write(b"x\n")
    output.commit()
    assert not stale.exists()
    assert live.exists() and other_host.exists() and not_ours.exists() and fresh.exists()


def test_a_commit_failure_after_a_full_disk_keeps_the_older_file(tmp_path, full_disk):
    target = tmp_path / "t.jsonl"
    target.write_text("older\n")
    output = outputs.AtomicFile(target)
    with pytest.raises(OSError) as caught:
        output.file.write(b"x" * 50000)
        output.commit()
    assert caught.value.filename == str(target) and caught.value.errno == errno.ENOSPC
    output.discard()
    assert target.read_text() == "older\n" and [p.name for p in tmp_path.iterdir()] == ["t.jsonl"]


def test_escape_sequences_of_a_scenario_are_shown_not_obeyed(tmp_path, capsys):
    text = (bundled_dir() / "tank-test1.toml").read_text()
    assert 'name = "tank-test1"' in text
    scenario = tmp_path / "s.toml"
    scenario.write_text(text.replace('name = "tank-test1"', 'name = "evil\\u001b]0;owned\\u0007\\u001b[2J"'))
    status, out, err = run(capsys, str(scenario), *SHORT)
    assert status == 0 and "\x1b" not in out + err and "\x07" not in out + err
    assert "evil\\x1b]0;owned\\x07\\x1b[2J" in out


def test_plot_refuses_to_overwrite_its_trace_or_a_fifo(tmp_path, capsys):
    trace = tmp_path / "t.png"
    trace.write_text('{"kind":"sample"}\n')
    status = main(["plot", str(trace), "--out", str(trace), "--kind", "pitch"])
    err = capsys.readouterr().err
    assert status == 2 and f"--out {trace}: is an input of the run" in err
    assert trace.read_text() == '{"kind":"sample"}\n'
    fifo = tmp_path / "f.png"
    os.mkfifo(fifo)
    status = main(["plot", str(trace), "--out", str(fifo), "--kind", "pitch"])
    assert status == 2 and "not a regular file" in capsys.readouterr().err


def test_sweep_results_naming_a_terrain_input_is_an_error(tmp_path, capsys):
    bed = tmp_path / "bed.csv"
    bed.write_text("x,depth\n0,30\n1000,30\n")
    status = main(["sweep", "tank-test1", "--seeds", "0", "--terrain", str(bed), "--out", str(bed),
                   "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and f"--out {bed}: is an input of the run" in err
    assert bed.read_text() == "x,depth\n0,30\n1000,30\n" and [p.name for p in tmp_path.iterdir()] == ["bed.csv"]
