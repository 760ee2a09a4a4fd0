"""Terrain: generators, clearance queries, the CSV format and its errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aop.plants.errors import InputError
from aop.plants.terrain import BED, CEILING, Terrain, smooth, steep, tank


def flat(depth: float = 20.0, obstacles=()) -> Terrain:
    return Terrain(np.array([-100.0, 100.0]), np.array([depth, depth]), obstacles=obstacles)


# ------------------------------------------------------------------------------------ generators

@pytest.mark.parametrize("make", [smooth, steep])
def test_simulation_terrains_are_valid_profiles(make):
    terrain = make(np.random.default_rng(7))
    x, depth = terrain.profile_x, terrain.profile_depth
    assert np.all(np.diff(x) > 0)
    assert np.all(np.isfinite(depth))
    assert 500.0 <= x[-1] - x[0] <= 2000.0
    assert 10.0 < depth.min() and depth.max() < 150.0  # tens of metres to ~100 m


def test_smooth_is_gentle_and_steep_is_steep():
    rng = np.random.default_rng(3)
    gentle = smooth(rng)
    abrupt = steep(rng)
    assert gentle.slopes_deg().max() <= 8.0 + 1e-9
    assert abrupt.slopes_deg().max() >= 60.0
    # Not one lucky cliff: several segments of the steep bed are steeper than anything smooth.
    assert np.count_nonzero(abrupt.slopes_deg() > 30.0) >= 5


def test_generators_are_deterministic_in_their_seed():
    a = steep(np.random.default_rng(11))
    b = steep(np.random.default_rng(11))
    c = steep(np.random.default_rng(12))
    assert np.array_equal(a.profile_depth, b.profile_depth)
    assert not np.array_equal(a.profile_x, c.profile_x) or not np.array_equal(a.profile_depth, c.profile_depth)


def test_tank_has_plate_wall_and_a_dangerous_highest_hill():
    terrain = tank()
    assert len(terrain.obstacles) == 2  # the rough plate and the wall
    assert terrain.ceiling == 0.0
    length = terrain.x_range[1] - terrain.x_range[0]
    assert 20.0 <= length <= 60.0
    # A carriage at 3 m altitude over the floor (z = 7) is below the highest hill's top: a pure
    # terrain follower must climb it or hit it.
    top = terrain.top_depth(np.linspace(*terrain.x_range, 3001))
    assert top.min() < 7.0 - 0.5
    assert terrain.profile_depth.max() - top.min() > 5.0  # valley to hill top: several metres
    # The plate carries roughness: its exposed side is not a straight line.
    plate = terrain.obstacles[0]
    upper = plate[: len(plate) // 2]
    chord = upper[-1] - upper[0]
    rel = upper - upper[0]
    offsets = (chord[0] * rel[:, 1] - chord[1] * rel[:, 0]) / np.linalg.norm(chord)
    assert np.ptp(offsets) > 0.05
    # Jittered variants differ, deterministically.
    assert np.array_equal(tank(np.random.default_rng(1)).profile_depth, tank(np.random.default_rng(1)).profile_depth)
    assert not np.array_equal(tank(np.random.default_rng(1)).profile_depth, terrain.profile_depth)


def test_segments_cover_bed_extensions_obstacles_and_ceiling():
    terrain = tank()
    n_bed = terrain.profile_x.size + 1
    assert np.count_nonzero(terrain.owner == BED) == n_bed
    assert np.count_nonzero(terrain.owner == CEILING) == 1
    assert terrain.solid_segments.shape[0] == terrain.segments.shape[0] - 1
    with pytest.raises(ValueError):
        terrain.segments[0, 0, 0] = 1.0  # immutable


# ---------------------------------------------------------------------------------------- queries

def test_altitude_on_a_sloping_bed_is_bed_depth_minus_depth():
    terrain = Terrain(np.array([0.0, 10.0, 20.0]), np.array([10.0, 20.0, 15.0]))
    x = np.array([0.0, 5.0, 10.0, 15.0, -50.0, 80.0])
    z = np.array([4.0, 5.0, 19.0, 10.0, 0.0, 5.0])
    assert np.allclose(terrain.altitude(x, z), [6.0, 10.0, 1.0, 7.5, 10.0, 10.0])
    assert np.allclose(terrain.bed_depth(x), [10.0, 15.0, 20.0, 17.5, 10.0, 15.0])


def test_altitude_sees_an_obstacle_below_but_not_above():
    plate = np.array([[4.0, 14.0], [6.0, 14.0], [6.0, 15.0], [4.0, 15.0]])  # top at depth 14
    terrain = flat(20.0, obstacles=(plate,))
    assert terrain.altitude(5.0, 10.0) == pytest.approx(4.0)  # plate below
    assert terrain.altitude(5.0, 16.0) == pytest.approx(4.0)  # under the plate: the bed
    assert terrain.altitude(8.0, 10.0) == pytest.approx(10.0)  # beside it
    assert terrain.altitude(5.0, 14.5) == pytest.approx(-0.5)  # inside: minus the way up
    assert terrain.altitude(5.0, 21.0) == pytest.approx(-1.0)  # below the bed
    assert list(terrain.is_solid([5.0, 5.0, 5.0, 8.0], [14.5, 13.0, 16.0, 21.0])) == [True, False, False, True]


def test_distance_and_clearance_are_euclidean_and_signed():
    wall = np.array([[10.0, 10.0], [11.0, 10.0], [11.0, 20.0], [10.0, 20.0]])
    terrain = flat(20.0, obstacles=(wall,))
    x = np.array([0.0, 7.0, 10.5, 10.5])
    z = np.array([12.0, 12.0, 15.0, 25.0])
    assert np.allclose(terrain.distance(x, z), [8.0, 3.0, 0.5, 5.0])
    assert np.allclose(terrain.clearance(x, z), [8.0, 3.0, -0.5, -5.0])


def test_queries_broadcast_over_arrays():
    terrain = tank()
    x = np.linspace(0.0, 30.0, 40)[:, None]
    z = np.linspace(1.0, 12.0, 30)[None, :]
    alt = terrain.altitude(x, z)
    assert alt.shape == (40, 30)
    assert terrain.distance(x, z).shape == (40, 30)
    # Altitude never exceeds the Euclidean distance where positive (a vertical path is one path).
    assert np.all(terrain.distance(x, z)[alt > 0] <= alt[alt > 0] + 1e-9)


# -------------------------------------------------------------------------------------------- CSV

def test_csv_round_trip_is_exact(tmp_path):
    terrain = smooth(np.random.default_rng(5), length=300.0)
    path = tmp_path / "bed.csv"
    terrain.to_csv(path)
    back = Terrain.from_csv(path)
    assert np.array_equal(back.profile_x, terrain.profile_x)
    assert np.array_equal(back.profile_depth, terrain.profile_depth)


def test_csv_accepts_blank_lines_crlf_and_bom(tmp_path):
    path = tmp_path / "ok.csv"
    path.write_bytes(b"\xef\xbb\xbfx, depth\r\n0,10\r\n\r\n5,12.5\r\n")
    terrain = Terrain.from_csv(path)
    assert terrain.profile_x.tolist() == [0.0, 5.0]
    assert terrain.profile_depth.tolist() == [10.0, 12.5]


def test_to_csv_refuses_to_drop_obstacles_silently(tmp_path):
    with pytest.raises(ValueError, match="only the bed"):
        tank().to_csv(tmp_path / "t.csv")
    tank().to_csv(tmp_path / "t.csv", drop_obstacles=True)
    assert Terrain.from_csv(tmp_path / "t.csv").obstacles == ()


BAD_CSVS = [
    ("empty", b"", 1, "empty"),
    ("only_blank", b"\n\n", 1, "empty"),
    ("odd_header", b"x,z\n0,1\n1,2\n", 1, "header"),
    ("missing_header", b"0,10\n1,11\n", 1, "header"),
    ("three_columns", b"x,depth\n0,10\n1,11,5\n", 3, "2 columns"),
    ("one_column", b"x,depth\n0\n1,11\n", 2, "2 columns"),
    ("not_a_number", b"x,depth\n0,10\n1,deep\n", 3, "depth is not a number"),
    ("nan", b"x,depth\n0,10\nnan,11\n", 3, "finite"),
    ("inf", b"x,depth\n0,10\n1,inf\n", 3, "finite"),
    ("not_increasing", b"x,depth\n0,10\n2,11\n2,12\n", 4, "strictly increasing"),
    ("decreasing", b"x,depth\n0,10\n-1,11\n", 3, "strictly increasing"),
    ("negative_depth", b"x,depth\n0,10\n1,-2\n", 3, ">= 0"),
    ("one_row", b"x,depth\n0,10\n", 2, "at least 2 rows"),
    ("binary", b"x,depth\n0,10\n\x00\x01\x02\n", 3, "binary"),
    ("latin1", b"x,depth\n0,10\n1,1\xe92\n", 3, "UTF-8"),
]


@pytest.mark.parametrize("name, content, line, message", BAD_CSVS, ids=[c[0] for c in BAD_CSVS])
def test_bad_csv_is_rejected_with_file_and_line(tmp_path, name, content, line, message):
    path = tmp_path / f"{name}.csv"
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        Terrain.from_csv(path)
    err = info.value
    assert err.path == str(path)
    assert err.line == line
    assert message in err.message
    assert err.render().startswith(f"{path}:{line}: error: ")


def test_missing_csv_is_an_input_error(tmp_path):
    path = tmp_path / "nope.csv"
    with pytest.raises(InputError) as info:
        Terrain.from_csv(path)
    assert info.value.render().startswith(f"{path}: error: cannot read")


def test_constructor_rejects_malformed_profiles():
    with pytest.raises(ValueError):
        Terrain(np.array([0.0, 0.0]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        Terrain(np.array([0.0]), np.array([1.0]))
    with pytest.raises(ValueError):
        Terrain(np.array([0.0, 1.0]), np.array([1.0, math.nan]))


def test_tank_far_side_is_a_solid_wall_and_the_sea_surface_is_not():
    """The tank's north side (its ceiling, z = 0) is a wall: solid above it, part of the distance,
    a negative altitude past it. The simulations' sea surface stays open."""
    terrain = tank()
    assert terrain.ceiling_solid
    assert terrain.distance(5.0, 0.4) == pytest.approx(0.4)
    assert terrain.is_solid(5.0, -0.1) and not terrain.is_solid(5.0, 0.1)
    assert terrain.altitude(5.0, -0.5) == pytest.approx(-0.5)
    assert terrain.clearance(5.0, -0.5) < 0
    assert terrain.altitude(5.0, 7.0) == pytest.approx(3.0)   # the bed below is unchanged
    sea = smooth(np.random.default_rng(0))
    assert not sea.ceiling_solid
    assert not sea.is_solid(5.0, -1.0) and sea.distance(5.0, 0.4) > 10.0
    with pytest.raises(ValueError):
        Terrain(np.array([0.0, 1.0]), np.array([5.0, 5.0]), ceiling_solid=True)


@pytest.mark.parametrize("make, kwargs, match", [
    (steep, {"length": -5.0}, r"steep: length must be positive, got -5\.0"),
    (steep, {"length": 0.0}, r"steep: length must be positive"),
    (steep, {"length": math.nan}, r"steep: length must be a finite number"),
    (smooth, {"length": -5.0}, r"smooth: length must be positive"),
    (smooth, {"spacing": 0.0}, r"smooth: spacing must be positive"),
    (smooth, {"length": 1.0, "spacing": 2.5}, r"spacing must not exceed length"),
    (smooth, {"wavelengths": (600.0, 80.0)}, r"wavelengths must be \(min, max\)"),
    (steep, {"n_steps": 3.5}, r"n_steps must be an integer"),
    (steep, {"n_steps": 40}, r"n_steps must be at most 26"),
    (steep, {"cliff_slope_deg": (60.0, 90.0)}, r"cliff_slope_deg max must be less than 90"),
    (tank, {"length": -1.0}, r"tank: length must be positive"),
    (tank, {"roughness_wavelength": 0.0}, r"tank: roughness_wavelength must be positive"),
])
def test_generators_reject_bad_parameters_up_front_naming_them_without_numpy_warnings(make, kwargs, match):
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # a numpy RuntimeWarning would fail the test
        with pytest.raises(ValueError, match=match):
            make(np.random.default_rng(0), **kwargs)
