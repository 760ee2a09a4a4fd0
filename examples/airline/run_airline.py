"""Run the airline example: a service agent of AGENT0's kind and its customers, over a morning.

    python examples/airline/run_airline.py [--trace OUT.jsonl]

Builds the system (every agent on one transputer), runs from midnight to 11:00 of virtual time,
prints the commitment events of the day and the airline's mind.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from aop.lang import load_programs
from aop.runtime import Kernel, Trace
from aop.runtime.mental import show_value
from aop.runtime.system import AgentSpec, System

HERE = Path(__file__).resolve().parent
END_S = 11 * 3600.0
"""The run ends at 11:00 (the clock counts seconds from midnight)."""

OUTCOMES = ("commit", "refuse", "drop", "failed", "done")


def _bindings():
    spec = importlib.util.spec_from_file_location("aop_example_airline", HERE / "airline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build(seed: int = 0, trace: Trace | None = None) -> tuple[System, list]:
    """The example system and the list the gate printer reports passes to: (time s, passenger, flight)."""
    programs = load_programs([HERE / "airline.aop", HERE / "customers.aop"])
    passes: list[tuple[float, str, str]] = []
    specs = []
    for program in programs:
        for agent in program.agents:
            if agent.name == "airline":
                specs.append(AgentSpec(agent, _bindings(), environment=passes, lines=program.lines))
            else:
                specs.append(AgentSpec(agent, lines=program.lines))
    return System(Kernel(trace=trace), specs, seed=seed), passes


def clock(t: float) -> str:
    """Seconds since midnight as h:mm:ss."""
    t = round(t)
    return f"{t // 3600:d}:{t % 3600 // 60:02d}:{t % 60:02d}"


def value(v):
    """A value read back from the trace (JSON lists) as the runtime writes it (tuples)."""
    return tuple(value(x) for x in v) if isinstance(v, list) else v


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trace", help="write the trace as JSON Lines")
    args = parser.parse_args()
    trace = Trace()
    system, passes = build(trace=trace)
    system.run(until=END_S)
    for e in trace:
        if e["kind"] in OUTCOMES:
            due = f" due {clock(e['due'])}" if "due" in e else ""
            why = f" ({e['why']})" if e.get("why") else ""
            print(f"{clock(e['t'])}  {e['agent']:8s} {e['kind']:7s} {show_value(value(e['action']))}{due}{why}")
    print(system.agents["airline"].mind.dump())
    print("boarding passes printed:", [(clock(t), c, f) for t, c, f in passes])
    if args.trace:
        trace.write_jsonl(args.trace)


if __name__ == "__main__":
    main()
