"""The race fixture shared by the verify tests: two buyers who each choose (an OR) to ask the seller
at t = 0 or not, so a search of every schedule ends in four states; and the end states a search
reaches (the agents' mental states, for comparing reductions with the full search)."""

from __future__ import annotations

import json
from pathlib import Path

from aop.scenario.system_schema import load_system
from aop.verify.explore import Explorer

RACE_BUYER = """
agent {name} period 1 s
beliefs:
    B(wants, widget)
rules:
    COMMIT(true, B(wants, ?i) and not B(asked(?i)) and not B(later(?i)), ({name}, shop(?i)))
macro shop(item):
    DO BELIEVE(asked(item)) THEN DO REQUEST(seller, reserve(item)) OR BELIEVE(later(item))
"""
RACE_SELLER = """
extern agent buyer_a, buyer_b
agent seller period 1 s
beliefs:
    B(stock(widget), 1)
rules:
    COMMIT(REQUEST(?c, reserve(?i)), B(stock(?i), ?n) and ?n > 0, (?c, INFORM(?c, reserved(?i))))
"""


def write_race(folder: Path) -> Path:
    """The race system written into `folder`; its scenario's path."""
    (folder / "race.aop").write_text("extern agent seller\n" + RACE_BUYER.format(name="buyer_a")
                                     + RACE_BUYER.format(name="buyer_b"))
    (folder / "seller.aop").write_text(RACE_SELLER)
    (folder / "race.toml").write_text(
        'kind = "system"\nduration = "1 s"\nprograms = ["race.aop", "seller.aop"]\n'
        '[agents.seller]\ntransputer = "t0"\n[agents.buyer_a]\ntransputer = "t1"\n'
        '[agents.buyer_b]\ntransputer = "t2"\n[network]\nprocessors = { t0 = {}, t1 = {}, t2 = {} }\n'
        'links = [["t0", "t1"], ["t0", "t2"]]\n')
    return folder / "race.toml"


def end_states(system: Path, **options) -> tuple[int, set]:
    """The runs of a complete search of `system` (Explorer options) and its distinct end states."""
    seen: set = set()

    def end(kernel, system, outcome):
        if not outcome.pruned:
            seen.add(json.dumps({name: agent.interp.mind.snapshot() for name, agent in system.agents.items()},
                                sort_keys=True, default=str))
    report = Explorer(load_system(system), on_run_end=end, **options).explore()
    assert report.complete
    return report.runs, seen
