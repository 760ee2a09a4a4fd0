"""Rerun recordings: read back with the `rerun` CLI, every documented entity present, the run's trace
unchanged by recording, and the .rrd written atomically."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from aop.runtime import Trace
from aop.scenario import load
from aop.scenario.build import build
from aop.scenario.runner import AgentTrace
from aop.viz.recording import CONDITIONAL_PATHS, ENTITY_PATHS, RecordingError, RunRecorder, record_scenario

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
QUIET = {**os.environ, "CI": "true"}     # rerun sends no analytics on CI


def _rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([RERUN, *args], capture_output=True, text=True, env=QUIET, timeout=120)


def _entities(path: Path) -> dict[str, str]:
    """Entity path → data columns, from `rerun rrd print`."""
    out = _rerun("rrd", "print", str(path))
    assert out.returncode == 0, out.stderr
    return {m.group(1): m.group(2) for m in re.finditer(r" - (/\S+) - data columns: \[([^\]]*)\]", out.stdout)}


@pytest.fixture(scope="module", autouse=True)
def _no_analytics():
    old = os.environ.get("CI")
    os.environ["CI"] = "true"
    yield
    if old is None:
        os.environ.pop("CI")
    else:
        os.environ["CI"] = old


@pytest.fixture(scope="module")
def steep_recording(tmp_path_factory) -> Path:
    """36 s of the steep cooperative run: terrain following, then collision avoidance (q3)."""
    path = tmp_path_factory.mktemp("rrd") / "steep.rrd"
    assert record_scenario(load("sim-steep-cooperative").with_overrides({"duration_s": 36.0}), path) == path
    return path


def test_recording_verifies_and_holds_every_documented_entity(steep_recording):
    verified = _rerun("rrd", "verify", str(steep_recording))
    assert verified.returncode == 0, verified.stderr
    entities = _entities(steep_recording)
    for pattern in set(ENTITY_PATHS) - CONDITIONAL_PATHS:
        regex = "^/" + re.sub(r"<[^>]+>", r"[^/]+", pattern) + "$"
        assert any(re.match(regex, e) for e in entities), f"no entity {pattern} in the recording"
    assert "Image:buffer" in entities["/map/grid"]
    assert "LineStrips2D:strips" in entities["/world/terrain"]
    assert "TextLog:text" in entities["/log/messages"]
    assert {f"/signals/range/R{i}" for i in (1, 2, 3)} <= set(entities)
    assert {"/network/cpu/pilot_t", "/network/cpu/mapper_t", "/network/link/pilot_t_to_mapper_t"} <= set(entities)


def test_recording_does_not_change_the_trace(tmp_path):
    scenario = load("sim-smooth-cooperative").with_overrides({"duration_s": 4.0})
    plain = AgentTrace()
    built = build(scenario, plain)
    built.kernel.run(until=scenario.duration_s)
    recorded = AgentTrace()
    built = build(scenario, recorded)
    recorder = RunRecorder(tmp_path / "r.rrd")
    before = len(recorded)                              # the initial beliefs, traced by build
    recorder.attach(built)
    built.kernel.run(until=scenario.duration_s)
    recorder.close()
    assert len(recorded) == len(plain) > 0 and recorded.sha256() == plain.sha256()
    assert recorder._events == len(recorded) - before            # every kept event was observed


def test_the_rrd_appears_only_when_closed_and_abort_leaves_nothing(tmp_path):
    built = build(load("tank-test1").with_overrides({"duration_s": 1.0}), AgentTrace())
    target = tmp_path / "t.rrd"
    recorder = RunRecorder(target)
    recorder.attach(built)
    built.kernel.run(until=1.0)
    assert not target.exists()
    recorder.close()
    assert target.is_file() and [p.name for p in tmp_path.iterdir()] == ["t.rrd"]

    other = RunRecorder(tmp_path / "aborted.rrd")
    other.attach(build(load("tank-test1").with_overrides({"duration_s": 1.0}), AgentTrace()))
    other.abort()
    assert [p.name for p in tmp_path.iterdir()] == ["t.rrd"]


def test_recorder_errors(tmp_path):
    with pytest.raises(RecordingError, match="no such folder"):
        RunRecorder(tmp_path / "missing" / "x.rrd")
    recorder = RunRecorder(tmp_path / "x.rrd")
    built = build(load("tank-test1").with_overrides({"duration_s": 1.0}), None)
    with pytest.raises(RecordingError, match="needs the kernel's trace"):
        recorder.attach(built)
    recorder.abort()
    assert not any(tmp_path.iterdir())
