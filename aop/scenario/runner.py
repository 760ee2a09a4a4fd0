"""Run a scenario: build it, run the kernel to the end (or a collision), compute the summary, and
write the trace and the summary atomically.

    from aop.scenario import load
    from aop.scenario.runner import run_scenario
    result = run_scenario(load("sim-steep-cooperative"), trace_path="run.jsonl", summary_path="run.json")
    result.summary["min_clearance_m"], result.trajectory["z"]

The trace holds agent-level events only (`TRACE_KINDS`; docs/running.md lists their fields): the
kernel's own rendezvous, timer, link and process events are left out, so a trace reads as what the
agents did and costs little. Its SHA-256 is computed as it is written, whether or not a file is
asked for, and is the summary's `trace_sha256`.

Outputs: each file is written under a temporary name in its own folder and renamed into place only
when the whole run succeeded, so a failed or interrupted run (Ctrl-C) leaves no output file at all —
not even a partial trace — and an older file of the same name is kept.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from aop.outputs import OutputWriteError, RunOutputs
from aop.runtime import StopReason, Trace
from aop.runtime.deadlock import stuck_after_run
from aop.scenario import metrics
from aop.scenario.build import BuiltSystem, build
from aop.scenario.schema import Scenario

TRACE_KINDS = frozenset({"send", "receive", "belief", "forget", "commit", "refuse", "drop", "done",
                         "action", "state", "pilot", "sample", "collision", "fault", "deadline_miss",
                         "mailbox_overflow", "tick_work_exceeded", "surface", "watchdog", "mutual_wait"})
"""The event kinds a run's trace holds (agent level); every other kind is dropped before encoding."""

SUMMARY_KEYS = ("scenario", "seed", "sim_time_s", "wall_time_s", "realtime_factor", "distance_m",
                "collided", "collision_time_s", "min_clearance_m", "mean_altitude_m",
                "altitude_rms_error_m", "pitch_reversals", "messages", "deadline_misses",
                "state_time_s", "faults", "trace_sha256", "hull_radius_m", "surfaced", "surface_time_s",
                "altitude_p05_m", "altitude_p50_m", "altitude_p95_m", "max_pitch_deg", "course_fraction")
NEW_SUMMARY_KEYS = SUMMARY_KEYS[SUMMARY_KEYS.index("surfaced"):]
"""The keys that make every failure visible (docs/metrics.md); also columns of a sweep's rows."""

PROGRESS_INTERVAL_S = 1.0    # simulated seconds between progress reports


class RunFailure(RuntimeError):
    """The simulation itself failed (a deadlock or a process error): a bug, not bad input.
    `report` is the readable account (several lines)."""

    def __init__(self, report: str):
        super().__init__(report)
        self.report = report


class SimulationDeadlock(RunFailure):
    """Nothing could run and no timer was pending, or (checked between progress slices) some
    processes are blocked for ever on each other while the world clock goes on: `report` lists each
    blocked process, what it waits on and the wait-for cycle; `deadlock` is that report object (a
    Deadlock; aop.runtime.deadlock's PartialDeadlock for the second case)."""

    def __init__(self, report: str, deadlock: Any = None):
        super().__init__(report)
        self.deadlock = deadlock


class RunawayAgent(RunFailure):
    """A primitive action charged more virtual CPU than its agent's budget (`agent`, `action`)."""

    def __init__(self, report: str, agent: str, action: str):
        super().__init__(report)
        self.agent = agent
        self.action = action


class PlantDiverged(RunFailure):
    """The plant left the envelope where its model holds (plants.vehicle.VehicleDiverged): what the
    run would report past that point means nothing, so it stops with this error. `time` (s)."""

    def __init__(self, report: str, time: float):
        super().__init__(report)
        self.time = time


class AgentTrace(Trace):
    """A Trace that records only the kinds in `kinds` (DESIGN.md: choose what the run's trace holds)."""

    def __init__(self, stream=None, keep: bool = False, kinds: frozenset[str] = TRACE_KINDS):
        super().__init__(stream=stream, keep=keep)
        self.kinds = kinds

    def record(self, t: float, kind: str, fields: dict) -> dict | None:  # type: ignore[override]
        if kind not in self.kinds:
            return None
        if kind == "receive":   # the message was traced in full when sent: name it by its id
            msg = fields["msg"]
            fields = {"id": msg.msg_id, "from": msg.sender, "to": msg.receiver}
        return super().record(t, kind, fields)


@dataclass
class RunResult:
    """What a run gives: the summary dict (DESIGN.md §6 keys), the true trajectory (arrays t, x, z,
    pitch), the maneuver-state log, the built system (for inspection) and the trace recorder."""

    summary: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    states: list[tuple[float, str]]
    built: BuiltSystem
    trace: AgentTrace = field(repr=False)


def run_scenario(scenario: Scenario, *, trace_path: str | os.PathLike[str] | None = None,
                 summary_path: str | os.PathLike[str] | None = None,
                 progress: Callable[[float, float, float], None] | None = None,
                 keep_trace: bool = False, recorder: Any = None, faults: Sequence[str] = (),
                 schedule: Any = None) -> RunResult:
    """Run `scenario` to `duration_s` or its first collision and return the RunResult.

    `trace_path` / `summary_path`: files to write (atomically, only on success). `progress(sim_time,
    duration, wall_elapsed)` is called about every simulated second. `keep_trace=True` keeps the
    events in memory (`result.trace.events`). `recorder` (an `aop.viz.recording.RunRecorder`) is
    attached to the built system and closed on success, aborted on failure. Raises the bad-input errors of `build` (InputError,
    DiagnosticError, RunInputError, ScenarioError), OSError for an output that cannot be written
    (before the run starts), RunFailure if the simulation deadlocks; KeyboardInterrupt passes
    through after the temporary files are removed. `faults`: fault specs injected besides the
    scenario's [[faults]] (FaultSpecError when bad). Raises SimulationDeadlock on a deadlock,
    RunawayAgent on a runaway action, RunFailure on another process failure (all RunFailure).
    `schedule`: an aop.verify.control.Controller taking the run's decisions (build's).
    """
    try:
        with RunOutputs(trace_path, summary_path) as outputs:
            trace = AgentTrace(stream=outputs.trace_stream, keep=keep_trace)
            built = build(scenario, trace, faults) if schedule is None else build(scenario, trace, faults, schedule)
            if recorder is not None:
                recorder.attach(built)
            wall_start = time.perf_counter()
            _run_kernel(built, progress, wall_start)
            wall = time.perf_counter() - wall_start
            summary = summarize_run(built, trace, wall)
            outputs.commit(summary)
        if recorder is not None:
            recorder.close()
            recorder = None
        pilot = built.pilot
        return RunResult(summary, built.world.trajectory(), list(pilot.states) if pilot else [], built, trace)
    finally:
        if recorder is not None:
            recorder.abort()


def _run_kernel(built: BuiltSystem, progress, wall_start: float) -> None:
    """Run the kernel in slices of PROGRESS_INTERVAL_S simulated seconds up to the duration; after
    each slice look for a partial deadlock (aop.runtime.deadlock) and raise SimulationDeadlock."""
    duration = built.duration_s
    kernel = built.kernel
    t = 0.0
    while t < duration:
        t = min(duration, t + PROGRESS_INTERVAL_S)
        result = _run_slice(kernel, t)
        # the world clock always has a timer pending, so the kernel never sees processes blocked on
        # each other for ever: look for them between slices (read only, once per simulated second);
        # a mutual wait of agents halts the kernel the instant it forms
        stuck = stuck_after_run(kernel, result, built.system.bus.now_waits)
        if stuck is not None:
            raise SimulationDeadlock(f"the simulation deadlocked: {stuck}", stuck)
        if result.reason is StopReason.STOPPED:
            break
        if progress is not None:
            progress(kernel.now, duration, time.perf_counter() - wall_start)
    if progress is not None:
        progress(kernel.now, duration, time.perf_counter() - wall_start)


def _run_slice(kernel: Any, until: float) -> Any:
    """`kernel.run(until=...)`, a failed process turned into the RunFailure that says what failed."""
    from aop.plants.vehicle import VehicleDiverged
    from aop.runtime import ProcessFailed
    from aop.runtime.errors import RunawayAction

    try:
        return kernel.run(until=until)
    except ProcessFailed as error:
        cause = error.original
        if isinstance(cause, VehicleDiverged):
            raise PlantDiverged(str(cause), cause.time) from error
        if isinstance(cause, OutputWriteError):   # the trace could not be written (a full disk): no bug
            raise cause from None
        if isinstance(cause, RunawayAction):
            raise RunawayAgent(f"runaway agent at t={error.time:.6g} s: {cause}", cause.agent, cause.action) from error
        raise RunFailure(f"the simulation failed: {error}") from error


def summarize_run(built: BuiltSystem, trace: Trace, wall_time_s: float) -> dict[str, Any]:
    """The summary of a finished run, with every key of DESIGN.md §6 (docs/running.md, docs/metrics.md)."""
    scenario, world, terrain = built.scenario, built.world, built.terrain
    trajectory = world.trajectory()
    pilot = built.pilot
    states = pilot.states if pilot is not None else []
    m = metrics.summarize(trajectory["t"], trajectory["x"], trajectory["z"], trajectory["pitch"],
                          altitude=terrain.altitude, distance=terrain.distance,
                          reference_altitude_m=scenario.guidance.z0_m,
                          states=[s for _, s in states], state_times=[t for t, _ in states],
                          hull_radius_m=scenario.plant.hull_radius_m, clearance=terrain.clearance,
                          surface_depth_m=terrain.surface, course_x=terrain.x_range)
    problems = metrics.contradictions(m, hull_radius_m=scenario.plant.hull_radius_m,
                                      max_pitch_deg_limit=_pitch_limit_deg(world),
                                      course_length_m=terrain.x_range[1] - terrain.x_range[0])
    if problems:   # a metric that disagrees with another is a bug, never a result
        raise RunFailure("the run's summary contradicts itself: " + "; ".join(problems))
    sim_time = float(m["sim_time_s"])
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else math.inf,
        **{k: m[k] for k in ("distance_m", "collided", "collision_time_s", "min_clearance_m",
                             "mean_altitude_m", "altitude_rms_error_m", "pitch_reversals", "state_time_s")},
        "messages": built.system.messages,
        "deadline_misses": built.system.deadline_misses,
        "faults": built.faults.summary() if built.faults is not None else [],
        "trace_sha256": trace.sha256(),
        "hull_radius_m": scenario.plant.hull_radius_m,
        **{k: m[k] for k in NEW_SUMMARY_KEYS},
    }
    return {key: _json_ready(summary[key]) for key in SUMMARY_KEYS}


def _pitch_limit_deg(world: Any) -> float:
    """The largest |pitch| the plant's model allows (deg): the vehicle's envelope, 0 for the carriage."""
    return math.degrees(world.vehicle.params.max_pitch) if world.vehicle is not None else 0.0


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    return value
