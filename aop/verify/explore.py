"""The search: stateless re-execution of an agent system over its schedules, depth first.

Each run builds the system afresh and runs it under a `Controller` that replays a prefix of picks
and then takes option 0 at every new decision. After a run, every new decision's other options
to explore (all of them, or the persistent set of aop.verify.reduction) are pushed as new prefixes
on a stack, deepest last, so the next run branches at the deepest open choice. The kernel is
driven one instant at a time (`run(until=next event time)`), so that properties are checked at
every instant boundary and, with reduction, the state at the end of an instant that held a
decision is hashed (aop.verify.statehash): a state already reached is not explored again.
"""

from __future__ import annotations

import resource
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from aop.runtime import StopReason
from aop.runtime.deadlock import find_partial_deadlock

from .control import READY, Controller, Decision
from .dpor import Frame, StepRecorder, dependent, has_couriers, races
from .monitor import Monitor, MonitorTrace, Violation
from .properties import Property
from .reduction import Footprints
from .statehash import state_digest

PARTIAL_DEADLOCK_INTERVAL_S = 1.0
"""How often (virtual seconds) a run looks for processes blocked for ever on each other, as `aop run` does."""


class _Stop(Exception):
    """Raised from a decision to end a run at once (a violation seen at a decision)."""


@dataclass
class RunOutcome:
    """One explored run: its decisions (up to where it stopped), the violation if any, whether it
    was cut because its state had been explored before, and the virtual time it reached."""

    decisions: list[Decision]
    violation: Violation | None
    pruned: bool
    end_time: float


@dataclass
class Report:
    """What a search found. `complete`: every schedule up to the horizon was covered (no
    --max-runs cut). `counterexample`: the shortest violating run found (fewest decisions)."""

    system: str
    horizon_s: float
    reduction: bool
    por: bool = True
    hashing: bool = True
    dpor: bool = False
    runs: int = 0
    pruned: int = 0
    decisions: int = 0
    max_depth: int = 0
    states: int = 0
    complete: bool = True
    violations: int = 0
    counterexample: RunOutcome | None = None
    wall_s: float = 0.0
    peak_rss_mb: float = 0.0
    properties: list[str] = field(default_factory=list)

    def summary(self) -> dict:
        cx = self.counterexample
        return {"system": self.system, "horizon_s": self.horizon_s, "reduction": self.reduction,
                "partial_order_reduction": self.por, "state_hashing": self.hashing,
                "dynamic_partial_order_reduction": self.dpor,
                "runs": self.runs, "pruned_runs": self.pruned, "decisions": self.decisions,
                "max_depth": self.max_depth, "states_hashed": self.states, "complete": self.complete,
                "violating_runs": self.violations, "wall_s": self.wall_s, "peak_rss_mb": self.peak_rss_mb,
                "properties": self.properties,
                "violation": None if cx is None else {"kind": cx.violation.kind, "time": cx.violation.time,
                                                      "message": cx.violation.message,
                                                      "decisions": len(cx.decisions)}}


def _tally(report: "Report", outcome: "RunOutcome") -> None:
    """Count one explored run into the search's report, keeping the shortest counterexample."""
    report.runs += 1
    report.decisions += len(outcome.decisions)
    report.max_depth = max(report.max_depth, len(outcome.decisions))
    report.pruned += outcome.pruned
    if outcome.violation is not None:
        report.violations += 1
        best = report.counterexample
        if best is None or len(outcome.decisions) < len(best.decisions):
            report.counterexample = outcome


class Explorer:
    """Explore the schedules of `scenario` (a SystemScenario) up to `until` seconds (default: its
    duration), checking `properties` (deadlock and runaway always)."""

    def __init__(self, scenario: Any, properties: list[Property] = (), *, until: float | None = None,
                 max_runs: int | None = None, reduction: bool = True, por: bool | None = None,
                 hashing: bool | None = None, progress: Callable[[Report], None] | None = None,
                 on_run_end: Callable[[Any, Any, RunOutcome], None] | None = None,
                 faults: tuple[str, ...] = (), dpor: bool = False):
        self.scenario = scenario
        self.properties = list(properties)
        # a vehicle scenario (aop.scenario.Scenario) runs as `aop run` builds it, with its faults
        self.vehicle = hasattr(scenario, "duration_s")
        self.faults = tuple(faults)
        duration = scenario.duration_s if self.vehicle else scenario.duration
        self.horizon = float(until if until is not None else duration)
        self.max_runs = max_runs
        self.por = reduction if por is None else por              # (a) the footprint reduction
        self.hashing = reduction if hashing is None else hashing  # (b) pruning revisited states
        self.reduction = self.por or self.hashing
        self.dpor = dpor                  # the dynamic reduction with sleep sets instead (aop.verify.dpor)
        self.progress = progress
        self.visited: set[str] = set()
        self.on_run_end = on_run_end      # (kernel, system, outcome) after each run (tests look at end states)

    # ----- one run ---------------------------------------------------------------------------
    def run_once(self, prefix: list[int], *, trace_stream: Any = None, stop_on_violation: bool = True,
                 prune: bool = True, controller: Controller | None = None, recorder: Any = None) -> RunOutcome:
        """Run once under `prefix`; stop at the first violation (or not), prune revisited states (or not).
        `controller`: one of the DPOR search's (it records the steps; no footprint reduction then).
        `recorder`: an aop.viz.recording.RunRecorder recording this run of a vehicle scenario."""
        from aop.scenario.runner import TRACE_KINDS, RunFailure, _run_slice
        from aop.system_run import SYSTEM_TRACE_KINDS, build_system

        monitor = Monitor(self.properties)
        dynamic = controller is not None
        controller = controller if dynamic else Controller(prefix)
        if self.vehicle:
            from aop.scenario.build import build

            trace = MonitorTrace(monitor, stream=trace_stream, kinds=TRACE_KINDS)
            built = build(self.scenario, trace, self.faults, controller)
            _observe_commands(built, monitor)
            if recorder is not None:
                recorder.attach(built)
        else:
            kinds = SYSTEM_TRACE_KINDS | ({"mind"} if self.scenario.trace_minds else set())
            trace = MonitorTrace(monitor, stream=trace_stream, kinds=frozenset(kinds))
            built = build_system(self.scenario, trace, controller)
        kernel, system = built.kernel, built.system
        monitor.attach(system)
        if dynamic:
            controller.attach(kernel, system)
        elif self.por:
            controller.reducer = Footprints(system).persistent_set

        def at_decision(decision: Decision) -> None:
            if monitor.check(kernel.now) is not None and stop_on_violation:
                raise _Stop
        controller.on_decision = at_decision

        horizon = self.horizon
        next_partial = PARTIAL_DEADLOCK_INTERVAL_S
        hashed_upto = len(prefix)          # decisions before this were hashed by earlier runs
        pruned = False
        violation = None
        try:
            while True:
                heap = kernel._heap
                if not heap or heap[0][0] > horizon:
                    result = _run_slice(kernel, horizon)
                    if result.reason is StopReason.DEADLOCK:
                        violation = Violation("deadlock", kernel.now, result.message)
                    break
                result = _run_slice(kernel, heap[0][0])
                if result.reason is StopReason.DEADLOCK:
                    violation = Violation("deadlock", kernel.now, result.message)
                    break
                if result.reason is StopReason.STOPPED:      # a vehicle's end, or a mutual wait
                    waits = getattr(getattr(system, "bus", None), "now_waits", None)
                    if waits is not None and waits.found is not None:
                        violation = Violation("deadlock", kernel.now, str(waits.found))
                    break
                if monitor.check(kernel.now) is not None and stop_on_violation:
                    break
                if kernel.now >= next_partial:
                    next_partial = kernel.now + PARTIAL_DEADLOCK_INTERVAL_S
                    partial = find_partial_deadlock(kernel)
                    if partial is not None:
                        violation = Violation("deadlock", kernel.now, str(partial))
                        break
                if prune and self.hashing and len(controller.decisions) > hashed_upto:
                    hashed_upto = len(controller.decisions)
                    digest = state_digest(kernel, system, monitor.state())
                    if digest is not None:
                        if digest in self.visited:
                            pruned = True
                            break
                        self.visited.add(digest)
        except _Stop:
            pass
        except _SleepBlocked:
            pruned = True           # every ready process asleep: its continuations are explored elsewhere
        except RunFailure as error:
            from aop.scenario.runner import RunawayAgent
            kind = "runaway" if isinstance(error, RunawayAgent) else "failed"
            violation = Violation(kind, kernel.now, str(error))
        if violation is None and not pruned:
            violation = monitor.check(kernel.now, force=True)
        if violation is None:
            violation = monitor.violation
        outcome = RunOutcome(controller.decisions, violation, pruned, kernel.now)
        if self.on_run_end is not None:
            self.on_run_end(kernel, system, outcome)
        return outcome

    # ----- the search ------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.scenario.name

    def explore(self, roots: list[list[int]] | None = None, split: int | None = None) -> Report:
        """Search every schedule (below the prefixes `roots`, default: all). With `split`, stop as
        soon as that many prefixes are open and leave them in `self.open_prefixes` (the subtrees
        aop.verify.distributed hands to workers); the report then covers the runs made so far."""
        self.open_prefixes: list[list[int]] = []
        report = Report(self.scenario.name, self.horizon, self.reduction, self.por, self.hashing,
                        properties=[p.describe() for p in self.properties])
        if self.dpor:
            report.por, report.reduction, report.dpor = False, True, True
            return self._explore_dpor(report)
        start = time.perf_counter()
        stack: list[list[int]] = [list(r) for r in roots] if roots is not None else [[]]
        last_progress = start
        while stack:
            if split is not None and len(stack) >= split:
                self.open_prefixes = stack
                break
            if self.max_runs is not None and report.runs >= self.max_runs:
                report.complete = False
                break
            prefix = stack.pop()
            outcome = self.run_once(prefix)
            _tally(report, outcome)
            picks = [d.pick for d in outcome.decisions]
            for i in range(len(prefix), len(outcome.decisions)):
                d = outcome.decisions[i]
                for j in reversed(d.explore):
                    if j != d.pick:
                        stack.append(picks[:i] + [j])
            now = time.perf_counter()
            if self.progress is not None and now - last_progress > 0.5:
                last_progress = now
                report.wall_s = now - start
                report.states = len(self.visited)
                self.progress(report)
        return self._finish(report, start)

    def _finish(self, report: Report, start: float) -> Report:
        report.wall_s = time.perf_counter() - start
        report.states = len(self.visited)
        report.peak_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        if sys.platform == "darwin":
            report.peak_rss_mb /= 1024.0
        return report

    def _explore_dpor(self, report: Report) -> Report:
        """Depth first over the current path's frames (aop.verify.dpor): run, add the races'
        reversals to the backtrack sets, branch at the deepest frame with an option left that is
        neither done nor asleep."""
        start = last_progress = time.perf_counter()
        frames: list[Frame] = []
        while True:
            if self.max_runs is not None and report.runs >= self.max_runs:
                report.complete = False
                break
            controller = _DporController(frames)
            outcome = self.run_once([f.pick for f in frames], controller=controller)
            _tally(report, outcome)
            for i in range(len(frames), len(outcome.decisions)):
                d = outcome.decisions[i]
                every = d.kind != READY
                frames.append(Frame(d.kind, d.n, d.options, d.pick, set(range(d.n)) if every else {d.pick},
                                    {d.pick}, {}, controller.sleeps[i] if i < len(controller.sleeps) else {}))
            steps = controller.recorder.steps if controller.recorder is not None else []
            if steps and outcome.violation is not None:
                steps[-1].tokens = None     # a step cut short: what the rest of it would touch is unknown
            for step in steps:
                if step.frame is not None and step.frame < len(frames):
                    frame = frames[step.frame]
                    frame.done_prints.setdefault(frame.pick, step.footprint)
            del frames[len(outcome.decisions):]
            races(steps, frames)
            while frames:
                frame = frames[-1]
                asleep = {k for k, name in enumerate(frame.options) if frame.kind == READY and name in frame.sleep}
                left = sorted(frame.backtrack - frame.done - asleep)
                if left:
                    frame.pick = left[0]
                    frame.done.add(left[0])
                    break
                frames.pop()
            if not frames:
                break
            now = time.perf_counter()
            if self.progress is not None and now - last_progress > 0.5:
                last_progress = now
                report.wall_s = now - start
                self.progress(report)
        return self._finish(report, start)


class _SleepBlocked(Exception):
    """Raised at a READY decision whose every option is asleep (aop.verify.dpor)."""


class _DporController(Controller):
    """The controller of one DPOR run: replays the frames' picks, keeps the sleep set, records the
    steps; beyond the frames it takes the first option that is not asleep."""

    def __init__(self, frames: list[Frame]):
        super().__init__([f.pick for f in frames])
        self.frames = frames
        self.asleep: dict[str, Any] = {}
        self.sleeps: list[dict] = []       # the sleep set on entry to each decision
        self.recorder: StepRecorder | None = None

    def attach(self, kernel: Any, system: Any) -> None:
        self.recorder = StepRecorder(kernel, system, bus_peers_wide=not has_couriers(kernel))
        self.recorder.on_step = self._wake

    def _wake(self, step: Any) -> None:
        asleep = self.asleep
        if asleep:
            footprint = step.footprint
            for name in [n for n, f in asleep.items() if n == step.proc or dependent(f, footprint)]:
                del asleep[name]

    def _ready_pick(self, n: int) -> int:
        i = len(self.decisions)
        if self.recorder is not None:
            self.recorder.flush()
        options = tuple(p.name for p, _ in self.kernel._ready)
        self.sleeps.append(dict(self.asleep))
        if i < len(self.prefix):
            pick = self.prefix[i]
        else:
            awake = [k for k, name in enumerate(options) if name not in self.asleep]
            if not awake:
                raise _SleepBlocked
            pick = awake[0]
        pick = self._decide(READY, n, "kernel", options, None, default=pick)
        if i < len(self.frames):            # the explored siblings sleep in this branch
            frame = self.frames[i]
            for k in frame.done:
                if k != pick and k in frame.done_prints:
                    self.asleep[frame.options[k]] = frame.done_prints[k]
        self.asleep.pop(options[pick], None)
        if self.recorder is not None:
            self.recorder.pending_frame = i
        return pick

    def _or_pick(self, agent: str, n: int) -> int:
        self.sleeps.append(dict(self.asleep))
        return super()._or_pick(agent, n)

    def drop(self, pair: str, lose: bool) -> bool:
        self.sleeps.append(dict(self.asleep))
        return super().drop(pair, lose)


def _observe_commands(built: Any, monitor: Monitor) -> None:
    """Tell the monitor of each command the vehicle's actuators take from the pilot (the plant's
    side of the "pilot -> plant" channel): `send pilot to plant every T` counts them."""
    world = built.world
    command = world.command
    kernel = built.kernel

    def take(cmd: Any) -> Any:
        monitor.sent("pilot", "plant", kernel.now)
        return command(cmd)
    world.command = take


__all__ = ["Explorer", "Report", "RunOutcome"]
