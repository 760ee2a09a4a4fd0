"""Each finding of the adversarial pass (issue 18, items 4-6) as a test: bad input exits 2 with a
located message, resources are bounded by documented limits, and the static checks catch what used to
fail at run time."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from aop.cli import main
from aop.lang.checker import check_files
from aop.scenario import ScenarioError, bundled_dir
from aop.scenario.schema import parse_scenario

TANK = (Path(bundled_dir()) / "tank-test1.toml").read_text(encoding="utf-8")
STEEP = (Path(bundled_dir()) / "sim-steep-cooperative.toml").read_text(encoding="utf-8")
AGENTS = Path(__file__).resolve().parents[1] / "agents"


def _run(tmp_path, capsys, text: str, *extra: str) -> tuple[int, str]:
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    status = main(["run", str(path), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err


@pytest.mark.parametrize("old, new, where", [
    ("duration_s = 150.0", "duration_s = 1e12", ":9: error: duration_s: "),
    ("control_period_s = 0.1", "control_period_s = 1e-9", "plant.carriage.control_period_s: must be at least 0.001"),
    ("x_m = 0.0", "x_m = 1e300", "plant.x_m: must be at most"),
    ("x_m = 0.0", "x_m = 1e5", "plant.x_m: 100000 m is off the terrain"),
    ("altitude_m = 3.0 ", "altitude_m = 1e300 ", "plant.altitude_m: must be at most"),
    ("forward_speed_m_s = 0.2", "forward_speed_m_s = 1e300", "forward_speed_m_s: must be at most 20"),
    ("period_s = 0.4                 # section 7", "period_s = 1e-9 #", "agents.pilot.period_s: must be at least"),
    ('generator = "tank"', 'generator = "tank"\nparams = { roughness_wavelength = 1e-7 }', "limits.terrain_points"),
])
def test_extreme_values_exit_2_located(tmp_path, capsys, old, new, where):
    assert old in TANK
    status, err = _run(tmp_path, capsys, TANK.replace(old, new, 1), "--duration", "1")
    assert status == 2 and where in err, err


@pytest.mark.parametrize("params", ["length = 1e8", "length = 500.0, spacing = 1e-6"])
def test_a_huge_terrain_is_refused_before_it_is_made(tmp_path, capsys, params):
    status, err = _run(tmp_path, capsys, STEEP.replace("length = 500.0", params), "--duration", "1")
    assert status == 2 and "terrain.params: the terrain would have about" in err


def test_the_limits_are_settable(tmp_path, capsys):
    text = STEEP.replace("length = 500.0", "length = 500.0, spacing = 0.001") + \
        "\n[limits]\nterrain_points = 600000\n"
    scenario = parse_scenario(text, tmp_path / "s.toml")
    assert scenario.limits.terrain_points == 600000
    with pytest.raises(ScenarioError, match="limits.plant_steps"):
        parse_scenario(TANK + "\n[limits]\nplant_steps = 100\n", tmp_path / "s.toml")


@pytest.mark.parametrize("depth", [30, 500, 5000])
def test_deeply_nested_toml_is_a_located_error(tmp_path, capsys, depth):
    text = TANK + "\nx = " + "{a=" * depth + "1" + "}" * depth + "\n"
    status, err = _run(tmp_path, capsys, text)
    assert status == 2 and "nested more than 16 deep" in err and f"s.toml:{TANK.count(chr(10)) + 2}:" in err


def test_a_program_sending_to_a_missing_agent_is_located(tmp_path, capsys):
    program = (AGENTS / "sonar.aop").read_text(encoding="utf-8")
    program = program.replace("extern agent pilot, mapper", "extern agent pilot, mapper, ghost").replace(
        "THEN DO INFORM(mapper, data)", "THEN DO INFORM(mapper, data)\n    THEN DO INFORM(ghost, data)")
    (tmp_path / "ghost.aop").write_text(program, encoding="utf-8")
    status, err = _run(tmp_path, capsys, TANK.replace('program = "sonar"', f'program = "{tmp_path / "ghost.aop"}"'),
                       "--duration", "1")
    assert status == 2 and "ghost.aop:" in err and "sends to 'ghost', which the scenario" in err


def test_two_faults_on_one_pair_are_an_error(tmp_path, capsys):
    status, err = _run(tmp_path, capsys, TANK, "--duration", "1", "--fault", "drop:sonar->pilot:0.5",
                       "--fault", "delay:sonar->pilot:0.1")
    assert status == 2 and "a second fault on sonar->pilot" in err
    text = TANK.replace("duration_s = 150.0", 'duration_s = 150.0\nfaults = ["delay:sonar->pilot:0.1", '
                                              '"drop:sonar->pilot:0.2"]')
    status, err = _run(tmp_path, capsys, text, "--duration", "1")
    assert status == 2 and "s.toml:10:" in err and "a second fault" in err


def test_check_refuses_a_device_and_a_fifo_without_reading(tmp_path, capsys):
    fifo = tmp_path / "pipe.aop"
    os.mkfifo(fifo)
    assert main(["check", "/dev/zero", str(fifo)]) == 2          # would read for ever / block
    err = capsys.readouterr().err
    assert "/dev/zero: error: not a regular file" in err and f"{fifo}: error: not a regular file" in err
    big = tmp_path / "big.aop"
    big.write_bytes(b"# " + b"x" * 1_100_000 + b"\n")
    assert main(["check", str(big)]) == 2 and "too large" in capsys.readouterr().err


def test_a_scenario_fifo_or_device_is_refused(tmp_path):
    from aop.scenario.schema import load_scenario
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    for path in (fifo, Path("/dev/zero")):
        with pytest.raises(ScenarioError, match="not a regular file"):
            load_scenario(path)


def test_plot_reports_a_deeply_nested_line(tmp_path, capsys):
    trace = tmp_path / "t.jsonl"
    trace.write_text("[" * 100_000 + "]" * 100_000 + "\n", encoding="utf-8")
    assert main(["plot", str(trace), "--out", str(tmp_path)]) == 2
    assert f"{trace}:1: not a trace" in capsys.readouterr().err


def _check(tmp_path, text: str) -> list[str]:
    path = tmp_path / "a.aop"
    path.write_text(text, encoding="utf-8")
    return [d.message for d in check_files([path])[1] if d.is_error]


def test_recursion_through_a_macro_parameter_is_found(tmp_path):
    errors = _check(tmp_path, "agent a period 0.1 s\ncommitments:\n    OBL(a, go)\ncapabilities:\n    CAN(go)\n"
                              "macro twice(x):\n    DO x THEN DO x\nmacro pass(y):\n    DO twice(y)\n"
                              "macro go:\n    DO pass(go)\n")
    assert any("macro 'go' expands into itself" in e for e in errors), errors
    # passing a macro that does not lead back is fine
    assert not _check(tmp_path, "agent a period 0.1 s\ncommitments:\n    OBL(a, go)\ncapabilities:\n    CAN(go)\n"
                                "macro twice(x):\n    DO x THEN DO x\nmacro hi:\n    DO INFORM(a, hi, 1)\n"
                                "macro go:\n    DO twice(hi)\n")


def test_tiny_periods_and_huge_timeouts_are_errors(tmp_path):
    errors = _check(tmp_path, "extern agent b\nagent a period 1e-9 s\ncommitments:\n    OBL(a, go)\ncapabilities:\n"
                              "    CAN(go)\nmacro go:\n    DO REQUEST(b, hi) now timeout 1e300 s\n")
    assert any("the period must lie between 1 ms" in e for e in errors)
    assert any("a timeout is at most 3600 s" in e for e in errors)


BLOWUP = """agent a period 0.1 s
beliefs:
""" + "".join(f"    B(f{i}, {i})\n" for i in range(10)) + """rules:
    COMMIT(true, B(?p, ?a) and B(?q, ?b) and B(?r, ?c) and B(?s, ?d) and B(?t, ?e) and B(?u, ?f), (a, INFORM(a, sum, ?a + ?b + ?c + ?d + ?e + ?f)))
"""


def _system(tmp_path, text: str):
    from aop.lang import load_programs
    from aop.runtime import Kernel, Network, Trace
    from aop.runtime.system import AgentSpec, System

    path = tmp_path / "a.aop"
    path.write_text(text, encoding="utf-8")
    programs = load_programs([path])
    agents = [(a, p) for p in programs for a in p.agents]
    names = [a.name for a, _ in agents]
    trace = Trace(keep=True)
    kernel = Kernel(Network.from_dict({"processors": {n: {} for n in names},
                                       "links": [[names[i], names[i + 1]] for i in range(len(names) - 1)],
                                       "placement": {n: n for n in names}}), trace=trace)
    return System(kernel, [AgentSpec(a, None, lines=p.lines) for a, p in agents], seed=0), trace


def test_a_tick_with_a_million_rule_solutions_is_bounded_and_traced(tmp_path):
    # 10^6 solutions of one rule: before the bound the first tick never finished
    system, trace = _system(tmp_path, BLOWUP)
    system.agents["a"].interp.work_limit = 500
    system.run(until=0.25)
    exceeded = [e for e in trace.events if e["kind"] == "tick_work_exceeded"]
    assert len(exceeded) == 3 and exceeded[0]["limit"] == 500      # ticks at 0, 0.1, 0.2


def test_a_flooded_mailbox_drops_the_newest_and_traces_it(tmp_path):
    flood = ("extern agent sink\nagent src period 0.001 s\ncommitments:\n    OBL(src, spam)\n"
             "macro spam:\n" + "    DO INFORM(sink, x, 1)\n" + "".join("    THEN DO INFORM(sink, x, 1)\n"
                                                              for _ in range(9)) +
             "agent sink period 1 s\nbeliefs:\n    B(x, 0)\n")
    system, trace = _system(tmp_path, flood)
    port = system.agents["sink"].port
    port.capacity = 50
    system.run(until=0.5)
    overflow = [e for e in trace.events if e["kind"] == "mailbox_overflow"]
    assert port.pending <= 50 and overflow and overflow[0]["capacity"] == 50
    assert port.overflowed == len(overflow)


def test_a_vanishing_surge_speed_is_an_error_not_a_singular_filter(tmp_path, capsys):
    # found by the slow scenario fuzz: surge_speed_m_s = 1e-300 made the navigation filter singular
    from aop.scenario import bundled

    text = bundled.resolve("sim-steep-pursuit").read_text(encoding="utf-8")
    assert "surge_speed_m_s = 1.0" in text
    status, err = _run(tmp_path, capsys, text.replace("surge_speed_m_s = 1.0", "surge_speed_m_s = 1e-300", 1),
                       "--duration", "1")
    assert status == 2 and "plant.vehicle.surge_speed_m_s: must be at least 0.1" in err, err
