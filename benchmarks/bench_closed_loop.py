"""The closed loop's speed: simulated seconds per CPU second for sim-steep-cooperative.

Ours: the whole system — three agents interpreted on their transputers, ABCM/1 messages over the
links, the plant, sonar, navigation filter and occupancy grid, and the agent-level trace hashed.
Anchor: the plain-Python reference loop (agents/reference_loop.py: the same laws, automaton, sonar,
vehicle and grid, no kernel, no agents, no trace) on the same terrain for the same simulated time.
"""

from __future__ import annotations

import numpy as np

from common import best_time, row

from aop.agents.reference_loop import run_reference
from aop.scenario import load
from aop.scenario.build import derive_seeds, make_terrain
from aop.scenario.runner import run_scenario


def benchmarks(quick: bool) -> list[dict]:
    """Row `closed_loop.realtime_factor` (simulated time / CPU time) with the reference loop as anchor."""
    seconds = 60.0 if quick else 300.0
    scenario = load("sim-steep-cooperative").with_overrides({"duration_s": seconds})
    sim_time = {}

    def ours() -> None:
        sim_time["ours"] = run_scenario(scenario).summary["sim_time_s"]

    terrain = make_terrain(scenario, derive_seeds(scenario.seed)["terrain"])

    def reference() -> None:
        trajectory = run_reference(terrain, "cooperative", duration=seconds, seed=scenario.seed)
        sim_time["reference"] = float(np.asarray(trajectory.t)[-1])

    repeat = 1 if quick else 2
    wall = best_time(ours, repeat)
    wall_reference = best_time(reference, repeat)
    return [row("closed_loop.realtime_factor", sim_time["ours"] / wall, "x real time",
                anchor="plain-Python reference loop (agents/reference_loop.py)",
                anchor_value=sim_time["reference"] / wall_reference)]
