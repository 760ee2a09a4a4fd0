"""`aop check`: exit statuses, the diagnostic format on stderr, usage errors without tracebacks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from aop.cli import main, run_main

REPO = Path(__file__).resolve().parent.parent
AGENTS = sorted(str(p) for p in (REPO / "agents").glob("*.aop"))


def test_bundled_agents_check_clean_as_a_subprocess():
    result = subprocess.run([sys.executable, "-m", "aop", "check", *AGENTS],
                            capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stdout, result.stderr) == (0, "", "")


def test_errors_exit_2_with_clang_style_diagnostics_on_stderr(tmp_path):
    bad = tmp_path / "bad.aop"
    bad.write_text("agent a period 1\ncommitments: OBL(a, fly)\n")
    result = subprocess.run([sys.executable, "-m", "aop", "check", str(bad)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.splitlines()
    assert lines[0] == f"{bad}:2:21: error: undefined action or macro 'fly'; declare it with " \
                       "`action NAME(...)` or define it with `macro NAME: ...`"
    assert lines[1] == "commitments: OBL(a, fly)"
    assert lines[2] == "                    ^~~"
    assert lines[3] == "1 error and 0 warnings in 1 file"
    assert "Traceback" not in result.stderr


def test_all_files_are_reported_in_one_run(tmp_path, capsys):
    one, two = tmp_path / "one.aop", tmp_path / "two.aop"
    one.write_text("agent a period 1\nbeliefs: B(x,\n")
    two.write_text("agent b period -1\n")
    assert main(["check", str(one), str(two), str(tmp_path / "nope.aop")]) == 2
    err = capsys.readouterr().err
    headers = [line for line in err.splitlines() if ": error: " in line]
    assert [h.split(": error: ")[0] for h in headers] == [f"{one}:2:13", f"{two}:1:16",
                                                          f"{tmp_path / 'nope.aop'}"]
    assert err.rstrip().endswith("3 errors and 0 warnings in 3 files")


def test_warnings_exit_0_unless_strict(tmp_path, capsys):
    path = tmp_path / "w.aop"
    path.write_text("agent a period 1\naction unused()\n")
    assert main(["check", str(path)]) == 0
    assert ": warning: action 'unused' is never used" in capsys.readouterr().err
    assert main(["check", "--strict", str(path)]) == 2


def test_usage_errors_are_one_error_line(capsys):
    for argv in ([], ["check"], ["frobnicate"], ["check", "--bogus", "x.aop"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1, (argv, err)


def test_run_main_dispatches_to_the_run_subcommand(capsys):
    # `aop-run ARGS` is `aop run ARGS`: a bad option is a usage error whether or not a `run`
    # subcommand module is installed.
    assert run_main(["--no-such-option-anywhere"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err


def test_help_and_version_exit_0(capsys):
    import pytest
    for argv in (["--help"], ["check", "--help"], ["--version"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
    assert "check" in capsys.readouterr().out
