"""Terrain kinds (plants.terrain_kinds): every kind makes a valid, deterministic profile that leaves
room for the reference altitude, bad parameters are refused by name, and the paper's kinds equal
what a scenario draws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aop.plants import terrain_kinds
from aop.plants.terrain_kinds import KINDS, ROOM, TerrainKindError, make
from aop.scenario import load
from aop.scenario.build import make_terrain

REQUIRED = {"smooth", "steep", "ridge_field", "canyon", "shelf_break", "seamount", "escarpment",
            "fractal", "stairs"}


def test_the_registry_holds_the_required_kinds_and_tank_courses():
    assert REQUIRED <= set(terrain_kinds.names("vehicle"))
    assert len(terrain_kinds.names("tank")) >= 2
    for kind in KINDS.values():
        assert kind.source and kind.summary and kind.shallowest_text
        for p in kind.params:    # every default passes its own check
            assert p.doc and p.check(kind.name, p.default)[1] == []


@pytest.mark.parametrize("name", sorted(KINDS))
def test_each_kind_is_a_valid_deterministic_profile_with_room_for_z0(name):
    kind = KINDS[name]
    beds = [make(name, seed) for seed in range(4)]
    for bed in beds:
        assert np.all(np.diff(bed.profile_x) > 0)
        assert bed.profile_x[0] == 0.0 and bed.profile_x[-1] == kind.param("length").default
        assert bed.profile_depth.min() >= ROOM[kind.scale].min_depth_m
        assert bed.profile_depth.min() >= kind.shallowest(kind.resolve({})) - 1e-3
        assert np.array_equal(bed.profile_depth, np.round(bed.profile_depth, 3))
    again = make(name, 2)
    assert np.array_equal(again.profile_x, beds[2].profile_x)
    assert np.array_equal(again.profile_depth, beds[2].profile_depth)
    assert not np.array_equal(beds[0].profile_depth, beds[1].profile_depth)   # the seed changes the bed


def _drawn_params(data, kind) -> dict:
    """Random valid-looking values for a few of a kind's parameters (lengths within the scale's
    corpus range); the kind either accepts them or refuses them with TerrainKindError."""
    lo, hi = (500.0, 2000.0) if kind.scale == "vehicle" else (30.0, 60.0)
    params = {"length": data.draw(st.floats(lo, hi))}
    for p in kind.params:
        if p.name in ("length", "spacing") or not data.draw(st.booleans()):
            continue
        if p.type == "bool":
            params[p.name] = data.draw(st.booleans())
        elif p.type == "int":
            params[p.name] = data.draw(st.integers(int(p.low or 0), min(int(p.high or 10), 10)))
        elif p.type == "range":
            a, b = sorted(data.draw(st.floats(0.5, 2.0)) * v for v in p.default)
            params[p.name] = (a, b) if p.high is None else (min(a, p.high * 0.99), min(b, p.high * 0.99))
        else:
            params[p.name] = p.default * data.draw(st.floats(0.5, 1.5))
    return params


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), name=st.sampled_from(sorted(KINDS)), seed=st.integers(0, 2**32))
def test_the_room_guarantee_holds_for_any_accepted_parameters(data, name, seed):
    kind = KINDS[name]
    params = _drawn_params(data, kind)
    try:
        bed = make(name, seed, **params)
    except TerrainKindError as error:      # refused: must say why, in a sentence naming the kind
        assert all(line.startswith(name) for line in error.problems)
        return
    assert bed.profile_depth.min() >= ROOM[kind.scale].min_depth_m
    assert np.all(np.diff(bed.profile_x) > 0)


@pytest.mark.parametrize("kind, params, message", [
    ("nope", {}, "unknown terrain kind 'nope'"),
    ("canyon", {"bogus": 1.0}, "canyon: unknown parameter 'bogus'"),
    ("canyon", {"incision": (40.0, 20.0)}, "canyon: incision must be MIN,MAX with MIN <= MAX"),
    ("canyon", {"n_canyons": 1.5}, "canyon: n_canyons must be an integer"),
    ("fractal", {"hurst": 1.0}, "fractal: hurst must be less than 1"),
    ("fractal", {"length": float("nan")}, "fractal: length must be finite"),
    ("seamount", {"base_depth": 60.0}, "seamount: the bed could rise to -12 m depth"),
    ("tank_walls", {"floor_depth": 6.0}, "tank_walls: the bed could rise to 2.5 m depth"),
    ("stairs", {"ascending": "yes"}, "stairs: ascending must be true or false"),
    ("smooth", {"length": 1e5, "spacing": 0.05}, "more than 1000000"),
])
def test_bad_parameters_are_refused_by_name(kind, params, message):
    with pytest.raises(TerrainKindError) as caught:
        make(kind, 0, **params)
    assert message in str(caught.value)


def test_a_bad_seed_is_refused():
    for seed in (-1, 1.5, True, "3"):
        with pytest.raises(TerrainKindError, match="the seed must be an integer >= 0"):
            make("smooth", seed)


@pytest.mark.parametrize("scenario", ["sim-steep-cooperative", "sim-smooth-cooperative"])
def test_the_papers_kinds_equal_a_scenarios_terrain_to_the_millimetre(scenario):
    s = load(scenario)
    bed = make(str(s.terrain.generator), s.terrain.seed, **dict(s.terrain.params))
    theirs = make_terrain(s, np.random.SeedSequence(0))
    assert np.allclose(bed.profile_x, theirs.profile_x, atol=5e-4)
    assert np.allclose(bed.profile_depth, theirs.profile_depth, atol=5e-4)


def test_the_tank_kind_folds_the_plates_into_the_profile():
    from aop.plants.terrain import tank

    layout = tank(np.random.default_rng(3))
    bed = make("tank", 3)
    x = np.linspace(0.5, 29.5, 400)
    # The CSV profile follows the top of the plates and the wall, to the sampling's resolution.
    close = np.abs(bed.bed_depth(x) - layout.top_depth(x)) < 0.1
    assert close.mean() > 0.97
    assert bed.bed_depth(26.55) == pytest.approx(6.8, abs=0.11)    # the wall's top


def test_parse_value_reads_each_type():
    kind = KINDS["escarpment"]
    assert terrain_kinds.parse_value(kind.param("n_cliffs"), "3") == 3
    assert terrain_kinds.parse_value(kind.param("height"), "10,20") == (10.0, 20.0)
    assert terrain_kinds.parse_value(kind.param("rising"), "false") is False
    with pytest.raises(TerrainKindError, match="height must be MIN,MAX"):
        terrain_kinds.parse_value(kind.param("height"), "10")
