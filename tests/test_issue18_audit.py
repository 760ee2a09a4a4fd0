"""The gaps of the adversarial pass (issue 18) that the other tests did not hold: a program file is
bounded by `limits.program_bytes` and a FIFO is named as one, `aop ... | head` ends quietly, and a
full disk under an agent-system run or a sweep names the file and leaves no temporary."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aop.cli import main
from aop.lang.checker import check_files
from aop.scenario import ScenarioError, bundled_dir
from aop.scenario.schema import parse_scenario
from full_disk import fill_disk

STEEP = (Path(bundled_dir()) / "sim-steep-cooperative.toml").read_text(encoding="utf-8")
PILOT = Path(__file__).resolve().parents[1] / "agents" / "pilot.aop"
SMALL = "agent a period 0.1 s\ncommitments:\n    OBL(a, go)\ncapabilities:\n    CAN(go)\nmacro go:\n    DO INFORM(a, hi, 1)\n"


def _scenario_with_pilot(tmp_path: Path, program: Path, limits: str = "") -> Path:
    text = STEEP.replace('program = "pilot"', f'program = "{program}"', 1)
    assert text != STEEP
    path = tmp_path / "s.toml"
    path.write_text(text + limits, encoding="utf-8")
    return path


def test_a_program_over_limits_program_bytes_is_a_located_error_before_it_is_read(tmp_path, capsys):
    big = tmp_path / "big.aop"
    big.write_bytes(PILOT.read_bytes() + b"# padding\n" * 110_000)    # about 1.1 MB of a valid program
    scenario = _scenario_with_pilot(tmp_path, big)
    status = main(["run", str(scenario), "--duration", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err
    line = 1 + scenario.read_text(encoding="utf-8").splitlines().index(f'program = "{big}"')
    assert f"s.toml:{line}: error: agents.pilot.program: {big} is {big.stat().st_size} bytes, more than " \
           f"limits.program_bytes (1000000)" in err
    # the limit is the scenario's to set; raised, the same program runs
    raised = _scenario_with_pilot(tmp_path, big, "\n[limits]\nprogram_bytes = 2000000\n")
    assert parse_scenario(raised.read_text(encoding="utf-8"), raised).limits.program_bytes == 2_000_000
    assert main(["run", str(raised), "--duration", "1", "--no-progress"]) == 0
    capsys.readouterr()
    with pytest.raises(ScenarioError, match="limits.program_bytes: must be at least 1000"):
        parse_scenario(STEEP + "\n[limits]\nprogram_bytes = 10\n", tmp_path / "s.toml")


def test_the_parser_reads_no_more_than_its_limit(tmp_path):
    path = tmp_path / "a.aop"
    path.write_text(SMALL, encoding="utf-8")
    assert not [d for d in check_files([path])[1] if d.is_error]
    errors = [d.message for d in check_files([path], limit_bytes=50)[1] if d.is_error]
    assert errors == [f"too large: {path.stat().st_size} bytes, more than the limit of 50 bytes"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_named_as_a_program_or_terrain_is_named_as_a_fifo(tmp_path, capsys):
    fifo = tmp_path / "f.aop"
    os.mkfifo(fifo)
    assert main(["run", str(_scenario_with_pilot(tmp_path, fifo)), "--duration", "1", "--no-progress"]) == 2
    assert f"agents.pilot.program: '{fifo}': not a regular file (a FIFO)" in capsys.readouterr().err
    assert main(["run", str(fifo), "--duration", "1"]) == 2                    # an agent system
    assert f"error: {fifo}: not a regular file (a FIFO)" in capsys.readouterr().err
    csv = tmp_path / "t.csv"
    os.mkfifo(csv)
    assert main(["run", "tank-test1", "--terrain", str(csv), "--duration", "1"]) == 2
    assert f"error: --terrain {csv}: not a regular file (a FIFO)" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["run", "--list"], ["terrain", "corpus"]])
def test_a_reader_that_stops_reading_ends_the_command_quietly(argv):
    process = subprocess.Popen([sys.executable, "-m", "aop", *argv], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    process.stdout.close()              # before the command has written: every write meets EPIPE
    err = process.stderr.read().decode()
    assert process.wait(timeout=60) == 141, err
    assert err == ""


@pytest.fixture
def full_disk(monkeypatch):
    fill_disk(monkeypatch)


def test_a_full_disk_under_an_agent_system_run_names_the_file(tmp_path, capsys, full_disk):
    printer = Path(__file__).resolve().parents[1] / "examples" / "interp" / "printer.toml"
    out = tmp_path / "out"
    out.mkdir()
    status = main(["run", str(printer), "--trace", str(out / "t.jsonl"), "--summary", str(out / "s.json"),
                   "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err, err
    assert f"error: cannot write {out / 't.jsonl'}: No space left on device" in err
    assert list(out.iterdir()) == []


def test_a_full_disk_under_sweep_results_names_the_file(tmp_path, capsys, monkeypatch):
    from aop.sweep import results as sweep_results

    def write_csv_on_a_full_disk(rows, target):   # what Path.write_text raises there, naming its file
        target.write_text("scenario,seed\n", encoding="utf-8")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(target))

    monkeypatch.setattr(sweep_results, "_write_csv", write_csv_on_a_full_disk)
    results = tmp_path / "r.csv"
    status = main(["sweep", "tank-test1", "--seeds", "0-1", "--duration", "1", "--workers", "1",
                   "--out", str(results), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err, err
    assert f"error: cannot write {results}: No space left on device" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_dev_full_as_an_output_is_refused_and_left_as_it_is(capsys):
    before = os.stat("/dev/full")
    assert main(["run", "tank-test1", "--duration", "1", "--no-progress", "--summary", "/dev/full"]) == 2
    assert "/dev/full" in capsys.readouterr().err
    after = os.stat("/dev/full")
    assert (after.st_mode, after.st_rdev) == (before.st_mode, before.st_rdev)


def _readme_commands() -> list[list[str]]:
    import shlex

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    return [shlex.split(line.split("#")[0])[1:] for line in readme.splitlines()
            if line.startswith(".venv/bin/aop ")]


def test_every_aop_command_of_the_readme_parses_and_the_plot_line_is_titled():
    from aop.cli import build_parser

    commands = _readme_commands()
    assert len(commands) >= 8
    parser = build_parser()
    for argv in commands:
        parser.parse_args(argv)                       # a documented flag the CLI lacks raises UsageError
    [plot] = [argv for argv in commands if argv[0] == "plot"]
    assert "--summary" in plot                        # the summary titles the figures
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    assert ".venv/bin/rerun t.rrd" in readme          # how to open the recording


def test_a_full_disk_under_aop_plot_names_the_png_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    trace = tmp_path / "t.jsonl"
    assert main(["run", "tank-test1", "--duration", "2", "--no-progress", "--trace", str(trace)]) == 0
    capsys.readouterr()

    def savefig_on_a_full_disk(self, fname, **kwargs):     # what the PNG writer raises there
        Path(fname).write_bytes(b"\x89PNG partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(fname))

    monkeypatch.setattr(Figure, "savefig", savefig_on_a_full_disk)
    out = tmp_path / "figures"
    out.mkdir()
    assert main(["plot", str(trace), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith(f"error: cannot write {out}/t-")
    assert err.rstrip().endswith(".png: No space left on device")
    assert list(out.iterdir()) == []


def test_a_sweep_whose_plot_cannot_be_written_leaves_no_results_either(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    def savefig_on_a_full_disk(self, fname, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), getattr(fname, "name", str(fname)))

    monkeypatch.setattr(Figure, "savefig", savefig_on_a_full_disk)
    status = main(["sweep", "tank-test1", "--seeds", "0", "--duration", "1", "--workers", "1",
                   "--out", str(tmp_path / "r.csv"), "--plot", str(tmp_path / "p.png"), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err, err
    assert f"error: cannot write {tmp_path / 'p.png'}: No space left on device" in err
    assert list(tmp_path.iterdir()) == []                  # the results are not left without their plot
