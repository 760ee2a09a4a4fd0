"""Occupancy grid: eq. 20's sector update, log-odds, scrolling, the Fig. 6 window search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.plants.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from aop.plants.sonar import SpecularMissModel, tank_array
from aop.plants.terrain import tank

SYMBOL = {".": UNKNOWN, "f": FREE, "#": OCCUPIED}


def picture(text: str) -> np.ndarray:
    return np.array([[SYMBOL[c] for c in line.strip()] for line in text.strip().splitlines()], dtype=np.int8)


def test_sector_update_marks_the_hand_checked_cells():
    # Cells of 1 m, sensor at the centre of cell (row 3, col 0), beam forward (+x), σφ = 20°,
    # range 4 m. Row 3: centres at r = 0..3 < 3.5 FREE, r = 4 OCCUPIED. Rows 2 and 4 enter the
    # sector at dx ≥ 1 / tan 20° = 2.75: dx = 3 (r = 3.16) FREE, dx = 4 (r = 4.12) OCCUPIED,
    # dx = 5 (r = 5.10 > 4.5) untouched. Rows 1 and 5 would need dx ≥ 5.5, beyond r = 4.5.
    grid = OccupancyGrid(n=8, cell=1.0, origin=(0.0, 0.0))
    grid.update_beam((0.5, 3.5), math.pi / 2, math.radians(20.0), 4.0)
    assert np.array_equal(grid.states(), picture("""
        ........
        ........
        ...f#...
        ffff#...
        ...f#...
        ........
        ........
        ........
    """))


def test_eq20_three_states_and_counts():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0))
    assert grid.counts() == {"unknown": 10_000, "free": 0, "occupied": 0}
    grid.update_beam((5.05, 1.05), 0.0, math.radians(5.0), 6.0)  # straight down, range 6 m
    counts = grid.counts()
    assert counts["free"] > 0 and counts["occupied"] > 0 and counts["unknown"] > 0
    assert grid.state_at(5.05, 7.05) == OCCUPIED  # on the arc
    assert grid.state_at(5.0, 4.0) == FREE  # nearer, in the beam
    assert grid.state_at(5.0, 8.0) == UNKNOWN  # beyond the echo: kept
    assert grid.state_at(2.0, 4.0) == UNKNOWN  # outside the beam
    assert grid.state_at(-3.0, 4.0) == UNKNOWN  # off the grid


def test_no_echo_frees_the_whole_sector_to_max_range():
    grid = OccupancyGrid(n=200, cell=0.1, origin=(0.0, 0.0))
    grid.update_beam((1.0, 10.0), math.pi / 2, math.radians(4.0), 0.0, echo=False, max_range=13.0)
    assert grid.counts()["occupied"] == 0
    assert grid.state_at(13.9, 10.0) == FREE
    assert grid.state_at(14.2, 10.0) == UNKNOWN


def test_latest_measurement_wins_but_simultaneous_echo_beats_pass():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0))
    grid.update_beam((1.05, 5.05), math.pi / 2, math.radians(3.0), 4.0)  # hit at x = 5.05
    assert grid.state_at(5.05, 5.05) == OCCUPIED
    grid.update_beam((1.05, 5.05), math.pi / 2, math.radians(3.0), 7.0)  # later: the beam goes on
    assert grid.state_at(5.05, 5.05) == FREE
    # Two beams of one call disagree about that cell: the echo wins.
    grid.update_beams(np.array([[1.05, 5.05], [1.05, 5.05]]), [math.pi / 2, math.pi / 2],
                      math.radians(3.0), [4.0, 7.0], [True, True])
    assert grid.state_at(5.05, 5.05) == OCCUPIED


def brute_force_sector(grid, p, angle, half_width, m, echo, max_range):
    """Plain per-cell loop over the whole grid: the specification of eq. 20's sector."""
    free, occupied = set(), set()
    outer = m + grid.cell / 2 if echo else max_range
    for row in range(grid.n):
        for col in range(grid.n):
            x, z = grid.center_of(row, col)
            dx, dz = x - p[0], z - p[1]
            along = dx * math.sin(angle) + dz * math.cos(angle)
            across = abs(dx * math.cos(angle) - dz * math.sin(angle))
            r = math.hypot(dx, dz)
            if across <= along * math.tan(half_width) and r <= outer:
                (free if (not echo or r < m - grid.cell / 2) else occupied).add((row, col))
    return free, occupied


def test_vectorised_sector_matches_the_per_cell_definition():
    rng = np.random.default_rng(8)
    for _ in range(60):
        grid = OccupancyGrid(n=30, cell=0.25, origin=tuple(rng.uniform(-2, 2, 2)))
        p = tuple(rng.uniform(-1, 8, 2))
        args = (rng.uniform(-4, 8), rng.uniform(0.02, 1.2), rng.uniform(0, 6), rng.random() < 0.8,
                rng.uniform(1, 7))
        (fr, fc), (orow, ocol) = grid.sector_cells(p, *args)
        free, occupied = brute_force_sector(grid, p, *args)
        assert set(zip(fr.tolist(), fc.tolist())) == free
        assert set(zip(orow.tolist(), ocol.tolist())) == occupied


def test_horizontal_beam_edge_is_handled():
    # σφ equal to the beam's tilt from horizontal puts one edge exactly along x.
    grid = OccupancyGrid(n=40, cell=0.25, origin=(0.0, 0.0))
    args = (math.radians(85.0), math.radians(5.0), 6.0, True, 50.0)
    (fr, fc), (orow, ocol) = grid.sector_cells((0.3, 5.0), *args)
    free, occupied = brute_force_sector(grid, (0.3, 5.0), *args)
    assert set(zip(fr.tolist(), fc.tolist())) == free and occupied == set(zip(orow.tolist(), ocol.tolist()))


def test_logodds_accumulates_clamps_and_thresholds():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0), mode="logodds")
    grid.update_beam((5.05, 1.05), 0.0, math.radians(5.0), 6.0)
    assert grid.state_at(5.05, 7.05) == OCCUPIED and grid.state_at(5.05, 4.05) == FREE
    for _ in range(9):
        grid.update_beam((5.05, 1.05), 0.0, math.radians(5.0), 6.0)
    values = grid.log_odds_values()
    assert values[grid.cell_of(5.05, 7.05)] == pytest.approx(grid.log_odds.maximum)
    assert values[grid.cell_of(5.05, 4.05)] == pytest.approx(grid.log_odds.minimum)
    assert grid.state_at(5.05, 9.05) == UNKNOWN
    # One contrary pass does not flip a well-established obstacle in log-odds mode.
    grid.update_beam((5.05, 1.05), 0.0, math.radians(5.0), 8.0)
    assert grid.state_at(5.05, 7.05) == OCCUPIED
    image = grid.as_image()
    assert image.min() >= 0.0 and image.max() <= 1.0
    assert image[grid.cell_of(5.05, 9.05)] == pytest.approx(0.7)  # one hit: p = 0.7
    assert image[grid.cell_of(8.05, 9.05)] == pytest.approx(0.5)  # never seen


def test_ideal_image_encodes_states():
    grid = OccupancyGrid(n=10, cell=1.0)
    grid.set_state([0.5, 1.5], [0.5, 0.5], FREE)
    grid.set_state(2.5, 0.5, OCCUPIED)
    assert grid.as_image()[0, :4].tolist() == [0.0, 0.0, 1.0, 0.5]


def test_scrolling_keeps_the_overlap_and_unknowns_enter():
    grid = OccupancyGrid(n=50, cell=0.2, origin=(10.0, 20.0))
    rng = np.random.default_rng(3)
    xs = rng.uniform(10.0, 20.0, 400)
    zs = rng.uniform(20.0, 30.0, 400)
    states = rng.integers(0, 3, 400)
    for s in (FREE, OCCUPIED):
        grid.set_state(xs[states == s], zs[states == s], s)
    before = grid.state_at(xs, zs)
    shift = grid.scroll_to((12.05, 19.0))  # 2.05 m east (rounded to 10 cells), 1 m up
    assert shift == (-5, 10)
    assert grid.origin == pytest.approx((12.0, 19.0))
    after = grid.state_at(xs, zs)
    kept = grid.contains(xs, zs)
    assert kept.any() and (~kept).any()
    assert np.array_equal(after[kept], before[kept])
    assert np.all(grid.states()[:5] == UNKNOWN)  # the rows that entered at the top
    assert np.all(grid.states()[:, -10:] == UNKNOWN)  # the columns that entered at the east
    grid.recenter(100.0, 100.0)  # far away: nothing overlaps
    assert grid.counts()["unknown"] == 2500
    assert grid.contains(100.0, 100.0)
    assert grid.cell_of(100.0, 100.0) == (25, 25)


def window_map() -> OccupancyGrid:
    """A 0.1 m grid with the origin at (0, 0): a low obstacle and a higher one, FREE above them."""
    grid = OccupancyGrid(n=200, cell=0.1, origin=(0.0, 0.0))
    cols = np.arange(200)
    x, _ = grid.center_of(0, cols)
    grid.set_state(x, np.full(200, 15.05), OCCUPIED)  # a bed at z ≈ 15
    grid.set_state(np.full(20, 3.05), 14.05 - np.arange(20) * 0.1, OCCUPIED)  # a post up to z ≈ 12.15
    return grid


def test_window_search_finds_the_highest_obstacle():
    grid = window_map()
    # The whole window (connected=False): the post floats over the bed in this map.
    result = grid.window_search((1.0, 15.5), connected=False)  # 50 cells forward, 50 up from (1, 15.5)
    assert result.found
    assert result.x == pytest.approx(3.05) and result.z == pytest.approx(12.15)
    assert not result.free_over  # nothing above the post has been scanned
    assert result.n_occupied == 50 + 20 and result.n_unknown == 2500 - 70


def test_window_search_reports_free_space_over_the_obstacle():
    grid = window_map()
    rows = np.arange(200)
    _, z = grid.center_of(rows, 0)
    above = z < 12.1
    grid.set_state(np.full(above.sum(), 3.05), z[above], FREE)
    result = grid.window_search((1.0, 15.5), connected=False)
    assert result.free_over
    # The window's top row is 49 rows above the origin's (z 10.65); the post top is at 12.15.
    assert result.free_above_m == pytest.approx(1.5)
    # A clearance check higher than the window: still FREE up to the grid's top.
    assert grid.window_search((1.0, 15.5), clearance_cells=100, connected=False).free_over
    # One unknown cell in the checked column breaks it.
    grid.set_state(3.05, 11.55, UNKNOWN)
    result = grid.window_search((1.0, 15.5), connected=False)
    assert not result.free_over and result.free_above_m == pytest.approx(0.5)


def test_window_search_ties_go_to_the_nearest_in_x():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0))
    grid.set_state([1.55, 4.05, 2.55], [3.05, 3.05, 3.05], OCCUPIED)
    result = grid.window_search((1.0, 5.0))
    assert result.x == pytest.approx(1.55)
    backward = grid.window_search((4.5, 5.0), x_direction=-1)
    assert backward.x == pytest.approx(4.05)


def test_window_search_on_an_empty_window_and_outside_obstacles():
    grid = window_map()
    empty = grid.window_search((10.0, 10.0))  # above everything
    assert not empty.found and math.isnan(empty.x) and empty.row == -1 and not empty.free_over
    assert empty.n_unknown == 2500
    # The post is 2 m ahead; a window 1 m wide does not reach it.
    assert not grid.window_search((0.0, 14.0), size=10).found
    # Downward window from above the post reaches the bed and the post top.
    down = grid.window_search((2.6, 11.0), z_direction=1)
    assert down.found and down.z == pytest.approx(12.15)
    # A window partly off the grid treats the outside as unknown.
    off = grid.window_search((-4.0, 15.5), connected=False)
    assert off.found and off.n_unknown > 0 and off.x == pytest.approx(0.05)


def test_update_reading_maps_a_tank_ping():
    terrain = tank()
    sonar = tank_array(1, range_noise_std=0.0, miss_model=SpecularMissModel(1000.0, 1.0))
    reading = sonar.ping(terrain, (2.0, 7.0), 0.0, np.random.default_rng(0))
    grid = OccupancyGrid(origin=(-5.0, -10.0))
    grid.update_reading((2.0, 7.0), reading, sonar)
    assert grid.state_at(2.05, 9.95) == OCCUPIED  # the floor, 3 m below
    assert grid.state_at(2.05, 0.05) == OCCUPIED  # the tank's far side, 7 m above
    assert grid.state_at(2.05, 8.55) == FREE
    assert grid.state_at(2.05, 10.55) == UNKNOWN  # inside the floor: never seen


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError):
        OccupancyGrid(mode="bayes")
    grid = OccupancyGrid(n=10)
    with pytest.raises(ValueError):
        grid.update_beam((0.0, 0.0), 0.0, math.radians(95.0), 1.0)
    with pytest.raises(ValueError):
        grid.window_search((0.0, 0.0), x_direction=0)
    with pytest.raises(ValueError):
        grid.log_odds_values()


def test_cached_sector_template_matches_the_per_cell_definition():
    # The first sighting of a geometry takes the row-run path, the second builds a template, later
    # ones reuse it (fast path on the grid, clipped path at its edges): all must give eq. 20's cells.
    rng = np.random.default_rng(21)
    for _ in range(40):
        grid = OccupancyGrid(n=30, cell=0.25, origin=tuple(rng.uniform(-2, 2, 2)))
        p = tuple(rng.uniform(-1, 8, 2))
        args = (rng.uniform(-4, 8), rng.uniform(0.02, 1.2), rng.uniform(0, 6), rng.random() < 0.8,
                rng.uniform(1, 7))
        free, occupied = brute_force_sector(grid, p, *args)
        for sighting in range(3):
            (fr, fc), (orow, ocol) = grid.sector_cells(p, *args)
            assert set(zip(fr.tolist(), fc.tolist())) == free, sighting
            assert set(zip(orow.tolist(), ocol.tolist())) == occupied, sighting
        assert grid._templates  # the template path was taken
        # A shorter range of the same beam reuses the template as a shorter prefix.
        shorter = (args[0], args[1], args[2] / 2, args[3], args[4] / 2)
        free, occupied = brute_force_sector(grid, p, *shorter)
        grid.sector_cells(p, *shorter)
        (fr, fc), (orow, ocol) = grid.sector_cells(p, *shorter)
        assert set(zip(fr.tolist(), fc.tolist())) == free
        assert set(zip(orow.tolist(), ocol.tolist())) == occupied


def test_template_path_updates_like_the_row_run_path():
    # Same beams, twice each on a fresh grid: the second pass uses templates; the maps agree, in
    # both modes, and the template cache stays bounded.
    beams = [((25.03, 20.07), math.radians(a), math.radians(5.0), 13.0) for a in (0, 30, 90, 200)]
    for mode in ("ideal", "logodds"):
        once, thrice = OccupancyGrid(mode=mode), OccupancyGrid(mode=mode)
        for beam in beams:
            once.update_beam(*beam)
            thrice.sector_cells(*beam)
            thrice.sector_cells(*beam)
            thrice.update_beam(*beam)
        assert len(thrice._templates) == len(beams)
        assert np.array_equal(once.states(), thrice.states())
        if mode == "logodds":
            assert np.allclose(once.log_odds_values(), thrice.log_odds_values())
    grid = OccupancyGrid(n=50, cell=0.1)
    for k in range(200):
        for _ in range(2):
            grid.update_beam((2.5, 0.5), 0.01 * k, 0.1, 1.0)
    from aop.plants.grid import TEMPLATE_CACHE_SIZE
    assert len(grid._templates) <= TEMPLATE_CACHE_SIZE


def test_simultaneous_echo_beats_pass_on_the_template_path():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0))
    for _ in range(2):  # warm the templates
        grid.sector_cells((1.05, 5.05), math.pi / 2, math.radians(3.0), 4.0)
        grid.sector_cells((1.05, 5.05), math.pi / 2, math.radians(3.0), 7.0)
    grid.update_beams(np.array([[1.05, 5.05], [1.05, 5.05]]), [math.pi / 2, math.pi / 2],
                      math.radians(3.0), [7.0, 4.0], [True, True])
    assert grid._templates
    assert grid.state_at(5.05, 5.05) == OCCUPIED
    grid.update_beam((1.05, 5.05), math.pi / 2, math.radians(3.0), 7.0)
    assert grid.state_at(5.05, 5.05) == FREE


def test_window_search_takes_the_obstacle_connected_to_the_nearest_echo():
    """§4.3: "the obstacle at the highest altitude near the received coordinates": a post standing
    on the bed is that obstacle; an echo elsewhere in the window (the tank's far side seen past it)
    is not, unless the whole window is searched."""
    grid = window_map()
    grid.set_state(np.full(10, 3.05), 14.95 - np.arange(10) * 0.1, OCCUPIED)  # the post's foot
    far = grid.window_search((1.0, 15.5))
    assert far.found and far.x == pytest.approx(3.05) and far.z == pytest.approx(12.15)
    grid.set_state(np.arange(45, 50) * 0.1 + 0.05, np.full(5, 11.05), OCCUPIED)  # a detached echo
    assert grid.window_search((1.0, 15.5)).z == pytest.approx(12.15)
    assert grid.window_search((1.0, 15.5), connected=False).z == pytest.approx(11.05)


def test_window_search_ignores_an_echo_far_from_the_origin():
    grid = OccupancyGrid(n=100, cell=0.1, origin=(0.0, 0.0))
    grid.set_state(4.05, 1.05, OCCUPIED)        # 4.8 m from the origin: not "near" it
    result = grid.window_search((1.0, 5.0), clearance_cells=30)
    assert not result.found and math.isnan(result.x) and not result.free_over
    assert result.n_occupied == 1
    # The whole-window search still takes it.
    assert grid.window_search((1.0, 5.0), connected=False).found
    # Within size/2 cells it is near enough.
    assert grid.window_search((2.5, 3.0), clearance_cells=30).found
