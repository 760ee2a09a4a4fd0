"""`aop run` for any agent system: the system scenario, the test bench, the summary, bad input."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from collections import Counter
from pathlib import Path

import pytest

from aop.cli import main
from aop.scenario.system_schema import load_system, message_content, parse_system, parse_time
from aop.scenario.validation import ScenarioError
from aop.system_run import COMMITMENT_EVENTS, SYSTEM_SUMMARY_KEYS, run_system

ROOT = Path(__file__).resolve().parents[1]
SHOP = ROOT / "examples" / "shop"
INTERP = ROOT / "examples" / "interp"


def run(capsys, *argv):
    status = main(["run", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def sends(events, **match):
    return [e for e in events if e["kind"] == "send" and all(e["msg"][k] == v for k, v in match.items())]


# --------------------------------------------------------------------------------- the shop example

@pytest.fixture(scope="module")
def shop():
    return run_system(load_system(SHOP / "shop.toml"), keep_trace=True)


def test_shop_summary_has_the_documented_keys_and_counts_match_the_trace(shop):
    summary, events = shop.summary, shop.trace.events
    assert tuple(summary) == SYSTEM_SUMMARY_KEYS
    assert summary["kind"] == "system" and summary["scenario"] == "shop" and summary["sim_time_s"] == 20.0
    counted = Counter((e["agent"], COMMITMENT_EVENTS[e["kind"]]) for e in events if e["kind"] in COMMITMENT_EVENTS)
    for name, agent in summary["agents"].items():
        assert agent["commitments"] == {what: counted[(name, what)] for what in COMMITMENT_EVENTS.values()}
    assert summary["commitments"]["made"] == sum(a["commitments"]["made"] for a in summary["agents"].values())
    assert summary["commitments"]["done"] == 10 and summary["commitments"]["made"] == 10
    assert summary["messages"] == len(sends(events)) == 15
    assert summary["injected"] == 3 and summary["external"] == {"user": {"sent": 3, "received": 2}}
    assert summary["agents"]["customer"]["transputer"] == "t0"
    assert set(summary["cpu_utilisation"]) == {"t0", "t1"} and set(summary["link_utilisation"]) == {"t0->t1", "t1->t0"}
    assert all(0 < u < 1 for u in summary["cpu_utilisation"].values())


def test_shop_injections_arrive_at_their_times_and_are_answered(shop):
    events = shop.trace.events
    [request] = sends(events, **{"from": "user", "performative": "REQUEST"})
    assert request["t"] == 5.0 and request["msg"]["to"] == "shopkeeper" and request["msg"]["content"] == ["sell", "cake"]
    # the shopkeeper's rule answers whoever asked: the quote and the delivery go to the outside port
    replies = sends(events, **{"from": "shopkeeper", "to": "user"})
    assert [r["msg"]["content"] for r in replies] == [[["price", "cake"], 12.0], [["delivered", "cake"], True]]
    # the customer told at 10 s that it wants cake finds it too dear and withdraws the request
    [unrequest] = sends(events, **{"from": "customer", "performative": "UNREQUEST"})
    assert unrequest["t"] > 10.0 and unrequest["msg"]["content"] == ["sell", "cake"]
    assert sends(events, **{"from": "shopkeeper", "to": "customer"})[-1]["msg"]["content"] == [["cancelled", "cake"], True]


def test_shop_runs_with_one_command_and_writes_outputs(capsys, tmp_path):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    status, out, err = run(capsys, str(SHOP / "shop.toml"), "--trace", str(trace), "--summary", str(summary))
    assert status == 0 and err == ""
    assert "shopkeeper" in out and "made 6" in out and "user" in out
    written = json.loads(summary.read_text())
    assert written["trace_sha256"] == hashlib.sha256(trace.read_bytes()).hexdigest()


def test_same_seed_same_trace(shop):
    again = run_system(load_system(SHOP / "shop.toml"))
    assert again.summary["trace_sha256"] == shop.summary["trace_sha256"]


def test_bare_programs_run_one_transputer_each_in_a_chain(capsys, tmp_path):
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, str(SHOP / "customer.aop"), str(SHOP / "shopkeeper.aop"),
                           "--duration", "5", "--summary", str(summary))
    assert status == 0, err
    written = json.loads(summary.read_text())
    assert written["sim_time_s"] == 5.0 and written["injected"] == 0
    assert {n: a["transputer"] for n, a in written["agents"].items()} == {"customer": "t0", "shopkeeper": "t1"}
    assert written["agents"]["customer"]["commitments"]["done"] == 2      # order(bread), then pay


# ------------------------------------------------------------------------- the interpreter example

def _run_printer_module():
    spec = importlib.util.spec_from_file_location("run_printer_under_test", INTERP / "run_printer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_printer_toml_runs_the_same_system_as_the_python_script(capsys):
    result = run_system(load_system(INTERP / "printer.toml"))
    system, _ = _run_printer_module().build()
    system.run(until=1.5)
    assert result.summary["messages"] == system.messages
    for name, counts in system.counters().items():
        agent = result.summary["agents"][name]
        assert {k: agent[k] for k in counts} == counts
    assert result.summary["agents"]["printer"]["commitments"]["dropped"] == 1     # the UNREQUEST
    assert result.system["printer"].mind.belief("printed") == system["printer"].mind.belief("printed") == 2


def test_printer_bindings_from_the_command_line(capsys):
    status, out, err = run(capsys, str(INTERP / "client.aop"), str(INTERP / "printer.aop"), "--duration", "1.5",
                           "--bindings", str(INTERP / "client.py"), "--bindings", str(INTERP / "printer.py"))
    assert status == 0, err
    assert "dropped 1" in out


# ------------------------------------------------------------------------------------ file format

def test_times_take_units():
    assert parse_time("500 ms") == 0.5 and parse_time("2 min") == 120.0 and parse_time("1 h") == 3600.0
    assert parse_time(3) == 3.0 and parse_time("1.5s") == 1.5
    assert parse_time(True) is None and parse_time("3 parsecs") is None and parse_time(float("nan")) is None


def test_injected_content_is_read_by_the_language():
    assert message_content("REQUEST", "sell(bread)") == ("sell", "bread")
    assert message_content("REQUEST", "check.data&go(1, \"x\", true)") == ("check.data&go", 1.0, "x", True)
    assert message_content("INFORM", "price(bread)", 2.5) == (("price", "bread"), 2.5)
    assert message_content("INFORM", "wants", "cake") == ("wants", "cake")
    assert message_content("INFORM", "open") == ("open", True)
    assert message_content("REQUEST", "INFORM(user, price(bread))") == ("INFORM", "user", ("price", "bread"))
    for act, bad in (("REQUEST", "sell(?x)"), ("REQUEST", "sell(bread"), ("INFORM", "B")):
        with pytest.raises(ValueError):
            message_content(act, bad)


MINIMAL = """kind = "system"
duration = "5 s"
programs = ["{shop}/customer.aop", "{shop}/shopkeeper.aop"]
"""


def test_minimal_system_file_takes_defaults(tmp_path):
    path = tmp_path / "mini.toml"
    path.write_text(MINIMAL.format(shop=SHOP))
    scenario = load_system(path)
    assert scenario.name == "mini" and scenario.duration == 5.0 and scenario.network is None
    assert scenario.senders() == [] and scenario.choice == "first"


# --------------------------------------------------------------------------------------- bad input

BAD_FILES = [
    ('dration = "5 s"\n', 4, "did you mean 'duration'"),
    ('[[inject]]\nat = "1 s"\nto = "shopkeeper"\nact = "REQUEST"\ncontent = "sell(bread"\n', 8, "cannot read"),
    ('[[inject]]\nat = "1 s"\nto = "shopkeper"\nact = "REQUEST"\ncontent = "sell(bread)"\n', 6, "did you mean 'shopkeeper'"),
    ('[[inject]]\nat = "1 s"\nto = "shopkeeper"\nact = "ASK"\ncontent = "sell(bread)"\n', 7, "unknown speech act"),
    ('[[inject]]\nat = "1 s"\nto = "shopkeeper"\nact = "REQUEST"\ncontent = "sell(bread)"\nvalue = 3\n', 9,
     "a value goes with an INFORM"),
    ('[[inject]]\nat = "9 parsecs"\nto = "shopkeeper"\nact = "REQUEST"\ncontent = "sell(bread)"\n', 5, "expected a time"),
    ('[[inject]]\nat = "1 min"\nto = "shopkeeper"\nact = "REQUEST"\ncontent = "sell(bread)"\n', 5, "after the end"),
    ('[inject]\nat = 1\n', 4, "[[inject]]"),
    ('[agents.customer]\ntransputer = "t0"\n', 5, "needs a [network]"),
    ('[agents.customer]\ntransputer = "t9"\n[agents.shopkeeper]\ntransputer = "t0"\n'
     '[network]\nprocessors = { t0 = {} }\n', 5, "unknown processor 't9'"),
    ('[agents.customer]\ntransputer = "t0"\n[network]\nprocessors = { t0 = {} }\n', 6, "'shopkeeper' is not placed"),
    ('[agents.custmer]\n', 4, "no program defines agent 'custmer'"),
    ('bindings = ["nothere.py"]\n', 4, "no such file"),
    ('this is not toml\n', 4, "invalid TOML"),
]


@pytest.mark.parametrize("extra,line,message", BAD_FILES)
def test_bad_system_file_is_one_located_error(capsys, tmp_path, extra, line, message):
    path = tmp_path / "bad.toml"
    path.write_text(MINIMAL.format(shop=SHOP) + extra)
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, str(path), "--summary", str(summary))
    assert status == 2 and out == "" and "Traceback" not in err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{path}:{line}: error:") and message in lines[0], lines[0]
    assert not summary.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".s.json")]


def _bindings_file(tmp_path, body: str) -> Path:
    path = tmp_path / "b.py"
    path.write_text(body)
    return path


@pytest.mark.parametrize("body,message", [
    ("def broken(:\n", "b.py:1"),
    ("raise RuntimeError('no printer attached')\n", "RuntimeError: no printer attached"),
    ("x = 1\n", "holds no Actions registry"),
    ("from aop.runtime.bindings import Actions\nactions = Actions('printr')\n", "did you mean 'printer'"),
])
def test_bad_bindings_are_errors_without_traceback(capsys, tmp_path, body, message):
    path = _bindings_file(tmp_path, body)
    status, out, err = run(capsys, str(INTERP / "client.aop"), str(INTERP / "printer.aop"),
                           "--bindings", str(INTERP / "client.py"), "--bindings", str(path))
    assert status == 2 and out == "" and "Traceback" not in err
    assert err.startswith("error: ") and message in err, err


@pytest.mark.parametrize("argv,message", [
    (["{interp}/client.aop", "{interp}/printer.aop"], "no bindings module binds"),
    (["{shop}/customer.aop", "{shop}/shop.toml"], "not both"),
    (["{shop}/nothere.aop"], "no such file"),
    (["{shop}/shop.toml", "--terrain", "bed.csv"], "--terrain applies to vehicle scenarios"),
    (["{shop}/shop.toml", "--bindings", "not a module"], "expected a dotted Python module name"),
    (["{shop}/shop.toml", "--bindings", "aop.agents.pilot"], "names no agent of the system"),
    (["{shop}/customer.aop"], "'shopkeeper'"),
    (["sim-smooth-pursuit", "--bindings", "./x.py"], "expected a dotted Python module name"),
    (["sim-smooth-pursuit", "--minds"], "--minds apply to agent systems"),
])
def test_bad_command_lines(capsys, argv, message):
    status, out, err = run(capsys, *[a.format(shop=SHOP, interp=INTERP) for a in argv])
    assert status == 2 and out == "" and "Traceback" not in err
    assert all(line.startswith("error: ") or ": error: " in line for line in err.splitlines() if line.strip())
    assert message in err, err


def test_program_errors_are_located_diagnostics(capsys, tmp_path):
    bad = tmp_path / "bad.aop"
    bad.write_text("agent a period 1 s\nrules:\n    COMMIT(true, B(x), (a, nothing.here))\n")
    status, _, err = run(capsys, str(bad))
    assert status == 2 and "Traceback" not in err
    assert err.startswith(f"{bad}:3:") and ": error: " in err


def test_system_file_errors_when_loaded_from_python(tmp_path):
    with pytest.raises(ScenarioError) as raised:
        parse_system('kind = "system"\nduration = 0\n', tmp_path / "x.toml")
    rendered = [p.render() for p in raised.value.problems]
    assert any("duration: must be greater than 0 s" in r for r in rendered)
    assert any("programs: missing required key" in r for r in rendered)


@pytest.mark.parametrize("target,message", [("customer.aop", "is an agent program"),
                                            ("shop.toml", "is a system scenario")])
def test_sweep_names_what_to_run_instead(capsys, tmp_path, target, message):
    status = main(["sweep", str(SHOP / target), "--seeds", "1", "--out", str(tmp_path / "r.csv")])
    _, err = capsys.readouterr()
    assert status == 2 and message in err and f"aop run {SHOP / target}" in err
    assert not (tmp_path / "r.csv").exists()


# -------------------------------------------------------------------------------------------- docs

DOC = ROOT / "docs" / "systems.md"


def test_the_documented_system_file_is_valid_and_runs():
    import re
    [block] = re.findall(r"```toml\n(.*?)```", DOC.read_text(), flags=re.S)
    scenario = parse_system(block, SHOP / "documented.toml")
    result = run_system(scenario)
    assert result.summary["external"]["user"] == {"sent": 2, "received": 2}


def test_every_key_of_the_system_file_and_of_the_summary_is_documented():
    import re
    from aop.scenario.system_schema import Injection, SystemAgent, SystemScenario
    from aop.scenario.validation import toml_fields
    text = DOC.read_text()
    for cls in (SystemScenario, SystemAgent, Injection):
        for f in toml_fields(cls):
            assert f"| `{f.name}` |" in text, f"{cls.__name__}.{f.name} is not in docs/systems.md"
    rows = re.findall(r"^\| (`[a-z_0-9]+`(?:, `[a-z_0-9]+`)*) \|", text, flags=re.M)
    documented = {key.strip("`") for row in rows for key in row.split(", ")}
    assert set(SYSTEM_SUMMARY_KEYS) <= documented


# ------------------------------------------------------------------ other acts, express, failures

BENCH = MINIMAL.replace('duration = "5 s"', 'duration = "10 s"') + """
[[inject]]
at = "2 s"
to = "shopkeeper"
act = "REFRAIN"
content = "INFORM(user, price(cake))"

[[inject]]
at = "4 s"
to = "shopkeeper"
act = "REQUEST"
content = "sell(cake)"
express = true
"""


def test_a_refrain_from_outside_makes_the_request_refused(tmp_path):
    path = tmp_path / "bench.toml"
    path.write_text(BENCH.format(shop=SHOP))
    result = run_system(load_system(path), keep_trace=True)
    events = result.trace.events
    [refrain, request] = sends(events, **{"from": "user"})
    assert refrain["msg"]["performative"] == "REFRAIN" and request["msg"]["express"] is True
    refused = [e for e in events if e["kind"] == "refuse" and e["agent"] == "shopkeeper"]
    assert [e["action"] for e in refused] == [["INFORM", "user", ["price", "cake"]]]
    assert result.summary["agents"]["shopkeeper"]["commitments"]["refused"] == 1
    assert result.summary["external"]["user"]["received"] == 0


RUNAWAY_AOP = """agent spinner period 1 s
capabilities:
    CAN(spin)
rules:
    COMMIT(true, true, (spinner, spin))
action spin()
"""

RUNAWAY_PY = """from aop.runtime.bindings import Actions
actions = Actions("spinner")

@actions.primitive("spin")
def spin(ctx):
    while True:
        yield ctx.compute(seconds=1.0)
"""


def test_a_runaway_action_is_exit_4_and_leaves_no_output(capsys, tmp_path):
    (tmp_path / "spinner.aop").write_text(RUNAWAY_AOP)
    (tmp_path / "spinner.py").write_text(RUNAWAY_PY)
    summary = tmp_path / "s.json"
    status, out, err = run(capsys, str(tmp_path / "spinner.aop"), "--bindings", str(tmp_path / "spinner.py"),
                           "--duration", "60", "--summary", str(summary))
    assert status == 4 and out == "" and "runaway agent" in err and "spinner" in err
    assert "no output file was written" in err and not summary.exists()
