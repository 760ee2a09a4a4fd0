"""The grid's consistent ideal sensor (plants/grid.py, mode "consistent"): eq. 20's marks, except
that an echo's arc does not occupy the cells other beams saw through; and the window search
narrowed to the point's own column (mapper.py `search.under`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.plants.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

W = math.radians(5.0)


def _arc(grid: OccupancyGrid, p, angle, m):
    (_, _), (rows, cols) = grid.sector_cells(p, angle, W, m)
    return rows, cols


@pytest.mark.parametrize("mode, phantom", [("ideal", OCCUPIED), ("consistent", FREE)])
def test_an_echo_does_not_occupy_the_arc_cells_other_beams_saw_through(mode, phantom):
    grid = OccupancyGrid(n=200, cell=0.1, mode=mode)
    rows, cols = _arc(grid, (10.0, 1.0), 0.0, 10.0)
    x, z = grid.center_of(rows, cols)
    seen = x < 10.0                                   # half the arc already seen to be water
    grid.set_state(x[seen], z[seen], FREE)
    grid.update_beam((10.0, 1.0), 0.0, W, 10.0)
    states = grid.states()[rows, cols]
    assert (states[~seen] == OCCUPIED).all()          # the cells that can have returned the echo
    assert (states[seen] == phantom).all()            # eq. 20 occupies the whole arc, consistent does not
    assert grid.state_at(10.0, 5.0) == FREE           # the water nearer than the echo, as in eq. 20


def test_an_arc_seen_through_everywhere_is_occupied_whole():
    grid = OccupancyGrid(n=200, cell=0.1, mode="consistent")
    rows, cols = _arc(grid, (10.0, 1.0), 0.0, 10.0)
    grid.set_state(*grid.center_of(rows, cols), FREE)
    grid.update_beam((10.0, 1.0), 0.0, W, 10.0)       # the map was wrong there: the echo says so
    assert (grid.states()[rows, cols] == OCCUPIED).all()


def test_simultaneous_beams_are_judged_on_the_map_before_the_ping():
    """One beam's pass in the same update does not unmark another beam's echo (as in eq. 20)."""
    grid = OccupancyGrid(n=200, cell=0.1, mode="consistent")
    rows, cols = _arc(grid, (10.0, 1.0), 0.0, 10.0)
    grid.update_beams(np.array([[10.0, 1.0], [10.0, 1.0]]), np.array([0.0, 0.0]), np.array([W, W]),
                      np.array([10.0, 15.0]), np.array([True, True]))
    assert (grid.states()[rows, cols] == OCCUPIED).all()


def test_a_returning_beam_puts_no_phantom_in_the_free_column_over_a_top():
    """Test 7's case: the survey has seen z0 of water over a top; the beam turning back grazes the
    top, and its arc spans the column over it. Eq. 20 puts the highest obstacle metres above the
    top; the consistent sensor keeps it on the top."""
    tops = {}
    for mode in ("ideal", "consistent"):
        grid = OccupancyGrid(n=300, cell=0.1, mode=mode)
        top_x = 20.05
        grid.set_state(top_x, 10.05, OCCUPIED)                       # the top, at z = 10
        column = 10.05 - 0.1 * np.arange(1, 31)
        grid.set_state(np.full(column.size, top_x), column, FREE)    # 3 m of water over it
        sensor = (8.0, 10.5)
        angle = math.atan2(top_x - sensor[0], 10.0 - sensor[1]) + 0.8 * W   # the beam's lower edge on the top
        grid.update_beam(sensor, angle, W, math.hypot(top_x - sensor[0], 10.0 - sensor[1]))
        answer = grid.window_search((top_x, 10.05), size=50, clearance_cells=30)
        tops[mode] = (answer.z, answer.free_over)
    assert tops["ideal"][0] < 10.05 - 0.5 and not tops["ideal"][1]
    assert tops["consistent"] == (pytest.approx(10.05), True)


def test_the_window_narrowed_to_a_column_finds_only_the_obstacle_under_the_point():
    grid = OccupancyGrid(n=100, cell=0.1)
    grid.set_state(5.05, 6.45, OCCUPIED)                  # under the point
    grid.set_state(5.55, 6.05, OCCUPIED)                  # ahead of it, higher
    point = (5.05, 5.05)
    assert grid.window_search(point, size=30, z_direction=1).z == pytest.approx(6.05)
    under = grid.window_search(point, size=30, z_direction=1, columns=1)
    assert (under.found, under.x, under.z) == (True, pytest.approx(5.05), pytest.approx(6.45))
    grid.set_state(5.05, 6.45, UNKNOWN)
    assert grid.window_search(point, size=30, z_direction=1, columns=1).found is False
    with pytest.raises(ValueError):
        grid.window_search(point, size=30, columns=31)
