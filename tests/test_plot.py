"""Figures from a run's trace: the data read from it, the PNGs, and `aop plot`'s bad-input handling."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aop.cli import main
from aop.scenario import load
from aop.scenario.runner import run_scenario
from aop.viz.plots import (KINDS, PlotInputError, expand_kinds, load_run, run_from_events, trajectory_figure,
                           write_figures)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SAMPLE = '{"kind": "sample", "t": 0, "x": 0, "z": 1, "pitch_deg": 1, "altitude": 1, "command": 0}\n'


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    """A short steep cooperative run's trace and summary (the pilot leaves q0 to survey a cliff)."""
    folder = tmp_path_factory.mktemp("run")
    trace, summary = folder / "steep.jsonl", folder / "steep.json"
    result = run_scenario(load("sim-steep-cooperative").with_overrides({"duration_s": 36.0}),
                          trace_path=trace, summary_path=summary)
    return trace, summary, result


def test_run_data_follows_the_sample_events_and_the_true_trajectory(run_files):
    trace, _, result = run_files
    run = load_run(trace)
    samples = [json.loads(line) for line in trace.read_text().splitlines() if '"kind":"sample"' in line]
    assert len(run.t) == len(samples) > 50
    assert np.allclose(run.x, [s["x"] for s in samples])
    # The samples lie on the recorded true trajectory.
    assert np.allclose(np.interp(run.t, result.trajectory["t"], result.trajectory["z"]), run.z, atol=0.02)
    assert np.allclose(run.bed - run.z, run.altitude)
    assert run.is_vehicle and run.ranges.shape[1] == 4 and run.ranges.shape[0] == len(run.echo)
    assert run.mount_deg == (0.0, 30.0, 60.0, 90.0)
    assert list(run.states) == [s["state"] for s in samples]
    assert {"q0"} < set(run.states) <= {"q0", "q1", "q2", "q3"}   # the state figure has something to show


def test_cli_writes_every_kind_as_png(run_files, tmp_path):
    trace, summary, _ = run_files
    out = tmp_path / "figs"
    assert main(["plot", str(trace), "--summary", str(summary), "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"steep-{kind}.png" for kind in KINDS)
    for path in out.iterdir():
        data = path.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000      # a real drawing, not an empty canvas


def test_cli_writes_one_kind_to_a_png_file(run_files, tmp_path):
    trace, _, _ = run_files
    out = tmp_path / "pitch.png"
    assert main(["plot", str(trace), "--out", str(out), "--kind", "pitch"]) == 0
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert [p.name for p in tmp_path.iterdir()] == ["pitch.png"]      # no temporary file left


def test_trajectory_axes_show_depth_downwards(run_files):
    fig = trajectory_figure(load_run(run_files[0]))
    ax = fig.axes[0]
    bottom, top = ax.get_ylim()
    assert bottom > top                                               # depth grows downwards


@pytest.mark.parametrize("content,message", [
    (None, "no such trace file"),
    ("this is not json\n", "not a trace (a JSON Lines file of events)"),
    ('{"no": "kind"}\n', "not a trace event"),
    ('{"t": 0.0, "seq": 0, "kind": "send", "msg": {}}\n', "no sample events"),
    ('{"kind": "sample", "x": 0, "z": 1}\n', "no numeric 't'"),
    ('{"kind": "sample", "t": "soon", "x": 0, "z": 1}\n', "no numeric 't'"),
    (SAMPLE + '{"kind": "send", "msg": {"to": "sonar", "content": ["ping", {"ranges": 5}]}}\n',
     "'ranges' is not a list"),
    (SAMPLE + '{"kind": "send", "msg": {"to": "sonar", "content": ["ping", {"ranges": [1], "echo": 1}]}}\n',
     "'echo' is not a list"),
    (SAMPLE + '{"kind": "send", "msg": {"to": "sonar", "content": ["ping", {"ranges": [1], "echo": []}]}}\n',
     "differ in length"),
    (SAMPLE + '{"kind": "send", "msg": {"to": "sonar", "content": ["ping", {"ranges": [1], "mount_deg": 0}]}}\n',
     "'mount_deg' is not a list"),
    (SAMPLE + '{"kind": "send", "msg": "hello"}\n{"kind": "send"}\n', None),  # not pings: plotted
])
def test_bad_trace_is_an_error_with_exit_2_and_no_png(tmp_path, capsys, content, message):
    trace = tmp_path / "in.jsonl"
    if content is not None:
        trace.write_text(content)
    out = tmp_path / "out"
    status = main(["plot", str(trace), "--out", str(out)])
    err = capsys.readouterr().err
    if message is None:
        assert status == 0 and err == "" and len(list(out.iterdir())) == len(KINDS)
        return
    assert status == 2
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_bad_summary_and_many_kinds_in_one_file_are_errors(run_files, tmp_path, capsys):
    trace, _, _ = run_files
    bad = tmp_path / "s.json"
    bad.write_text("[1, 2]")
    assert main(["plot", str(trace), "--summary", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not a summary" in capsys.readouterr().err
    assert main(["plot", str(trace), "--out", str(tmp_path / "all.png")]) == 2
    assert "one PNG file holds one figure" in capsys.readouterr().err
    assert not list(tmp_path.glob("**/*.png"))


def test_expand_kinds():
    assert expand_kinds(["all"]) == list(KINDS)
    assert expand_kinds(["state", "trajectory"]) == ["trajectory", "state"]
    with pytest.raises(ValueError, match="unknown figure kind"):
        expand_kinds(["heading"])


def test_carriage_plot_shows_the_command_instead_of_pitch(tmp_path):
    events = [{"t": 0.1 * i, "seq": i, "kind": "sample", "x": 0.02 * i, "z": 1.0, "pitch_deg": 0.0,
               "altitude": 0.5, "command": 0.1 * (i % 3), "state": "q0"} for i in range(20)]
    run = run_from_events(events)
    assert not run.is_vehicle and run.ranges.size == 0
    paths = write_figures(run, tmp_path, ["pitch", "ranges"])
    assert all(p.read_bytes().startswith(PNG_MAGIC) for p in paths)
    with pytest.raises(PlotInputError, match="no sample events"):
        run_from_events([{"kind": "send", "t": 0.0}])


@pytest.mark.parametrize("name", ["x.jpg", "figs.svg"])
def test_an_out_with_another_file_extension_is_an_error_and_makes_no_folder(run_files, tmp_path, capsys, name):
    trace, _, _ = run_files
    out = tmp_path / name
    assert main(["plot", str(trace), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "folder or a .png file" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("phase", ["render", "rename"])
def test_a_failure_part_way_leaves_no_png_of_this_call(run_files, tmp_path, monkeypatch, phase):
    import os

    from aop.viz import plots
    trace, _, _ = run_files
    run = load_run(trace)
    out = tmp_path / "figs"
    calls = {"n": 0}
    if phase == "render":
        real = plots._render_png

        def flaky(fig, path):
            calls["n"] += 1
            if calls["n"] == 3:
                raise OSError(28, "No space left on device")
            return real(fig, path)
        monkeypatch.setattr(plots, "_render_png", flaky)
    else:
        real_replace = os.replace

        def flaky_replace(src, dst):
            calls["n"] += 1
            if calls["n"] == 3:
                raise OSError(28, "No space left on device")
            return real_replace(src, dst)
        monkeypatch.setattr(plots.os, "replace", flaky_replace)
    with pytest.raises(OSError):
        write_figures(run, out, ["all"])
    assert calls["n"] == 3
    assert not out.exists() or list(out.iterdir()) == []     # no PNG, no temporary file
    # A folder that was there before is kept, and still nothing of this call is in it.
    out.mkdir(exist_ok=True)
    calls["n"] = 0
    with pytest.raises(OSError):
        write_figures(run, out, ["all"])
    assert out.is_dir() and list(out.iterdir()) == []
