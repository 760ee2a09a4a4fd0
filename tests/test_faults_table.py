"""The fault table of docs/faults.md is what scripts/make_fault_table.py measures: a fast check of a
few cells (full-length runs of the cheapest scenarios) and the layout, and a slow full regeneration."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "make_fault_table.py"


def _script():
    spec = importlib.util.spec_from_file_location("make_fault_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


table = _script()


def committed_cells(which: int = 0) -> dict[tuple[str, str], str]:
    """The cells of the committed table `which` (0: with the safety layer, 1: without it)."""
    lines = table.committed_table().splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith("| scenario |")]
    lines = lines[starts[which]:]
    labels = [c.strip() for c in lines[0].strip("|").split("|")][1:]
    cells = {}
    for line in lines[2:]:
        if not line.startswith("| "):
            break
        scenario, *values = [c.strip() for c in line.strip("|").split("|")]
        cells.update({(scenario, label): value for label, value in zip(labels, values)})
    return cells


# The faults of issue 18 the vehicle must survive (findings 8 and 9); "pings lost" (half of all
# pings, the whole run) is measured too but tests the guidance laws, not the safety layer.
MUST_SURVIVE = ("late first ping", "pilot killed", "sonar op. killed", "sonar→pilot lost", "beam 0 stuck",
                "beam 0 dropout", "beam 0 miss", "beam 90 stuck", "beam 90 dropout", "combined")
# "beam 90 miss" (an echo missed, the reading still valid) is not survived everywhere
# (docs/faults.md, Limitations): held below


def test_the_committed_tables_have_every_scenario_and_fault():
    cells = committed_cells()
    assert {s for s, _ in cells} == set(table.SCENARIOS)
    assert {f for _, f in cells} == {label for label, _ in table.FAULTS}
    unguarded = committed_cells(1)
    assert {s for s, _ in unguarded} == set(table.UNGUARDED_SCENARIOS)


def test_every_fault_of_the_issue_is_survived_and_was_not_without_the_safety_layer():
    cells = committed_cells()
    assert not [key for key, value in cells.items() if key[1] in MUST_SURVIVE and "collided" in value]
    # issue 18: losing the pilot, the sonar operator or their link ended in collisions at 73-91 s;
    # without the safety layer each scenario still collides under at least one of them (with
    # today's guidance the cooperative vehicle's last command, a climb, carries it over the steep
    # bed when the pilot or the operator dies, but not when the pings stop reaching the pilot)
    unguarded = committed_cells(1)
    losses = ("pilot killed", "sonar op. killed", "sonar→pilot lost")
    for scenario in table.UNGUARDED_SCENARIOS:
        assert any("collided" in unguarded[(scenario, label)] for label in losses), scenario
        assert not any("collided" in cells[(scenario, label)] for label in losses), scenario


def test_a_forward_beam_dropout_is_survived_everywhere_by_emerging():
    # the readings flagged invalid are lost data, not open water: pilot.aop emerges after stale.limit
    # (it collided on six of the thirteen scenarios while a drop-out read as "no echo")
    cells = committed_cells()
    column = {scenario: value for (scenario, label), value in cells.items() if label == "beam 90 dropout"}
    assert column and not [s for s, value in column.items() if "collided" in value]
    assert all(value.endswith("E") for value in column.values())
    corpus = [v for (_, _, label), v in committed_corpus_cells().items() if label == "beam 90 dropout"]
    assert corpus and not [v for v in corpus if "collided" in v]


def test_the_documented_limit_holds_a_missed_forward_echo_is_not_survived():
    # docs/faults.md says so (a missed echo with the reading valid reads like open water); when it
    # is fixed, the limitation paragraph must go
    column = [value for (_, label), value in committed_cells().items() if label == "beam 90 miss"]
    assert any("collided" in value for value in column)


def test_a_downward_beam_dropout_is_survived_everywhere():
    # pilot.aop: a forward echo below the vehicle within the downward beam's reach puts the bed
    # within range, so the tank's silent downward beam (no intermediate beam to tell) is lost data
    # and the pilot emerges instead of cruising into the hill
    column = {scenario: value for (scenario, label), value in committed_cells().items()
              if label == "beam 0 dropout"}
    assert column and not [scenario for scenario, value in column.items() if "collided" in value]


@pytest.mark.parametrize("scenario, label, guarded", [("tank-test4", "pilot killed", True),
                                                      ("tank-test6", "combined", True),
                                                      ("tank-test4", "pilot killed", False),
                                                      # the steered beam stuck on an echo the sonar
                                                      # operator gates out (the far side) is still stuck
                                                      ("tank-test7", "beam 90 stuck", True),
                                                      # the forward beam's readings lost: emerge
                                                      ("tank-test1", "beam 90 dropout", True)])
def test_a_few_cells_match_a_fresh_run(scenario, label, guarded):
    column = [name for name, _ in table.FAULTS].index(label)
    fresh = table.measure(scenario, table.FAULTS[column][1], guarded).render()
    assert fresh == committed_cells(0 if guarded else 1)[(scenario, label)]


@pytest.mark.slow
def test_the_committed_table_is_not_stale():
    assert table.main(["--check"]) == 0


# ------------------------------------------------------------------ the corpus rows (issue 18)

def committed_corpus_cells() -> dict[tuple[str, str, str], str]:
    """The cells of the committed corpus table: (scenario, profile, fault label) → cell."""
    lines = table.committed_table().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| scenario | profile |"))
    labels = [c.strip() for c in lines[start].strip("|").split("|")][2:]
    cells = {}
    for line in lines[start + 2:]:
        if not line.startswith("| "):
            break
        scenario, profile, *values = [c.strip() for c in line.strip("|").split("|")]
        cells.update({(scenario, profile, label): value for label, value in zip(labels, values)})
    return cells


def test_the_committed_corpus_table_has_every_declared_row_and_fault():
    cells = committed_corpus_cells()
    assert {(s, p) for s, p, _ in cells} == set(table.CORPUS_ROWS)
    assert {f for _, _, f in cells} == {label for label, _ in table.FAULTS}
    assert len(cells) == len(table.CORPUS_ROWS) * len(table.FAULTS)
    # one profile of each declared kind (every tank kind; the vehicle kinds with abrupt changes), the
    # first of its kind, no kind twice: the rows were chosen by kind, not by their outcome
    from aop.scenario import corpus
    kinds = {("tank", p.kind) for p in corpus.profiles() if p.scale == "tank"}
    kinds |= {("vehicle", kind) for kind in table.CORPUS_VEHICLE_KINDS}
    rows = {(corpus.get(p).scale, corpus.get(p).kind) for _, p in table.CORPUS_ROWS}
    assert rows == kinds and len(rows) == len(table.CORPUS_ROWS)
    assert {corpus.get(p).seed for _, p in table.CORPUS_ROWS} == {1}


def test_the_committed_corpus_tally_is_that_of_its_cells():
    cells = committed_corpus_cells()
    faulty = [v for (_, _, label), v in cells.items() if label != "none"]
    clean = [v for (_, _, label), v in cells.items() if label == "none"]
    line = (f"{sum('collided' not in v for v in faulty)} of {len(faulty)} faulty corpus runs survived without "
            f"collision ({sum('collided' not in v for v in clean)} of {len(clean)} fault-free).")
    assert line in table.committed_table()


def test_a_corpus_cell_matches_a_fresh_run():
    scenario, profile, label = "tank-test4", "tank/tank_walls-1", "pilot killed"
    column = [name for name, _ in table.FAULTS].index(label)
    fresh = table.measure(scenario, table.FAULTS[column][1], True, profile).render()
    assert fresh == committed_corpus_cells()[(scenario, profile, label)]


def test_the_stale_check_ignores_only_the_cost_note():
    text = "| a |\n\nThe last regeneration: 3 runs"
    assert table.tables_of(text) == "| a |"
    assert table.tables_of("| a |\n| b |") == "| a |\n| b |"


def test_a_silent_downward_beam_before_a_wall_is_survived_on_the_corpus():
    # tank_walls-1: the forward echo of a plate at the carriage's own depth is not below it; a near
    # forward obstacle now puts the bed within range, so the silent downward beam is lost data
    # (it collided at 30.9 s, cruising at constant depth into the first plate)
    scenario, profile, label = "tank-test4", "tank/tank_walls-1", "beam 0 miss"
    column = [name for name, _ in table.FAULTS].index(label)
    fresh = table.measure(scenario, table.FAULTS[column][1], True, profile)
    assert not fresh.collided and fresh.emerged
    assert fresh.render() == committed_corpus_cells()[(scenario, profile, label)]


def test_the_combined_fault_on_the_escarpment_is_survived_without_the_map():
    # the mapper dies at 10 s: without a survey the vehicle met the 28 m scarp at the collision
    # limit and collided at 154.5 s; pilot.aop takes every forward echo within the survey limit as
    # near while the mapper is unavailable, so it climbs over the face at once
    scenario, profile, label = "sim-steep-cooperative", "vehicle/escarpment-1", "combined"
    column = [name for name, _ in table.FAULTS].index(label)
    fresh = table.measure(scenario, table.FAULTS[column][1], True, profile)
    assert not fresh.collided
    assert fresh.render() == committed_corpus_cells()[(scenario, profile, label)]
