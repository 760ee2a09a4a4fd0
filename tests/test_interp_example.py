"""Load-time binding errors, the client/printer example, and reproducible traces."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from aop.lang import DiagnosticError, parse_source
from aop.runtime import Kernel, Trace
from aop.runtime.bindings import Actions
from aop.runtime.system import AgentSpec, System

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "interp" / "run_printer.py"


def _example():
    spec = importlib.util.spec_from_file_location("run_printer_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SOURCE = """agent pilot period 0.4 s
capabilities:
    CAN(set.pitch(?x))
action set.pitch(theta)
action emerge()
"""


def _build(actions: Actions) -> None:
    program = parse_source(SOURCE, "pilot.aop")
    System(Kernel(), [AgentSpec(program.agents[0], actions, lines=program.lines)])


def test_binding_errors_are_located_at_the_aop_line_all_at_once():
    actions = Actions("pilot")

    @actions.primitive("set.pitch")
    def set_pitch(ctx, angle):                 # wrong parameter name
        pass

    @actions.primitive("dive")                 # not declared
    def dive(ctx):
        pass
    with pytest.raises(DiagnosticError) as info:
        _build(actions)                        # and emerge has no binding
    text = str(info.value)
    assert "pilot.aop:4:1: error: binding of 'set.pitch'" in text and "def set_pitch(ctx, theta)" in text
    assert "pilot.aop:5:8: error: action 'emerge' of agent 'pilot' has no Python binding" in text
    assert "pilot.aop:1:7: error: Python binding 'dive'" in text
    assert "action set.pitch(theta)\n^" in text       # the source line and a caret


def test_a_binding_with_the_wrong_parameter_count_is_an_error():
    actions = Actions("pilot")
    actions.primitive("set.pitch")(lambda ctx: None)
    actions.primitive("emerge")(lambda ctx: None)
    with pytest.raises(DiagnosticError, match="declaration has 1 parameter"):
        _build(actions)


def test_bound_primitives_get_their_arguments_and_the_environment():
    calls: list = []
    actions = Actions("pilot")

    @actions.primitive("set.pitch")
    def set_pitch(ctx, theta):
        ctx.env.append((ctx.agent, theta, ctx.now))

    @actions.primitive("emerge")
    def emerge(ctx):
        pass
    program = parse_source(SOURCE + "commitments:\n    OBL(pilot, set.pitch(0.25))\n", "pilot.aop")
    kernel = Kernel()
    system = System(kernel, [AgentSpec(program.agents[0], actions, environment=calls, lines=program.lines)])
    system.step()
    assert calls == [("pilot", 0.25, 0.0)]


def test_the_client_printer_example_settles_the_request():
    trace = Trace()
    system, pages = _example().build(trace=trace)
    system.run(until=1.5)
    client, printer = system.agents["client"].mind, system.agents["printer"].mind
    # the job started, the client cancelled after the first page report, the printer stopped
    assert client.believes("cancelled", True)
    assert client.belief("printed") == 1.0 and client.beliefs.get("printed").source == "printer"
    assert printer.belief("printed") == 2.0 and printer.belief("paper") == 8.0
    assert len(pages) == 2
    job = [c for c in printer.commitments.ended if c.action == "print.job"]
    assert job[0].status == "dropped" and job[0].why == "unrequested by client"
    assert not client.believes("job.done")
    kinds = {e["kind"] for e in trace}
    assert {"tick", "receive", "send", "belief", "commit", "drop", "action", "done"} <= kinds
    performatives = [e["msg"]["performative"] for e in trace.of_kind("send")]
    assert performatives == ["INFORM", "REQUEST", "INFORM", "UNREQUEST", "INFORM"]
    assert client.believes("job.cancelled", True)


def test_the_printer_refuses_a_job_it_lacks_paper_for():
    trace = Trace()
    system, pages = _example().build(trace=trace, paper=2.0)
    system.run(until=1.0)
    printer = system.agents["printer"].mind
    refused = [c for c in printer.commitments.ended if c.status == "refused"]
    assert [c.action for c in refused] == ["print.job"] and pages == []
    assert trace.of_kind("refuse")


def test_the_same_seed_gives_byte_identical_traces():
    def run(seed: int) -> bytes:
        trace = Trace()
        system, _ = _example().build(seed=seed, trace=trace)
        system.run(until=1.0)
        return trace.to_jsonl_bytes()
    assert run(3) == run(3)


SHOP = Path(__file__).resolve().parent.parent / "examples" / "shop"


def _shop(budget: float | None = None, trace: Trace | None = None) -> System:
    from aop.lang import load_programs
    programs = load_programs([SHOP / "customer.aop", SHOP / "shopkeeper.aop"])
    specs = [AgentSpec(a, None, lines=p.lines,
                       beliefs={"budget": budget} if budget is not None and a.name == "customer" else None)
             for p in programs for a in p.agents]
    return System(Kernel(trace=trace), specs)


def test_the_shop_example_sells_bread_within_budget():
    trace = Trace()
    system = _shop(trace=trace)
    system.run(until=4.0)
    customer, shopkeeper = system.agents["customer"].mind, system.agents["shopkeeper"].mind
    assert customer.believes(("ordered", "bread"))
    assert customer.belief(("price", "bread")) == 2.5
    assert customer.believes(("delivered", "bread")) and not customer.believes(("cancelled", "bread"))
    assert shopkeeper.belief(("payment", "bread")) == 2.5
    assert shopkeeper.beliefs.get(("payment", "bread")).source == "customer"
    sent = [(e["msg"]["from"], e["msg"]["performative"]) for e in trace.of_kind("send")]
    assert ("customer", "REQUEST") in sent and ("customer", "UNREQUEST") not in sent


def test_the_shop_example_withdraws_the_request_over_budget():
    system = _shop(budget=2.0)
    system.run(until=4.0)
    customer = system.agents["customer"].mind
    assert customer.believes(("cancelled", "bread")) and not customer.believes(("delivered", "bread"))
    assert system.agents["shopkeeper"].mind.belief(("payment", "bread")) is None
