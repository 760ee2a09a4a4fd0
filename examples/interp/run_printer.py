"""Run the client/printer example: two agents settling a request with INFORM, REQUEST, UNREQUEST.

    python examples/interp/run_printer.py [--trace OUT.jsonl]

Builds the system on a two-transputer network, runs 1.5 s of virtual time and prints both minds.
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

from aop.lang import load_programs
from aop.runtime import Kernel, Network, Trace
from aop.runtime.system import AgentSpec, System

HERE = Path(__file__).resolve().parent


def _module(name: str):
    spec = importlib.util.spec_from_file_location(f"aop_example_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build(seed: int = 0, trace: Trace | None = None, paper: float | None = None) -> tuple[System, list]:
    """The example system and the list the printer's pages are reported to (times, s)."""
    programs = load_programs([HERE / "client.aop", HERE / "printer.aop"])
    agents = {a.name: (a, p) for p in programs for a in p.agents}
    kernel = Kernel(Network.from_dict({"processors": {"t0": {}, "t1": {}}, "links": [["t0", "t1"]],
                                       "placement": {"client": "t0", "printer": "t1"}}), trace=trace)
    pages: list[float] = []
    client, client_prog = agents["client"]
    printer, printer_prog = agents["printer"]
    specs = [AgentSpec(client, _module("client"), lines=client_prog.lines),
             AgentSpec(printer, _module("printer"), environment=pages, lines=printer_prog.lines,
                       beliefs=None if paper is None else {"paper": paper})]
    return System(kernel, specs, seed=seed), pages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trace", help="write the trace as JSON Lines")
    args = parser.parse_args()
    trace = Trace()
    system, pages = build(trace=trace)
    system.run(until=1.5)
    for agent in system.agents.values():
        print(agent.mind.dump())
    print(f"pages out at {pages}; messages {system.messages}; counters {system.counters()}")
    if args.trace:
        trace.write_jsonl(args.trace)


if __name__ == "__main__":
    main()
