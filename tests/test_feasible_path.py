"""The feasibility bound of the altitude claims (aop.scenario.feasible, docs/metrics.md): the deepest
path at least z0 above the bed whose slope never exceeds tan γmax."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aop.scenario.feasible import bound_altitudes, bound_percentiles, deepest_path, longest_climb

SLOPE = math.tan(math.radians(30.0))


def test_a_flat_bed_gives_z0_everywhere():
    x = np.linspace(-50.0, 550.0, 601)
    alt = bound_altitudes([0.0, 500.0], [80.0, 80.0], x, z0=10.0, max_slope=SLOPE)
    assert np.allclose(alt, 10.0)
    assert bound_percentiles([0.0, 500.0], [80.0, 80.0], x, 10.0, SLOPE) == pytest.approx([10.0, 10.0])


@pytest.mark.parametrize("height", [5.0, 20.0, 60.0])
def test_a_vertical_step_gives_a_ramp_of_length_height_over_slope(height):
    """A bed 100 m deep rising by `height` at x = 200 (a wall with a 1 µm run): the path climbs at
    exactly tan γmax and reaches z0 above the top as the wall begins, so it starts climbing
    height / tan γmax before it; after the step (and far before it) it holds z0."""
    bx, bd = [0.0, 200.0, 200.000001, 400.0], [100.0, 100.0, 100.0 - height, 100.0 - height]
    x = np.linspace(0.0, 400.0, 40001)
    path = deepest_path(bx, bd, 10.0, SLOPE, x)
    ramp = x[(path < 90.0 - 1e-9) & (x < 200.0)]
    assert ramp[-1] - ramp[0] == pytest.approx(height / SLOPE, abs=0.02)
    assert np.allclose(path[x > 200.001], 90.0 - height)
    assert np.allclose(path[x < 200.0 - height / SLOPE - 0.01], 90.0)
    assert np.all(np.abs(np.diff(path) / np.diff(x)) <= SLOPE + 1e-6)
    assert longest_climb(bx, bd, x, 10.0, SLOPE) == pytest.approx(height / SLOPE, abs=0.01)
    # sampled coarsely and only just past the wall: the same length, to within the 7 m spacing
    assert longest_climb(bx, bd, np.arange(0.0, 204.0, 7.0), 10.0, SLOPE) == pytest.approx(height / SLOPE, abs=7.0)


def test_a_falling_cliff_is_not_followed_down_faster_than_the_slope():
    """Over a cliff that falls by 50 m the path dives at tan γmax: the altitude just past the edge is
    about z0 + 50 m, more than 2·z0, and comes back to z0 after 50 / tan γmax."""
    bx, bd = [0.0, 100.0, 100.000001, 400.0], [40.0, 40.0, 90.0, 90.0]
    x = np.linspace(0.0, 400.0, 4001)
    alt = bound_altitudes(bx, bd, x, 10.0, SLOPE)
    assert alt[x > 100.001][0] == pytest.approx(60.0, abs=0.1)
    assert np.allclose(alt[x > 100.0 + 50.0 / SLOPE + 0.1], 10.0)
    assert longest_climb(bx, bd, x, 10.0, SLOPE) == 0.0          # a fall asks for no climb


def test_the_surface_clamp_keeps_the_path_in_the_water():
    """A shoal 4 m deep under a surface at 0: the path cannot go above the surface, so over the
    shoal it sits at the surface, 4 m above the bed (less than z0)."""
    bx, bd = [0.0, 100.0, 110.0, 200.0], [50.0, 4.0, 4.0, 50.0]
    x = np.linspace(0.0, 200.0, 2001)
    path = deepest_path(bx, bd, 10.0, SLOPE, x, surface_depth=0.0)
    assert path.min() == 0.0
    assert np.allclose(bound_altitudes(bx, bd, [105.0], 10.0, SLOPE, surface_depth=0.0), 4.0)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        deepest_path([0.0, 0.0], [1.0, 2.0], 10.0, SLOPE)
    with pytest.raises(ValueError):
        deepest_path([0.0, 1.0], [1.0, 2.0], 0.0, SLOPE)
    with pytest.raises(ValueError):
        deepest_path([0.0, 1.0], [1.0, 2.0], 10.0, -1.0)


beds = st.lists(st.tuples(st.floats(0.1, 30.0), st.floats(5.0, 200.0)), min_size=2, max_size=40)


@settings(max_examples=200, deadline=None)
@given(beds, st.floats(1.0, 20.0), st.floats(0.05, 3.0))
def test_the_path_keeps_z0_and_its_slope_bound_and_is_the_deepest(steps, z0, slope):
    """On any bed: never within z0 of the bed, never steeper than the slope bound, and touching
    b − z0 somewhere (no deeper path exists: it is the pointwise minimum of the cones)."""
    bx = np.cumsum([dx for dx, _ in steps])
    bd = np.array([d for _, d in steps])
    x = np.union1d(bx, np.linspace(bx[0] - 10.0, bx[-1] + 10.0, 500))
    path = deepest_path(bx, bd, z0, slope, x)
    bed = np.interp(x, bx, bd)
    assert np.all(path <= bed - z0 + 1e-9)
    assert np.all(np.abs(np.diff(path)) <= slope * np.diff(x) + 1e-9)
    assert np.min(bed - z0 - path) == pytest.approx(0.0, abs=1e-9)
    # the deepest: every sample lies on the cone of a point where the path touches b − z0, so no
    # s-Lipschitz path below b − z0 can be deeper there
    at_bed = np.isclose(path, bed - z0, atol=1e-9)
    apexes = x[at_bed]
    cones = (bed - z0)[at_bed][None, :] + slope * np.abs(x[:, None] - apexes[None, :])
    assert np.allclose(path, cones.min(axis=1), atol=1e-9)
