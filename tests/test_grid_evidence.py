"""The grid's evidence sensor model (plants/grid.py `EvidenceModel`) and the answers built on it:
confirmed references, an empty window's free space, a reference moved onto the obstacle under it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.plants.grid import FREE, OCCUPIED, UNKNOWN, EvidenceModel, OccupancyGrid
from aop.plants.sonar import SonarArray, SpecularMissModel, Transducer
from aop.plants.terrain import Terrain

NEVER_MISS = SpecularMissModel(half_loss_incidence_deg=1000.0, width_deg=1.0)
W = math.radians(5.0)


def _arc(grid: OccupancyGrid, p, angle, m):
    (_, _), (rows, cols) = grid.sector_cells(p, angle, W, m)
    return rows, cols


def test_one_echo_never_confirms_a_cell_but_two_agreeing_do():
    grid = OccupancyGrid(n=200, cell=0.1, mode="evidence")
    grid.update_beam((1.0, 1.0), 0.0, W, 10.0)
    assert grid.counts()["occupied"] == 0
    assert grid.state_at(1.0, 5.0) == FREE            # the water the beam crossed is known at once
    grid.update_beam((1.0, 1.0), 0.0, W, 10.0)
    rows, cols = _arc(grid, (1.0, 1.0), 0.0, 10.0)
    assert (grid.states()[rows, cols] == OCCUPIED).all()


def test_the_echo_goes_to_the_arc_cells_other_pings_have_not_cleared():
    grid = OccupancyGrid(n=200, cell=0.1, mode="evidence")
    rows, cols = _arc(grid, (10.0, 1.0), 0.0, 10.0)
    x, z = grid.center_of(rows, cols)
    left = x < 10.0                                     # half the arc already seen to be water
    grid.set_state(x[left], z[left], FREE)
    before = grid.log_odds_values()[rows, cols]
    grid.update_beam((10.0, 1.0), 0.0, W, 10.0)
    gain = grid.log_odds_values()[rows, cols] - before
    model = EvidenceModel()
    assert gain[~left] == pytest.approx(model.occupied_increment, rel=1e-5)   # the likely cells: all of it
    assert gain[left].max() < 0.2 * model.occupied_increment                 # the cleared ones: a little
    assert (grid.states()[rows[left], cols[left]] == FREE).all()


def test_the_beam_pattern_option_weights_the_arc_toward_the_axis():
    grid = OccupancyGrid(n=200, cell=0.1, mode="evidence", log_odds=EvidenceModel(beam_sigma_fraction=0.5))
    grid.update_beam((10.0, 1.0), 0.0, W, 10.0)
    rows, cols = _arc(grid, (10.0, 1.0), 0.0, 10.0)
    x, _ = grid.center_of(rows, cols)
    values = grid.log_odds_values()[rows, cols]
    assert values[np.argmin(np.abs(x - 10.0))] > 3 * values[np.argmax(np.abs(x - 10.0))]


def _approach(mode: str) -> list[float | None]:
    """A vehicle 2 m over a block's top (z = 20) flies at it from 30 m: the window's highest
    obstacle at the block's face after each ping (None: no confirmed obstacle there)."""
    block = np.array([[30.0, 40.5], [36.0, 40.5], [36.0, 20.0], [30.0, 20.0]])
    terrain = Terrain(np.array([-500.0, 500.0]), np.array([40.0, 40.0]), obstacles=(block,), ceiling=0.0)
    sonar = SonarArray(tuple(Transducer(f"b{i}", a, 5.0, 50.0, 0.05) for i, a in enumerate((0.0, 30.0, 60.0, 90.0))),
                       7, NEVER_MISS)
    rng = np.random.default_rng(1)
    grid = OccupancyGrid(500, 0.1, origin=(-10.0, 0.0), mode=mode)
    tops = []
    for k in range(40):
        x, z, pitch = 0.4 * k, 18.0 - 0.05 * k, math.radians(3.0 * math.sin(k / 3.0))
        grid.update_reading((x, z), sonar.ping(terrain, (x, z), pitch, rng), sonar)
        answer = grid.window_search((30.0, 22.0), size=50)
        tops.append(answer.z if answer.found else None)
    return tops


def test_eq20_puts_the_first_reference_on_a_phantom_the_evidence_model_does_not():
    ideal, evidence = _approach("ideal"), _approach("evidence")
    assert ideal[0] is not None and ideal[0] < 20.0 - 2.0          # the beam's arc, metres over the top
    assert evidence[0] is None                                     # one echo: nothing confirmed yet
    found = [z for z in evidence if z is not None]
    assert len(found) >= 30 and min(found) > 20.0 - 0.5            # confirmed, within 0.5 m of the top


def test_an_empty_window_reports_the_free_space_at_its_point():
    grid = OccupancyGrid(n=100, cell=0.1, mode="evidence")
    xs = np.full(30, 5.05)
    zs = 5.05 - 0.1 * np.arange(30)
    grid.set_state(xs, zs, FREE)                     # 3 m of water over (5.05, 5.05)
    assert grid.window_search((5.05, 5.05), size=20).found is False
    assert grid.free_column((5.05, 5.05), 25) == (True, pytest.approx(2.5))
    assert grid.free_column((5.05, 5.05), 35)[0] is False
    grid.set_state(5.05, 5.05, UNKNOWN)             # the point itself not seen to be water
    assert grid.free_column((5.05, 5.05), 5) == (False, 0.0)


def test_the_window_under_a_cleared_point_finds_the_obstacle_s_top():
    grid = OccupancyGrid(n=100, cell=0.1, mode="ideal")
    cols = np.arange(40, 60)
    grid.set_state(grid.center_of(0, cols)[0], np.full(cols.size, 6.05), OCCUPIED)   # a top at z = 6
    above = (grid.center_of(0, 45)[0], 4.55)                                         # 1.5 m over it
    grid.set_state(*above, FREE)
    assert grid.window_search(above, size=10).found is False                          # nothing near it
    under = grid.window_search(above, size=30, z_direction=1)
    assert under.found and under.z == pytest.approx(6.05)
