"""Terrain kinds: a registry of named bed-profile generators with documented, validated parameters.

    from aop.plants import terrain_kinds
    bed = terrain_kinds.make("canyon", seed=3, length=1500.0, n_canyons=2)
    terrain_kinds.names()                   # ['canyon', 'escarpment', ...]
    terrain_kinds.KINDS["canyon"].params    # each Param: name, default, bounds, unit, doc

Each kind (`Kind`) has a scale — "vehicle" (the simulated AUV, courses of hundreds of metres to
kilometres) or "tank" (the section-7 test bed, 30–60 m) —, its parameters with defaults and bounds,
a source, and a shape function in `plants.terrain_shapes`. `make` validates every parameter, and
refuses any set of parameters that could put the bed shallower than the scale's `ROOM` depth, so a
vehicle flying at its reference altitude z0 over the shallowest point of any profile stays at least
`margin` below the surface (the tank's north side): `depth >= z0 + margin` at every vertex, by
construction (each kind bounds its shallowest point from its parameters) and checked again on the
finished profile. Profiles are rounded to the millimetre, so their CSV files are short and exact.

Errors: `TerrainKindError` (a ValueError) with one line per problem in `problems`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from . import terrain_shapes as shapes
from .terrain import Terrain


@dataclass(frozen=True)
class Room:
    """The depth a scale's profiles leave: reference altitude `z0_m` plus `margin_m`."""

    z0_m: float
    margin_m: float

    @property
    def min_depth_m(self) -> float:
        return self.z0_m + self.margin_m


ROOM = {"vehicle": Room(10.0, 5.0), "tank": Room(3.0, 1.5)}
"""The reference altitudes of the bundled scenarios (vehicle z0 = 10 m, carriage z0 = 3 m) and the
water kept above a vehicle at z0 over the shallowest point of a profile of that scale."""

MAX_VERTICES = 1_000_000
"""The most vertices a generated profile may have (length / spacing), so memory stays bounded."""

DECIMALS = 3
"""Profiles are rounded to 10^-DECIMALS m (the millimetre)."""


class TerrainKindError(ValueError):
    """Unknown kind or bad parameters: `problems` holds one sentence per problem."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(dict.fromkeys(problems))
        super().__init__("; ".join(self.problems))


@dataclass(frozen=True)
class Param:
    """One parameter of a kind. `type` is "float", "int", "bool" or "range" (a pair min, max, each
    within the bounds); `low`/`high` bound the value (or each end of a range), open when flagged."""

    name: str
    default: Any
    doc: str
    unit: str = ""
    type: str = "float"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def bounds_text(self) -> str:
        """The bounds as an interval, e.g. `(0, 90)` or `[1, 20]`; empty when unbounded."""
        if self.type == "bool":
            return "true/false"
        if self.low is None and self.high is None:
            return ""
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"{'(' if self.low_open or self.low is None else '['}{lo}, {hi}{')' if self.high_open or self.high is None else ']'}"

    def default_text(self) -> str:
        return format_value(self.default)

    def check(self, kind: str, value: Any) -> tuple[Any, list[str]]:
        """`value` in this parameter's type, and the problems with it (empty when good)."""
        where = f"{kind}: {self.name}"
        if self.type == "bool":
            if isinstance(value, bool):
                return value, []
            return value, [f"{where} must be true or false, got {value!r}"]
        if self.type == "range":
            if not isinstance(value, (tuple, list)) or len(value) != 2:
                return value, [f"{where} must be a pair MIN,MAX, got {value!r}"]
            out, problems = [], []
            for which, item in zip(("min", "max"), value):
                number, trouble = self._number(f"{where} {which}", item, integer=False)
                out.append(number)
                problems += trouble
            if not problems and out[0] > out[1]:
                problems.append(f"{where} must be MIN,MAX with MIN <= MAX, got {out[0]:g},{out[1]:g}")
            return tuple(out), problems
        return self._number(where, value, integer=self.type == "int")

    def _number(self, where: str, value: Any, *, integer: bool) -> tuple[Any, list[str]]:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral if integer else numbers.Real):
            return value, [f"{where} must be {'an integer' if integer else 'a number'}, got {value!r}"]
        value = int(value) if integer else float(value)
        if not math.isfinite(value):
            return value, [f"{where} must be finite, got {value!r}"]
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return value, [f"{where} must be {'greater than' if self.low_open else 'at least'} {self.low:g}, got {value:g}"]
        if self.high is not None and (value >= self.high if self.high_open else value > self.high):
            return value, [f"{where} must be {'less than' if self.high_open else 'at most'} {self.high:g}, got {value:g}"]
        return value, []


@dataclass(frozen=True)
class Kind:
    """A terrain kind: `shape(rng, **params)` draws (x, depth); `shallowest(params)` is the least
    depth those parameters allow (an analytic bound, `shallowest_text` says which); `checks(params)`
    returns cross-parameter problems; `source` cites where the shape comes from."""

    name: str
    scale: str
    summary: str
    source: str
    params: tuple[Param, ...]
    shape: Callable[..., tuple[np.ndarray, np.ndarray]]
    shallowest: Callable[[Mapping[str, Any]], float]
    shallowest_text: str
    checks: Callable[[Mapping[str, Any]], list[str]] = field(default=lambda p: [])

    def param(self, name: str) -> Param:
        for param in self.params:
            if param.name == name:
                return param
        raise TerrainKindError([f"{self.name}: unknown parameter {name!r}; its parameters are: "
                                + ", ".join(p.name for p in self.params)])

    def resolve(self, given: Mapping[str, Any]) -> dict[str, Any]:
        """The full parameter set: defaults updated with `given`, every value checked, the bed's
        room for z0 checked. Raises TerrainKindError listing every problem."""
        problems: list[str] = []
        values = {p.name: p.default for p in self.params}
        for name, value in given.items():
            try:
                param = self.param(name)
            except TerrainKindError as error:
                problems += error.problems
                continue
            values[name], trouble = param.check(self.name, value)
            problems += trouble
        if problems:
            raise TerrainKindError(problems)
        problems += self.checks(values)
        if "spacing" in values and values["spacing"] > values["length"]:
            problems.append(f"{self.name}: spacing must not exceed length, got {values['spacing']:g} "
                            f"and {values['length']:g}")
        if "spacing" in values and values["length"] / values["spacing"] > MAX_VERTICES:
            problems.append(f"{self.name}: length / spacing = {values['length'] / values['spacing']:.0f} "
                            f"vertices, more than {MAX_VERTICES}")
        room = ROOM[self.scale]
        least = self.shallowest(values)
        if not problems and least < room.min_depth_m:
            problems.append(f"{self.name}: the bed could rise to {least:g} m depth ({self.shallowest_text}), "
                            f"shallower than the {room.min_depth_m:g} m that leaves room for z0 = "
                            f"{room.z0_m:g} m plus {room.margin_m:g} m")
        if problems:
            raise TerrainKindError(problems)
        return values


def names(scale: str | None = None) -> list[str]:
    """The kinds' names, sorted; only those of `scale` ("vehicle" or "tank") when given."""
    return sorted(k for k, kind in KINDS.items() if scale is None or kind.scale == scale)


def get(name: str) -> Kind:
    """The kind called `name`, or TerrainKindError listing the kinds."""
    if name not in KINDS:
        raise TerrainKindError([f"unknown terrain kind {name!r}; the kinds are: {', '.join(names())}"])
    return KINDS[name]


def make(kind: str, seed: int, **params: Any) -> Terrain:
    """The profile of `kind` drawn with `numpy.random.default_rng(seed)` and `params` (the rest at
    their defaults), rounded to the millimetre, as a Terrain (ceiling at depth 0: the sea surface,
    or the tank's solid north side for tank kinds). The same (kind, seed, params) always give the
    same profile. Raises TerrainKindError for an unknown kind, a bad seed or bad parameters."""
    spec = get(kind)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise TerrainKindError([f"{kind}: the seed must be an integer >= 0, got {seed!r}"])
    values = spec.resolve(params)
    x, depth = spec.shape(np.random.default_rng(int(seed)), **values)
    x, depth = _rounded(np.asarray(x, float), np.asarray(depth, float))
    least = float(depth.min())
    if least < ROOM[spec.scale].min_depth_m:   # the kind's bound is wrong: a defect, not bad input
        raise AssertionError(f"{kind} seed {seed}: depth {least:g} m breaks its bound "
                             f"{spec.shallowest(values):g} m ({spec.shallowest_text})")
    return Terrain(x, depth, ceiling=0.0, name=kind, ceiling_solid=spec.scale == "tank")


def parse_value(param: Param, text: str) -> Any:
    """A parameter's value from command-line text: `true`/`false`, an integer, a number, or
    `MIN,MAX` for a range. Raises TerrainKindError naming the parameter."""
    text = text.strip()
    try:
        if param.type == "bool":
            if text.lower() in ("true", "false"):
                return text.lower() == "true"
            raise ValueError
        if param.type == "range":
            parts = text.split(",")
            if len(parts) != 2:
                raise ValueError
            return (float(parts[0]), float(parts[1]))
        return int(text, 10) if param.type == "int" else float(text)
    except ValueError:
        wanted = {"bool": "true or false", "range": "MIN,MAX (two numbers)", "int": "an integer"}
        raise TerrainKindError([f"{param.name} must be {wanted.get(param.type, 'a number')}, got {text!r}"]) from None


def format_value(value: Any) -> str:
    """A parameter value as the command line takes it (`10`, `2.5`, `true`, `6,20`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return ",".join(format_value(v) for v in value)
    return f"{value:g}"


def _rounded(x: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both arrays rounded to DECIMALS; a vertex whose x rounds onto its predecessor's is dropped."""
    x, depth = np.round(x, DECIMALS) + 0.0, np.round(depth, DECIMALS) + 0.0   # + 0.0: no -0.0
    keep = np.concatenate(([True], np.diff(x) > 0))
    return x[keep], depth[keep]


# ------------------------------------------------------------------------------------- parameters

def _length(default: float, low: float, high: float) -> Param:
    return Param("length", default, "course length along x", "m", low=low, high=high)


def _spacing(default: float, low: float) -> Param:
    return Param("spacing", default, "distance between profile vertices (corners are added)", "m",
                 low=low, high=50.0)


def _count(name: str, default: int, high: int, doc: str) -> Param:
    return Param(name, default, doc, type="int", low=1, high=high)


def _range(name: str, default: tuple[float, float], doc: str, unit: str = "m", low: float = 0.0,
           high: float | None = None, low_open: bool = True, high_open: bool = False) -> Param:
    return Param(name, default, doc, unit, type="range", low=low, high=high, low_open=low_open,
                 high_open=high_open)


def _depth(name: str, default: float, doc: str) -> Param:
    return Param(name, default, doc, "m", low=0.0, high=10_000.0)


def _slopes(name: str, default: tuple[float, float], doc: str, low: float = 0.0, high: float = 90.0) -> Param:
    return _range(name, default, doc, "deg", low=low, high=high, high_open=True)


def _relief(default: float, doc: str = "peak-to-peak relief of the gently rolling bed beneath the "
                                       "features (0: flat)") -> Param:
    return Param("base_relief", default, doc, "m", low=0.0, high=1000.0)


def _run_in(default: float, doc: str = "featureless stretch at the start, so a run starts on "
                                      "level ground with its sonar range clear") -> Param:
    return Param("run_in", default, doc, "m", low=0.0)


def _fits(kind: str, needed: float, values: Mapping[str, Any], what: str) -> list[str]:
    available = values["length"] - values.get("run_in", 0.0)
    if needed > available:
        return [f"{kind}: {what} take {needed:g} m, more than the {available:g} m of course after run_in"]
    return []


VEHICLE_LENGTH = (50.0, 100_000.0)
TANK_LENGTH = (5.0, 1000.0)
B6 = "IHO-IOC B-6, Standardization of Undersea Feature Names (2013), definitions"

KINDS: dict[str, Kind] = {}


def _register(kind: Kind) -> None:
    KINDS[kind.name] = kind


_register(Kind(
    "smooth", "vehicle", "the paper's gentle bed: a sum of random sinusoids (Figs. 5 and 8, smooth case)",
    "de Barros, Maeda & Miyajima (1995), sections 4.3 and 7 (simulated smooth terrain); plants.terrain.smooth",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("mean_depth", 60.0, "mean depth of the bed"),
     Param("relief", 24.0, "peak-to-peak relief (unless the slope bound is reached first)", "m", low=0.0),
     Param("max_slope_deg", 8.0, "steepest segment", "deg", low=0.0, high=90.0, low_open=True, high_open=True),
     _spacing(2.5, 0.01), _count("n_modes", 6, 100, "number of sinusoids"),
     _range("wavelengths", (80.0, 600.0), "wavelengths drawn log-uniformly in this range")),
    shapes.smooth, lambda p: p["mean_depth"] - p["relief"], "mean_depth - relief"))

_register(Kind(
    "steep", "vehicle", "the paper's abrupt bed: cliffs and steps on a rolling base (Figs. 5 and 8, steep case)",
    "de Barros, Maeda & Miyajima (1995), sections 4.3 and 7 (simulated steep terrain); plants.terrain.steep",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("mean_depth", 60.0, "mean depth of the base"),
     _spacing(5.0, 0.01), Param("n_steps", 10, "number of cliffs", type="int", low=0, high=26),
     _range("step_height", (6.0, 20.0), "height of each cliff"),
     _slopes("cliff_slope_deg", (60.0, 85.0), "slope of each cliff", low=0.0),
     Param("max_offset", 25.0, "the cliffs keep the base within this band of mean_depth", "m", low=0.0),
     _relief(8.0, "peak-to-peak relief of the rolling base")),
    shapes.steep, lambda p: p["mean_depth"] - p["max_offset"] - p["base_relief"],
    "mean_depth - max_offset - base_relief",
    checks=lambda p: ([] if p["step_height"][1] <= p["max_offset"] else
                      [f"steep: step_height max {p['step_height'][1]:g} must not exceed max_offset "
                       f"{p['max_offset']:g} (else a cliff could leave the band)"])))

_register(Kind(
    "ridge_field", "vehicle", "a field of ridges of random height and width (raised-cosine cross-sections)",
    f"{B6} ('ridge': an elongated narrow elevation with steep sides); sea-floor relief as a field of "
    "hills and ridges, Goff & Jordan (1988), JGR 93(B11). The raised-cosine cross-section is ours",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("base_depth", 75.0, "depth between the ridges"),
     _count("n_ridges", 6, 200, "number of ridges"),
     _range("height", (10.0, 35.0), "height of each ridge above the bed"),
     _range("width", (80.0, 200.0), "base width of each ridge (steepest flank: pi x height / 2 width)"),
     _relief(6.0), _run_in(100.0), _spacing(2.5, 0.01)),
    shapes.ridge_field, lambda p: p["base_depth"] - p["height"][1] - p["base_relief"],
    "base_depth - height max - base_relief",
    checks=lambda p: _fits("ridge_field", p["width"][1], p, "the widest ridge")))

_register(Kind(
    "canyon", "vehicle", "a shelf cut by steep-walled, flat-floored canyons, crossed at right angles",
    f"{B6} ('canyon': a relatively narrow, deep depression with steep sides); Shepard (1981), "
    "Submarine canyons: multiple causes and long-time persistence, AAPG Bulletin 65",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("shelf_depth", 40.0, "depth of the shelf the canyons cut"),
     _count("n_canyons", 1, 50, "number of canyons"),
     _range("incision", (30.0, 60.0), "depth of each canyon below the shelf"),
     _slopes("wall_slope_deg", (25.0, 45.0), "slope of the canyon walls", low=0.0),
     _range("floor_width", (10.0, 80.0), "width of each canyon's flat floor"),
     _relief(4.0), _run_in(100.0), _spacing(2.5, 0.01)),
    shapes.canyon, lambda p: p["shelf_depth"] - p["base_relief"], "shelf_depth - base_relief",
    checks=lambda p: _fits("canyon", p["floor_width"][1] + 2 * p["incision"][1]
                           / math.tan(math.radians(p["wall_slope_deg"][0])), p, "a canyon at its widest")))

_register(Kind(
    "shelf_break", "vehicle", "a gently inclined shelf steepening at the shelf break into the slope",
    f"{B6} ('shelf-edge': the line along which the gradient of the shelf increases markedly); "
    "a shelf gradient of about 0.1 deg and a slope of about 4 deg on average (Kennett 1982, Marine Geology)",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("shelf_depth", 25.0, "depth at the shelf's landward end"),
     Param("shelf_slope_deg", 0.3, "gradient of the shelf", "deg", low=0.0, high=10.0),
     _slopes("slope_deg", (3.0, 10.0), "gradient of the slope beyond the break", low=0.0, high=45.0),
     _range("break_at", (0.3, 0.6), "position of the break, as a fraction of the length", "", high=1.0,
            high_open=True),
     Param("rounding", 80.0, "length over which the gradient turns from the shelf's to the slope's", "m", low=0.0),
     Param("ascending", False, "run the other way: from the slope up onto the shelf", type="bool"),
     _relief(2.0), _spacing(2.5, 0.01)),
    shapes.shelf_break, lambda p: p["shelf_depth"] - p["base_relief"], "shelf_depth - base_relief"))

_register(Kind(
    "seamount", "vehicle", "one rise with a flat or rounded summit and raised-cosine flanks",
    f"{B6} ('seamount', 'knoll': at this scale the rise is a knoll); flank slopes: Pacific seamounts "
    "have a height-to-basal-radius ratio near 0.2, flanks near 12 deg (Smith & Jordan 1988, JGR 93(B4))",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("base_depth", 90.0, "depth of the surrounding bed"),
     _range("height", (40.0, 70.0), "height of the summit above the bed"),
     _slopes("flank_slope_deg", (8.0, 25.0), "steepest flank slope (steeper if the mount must fit the course)"),
     _range("summit_fraction", (0.0, 0.3), "flat summit width as a fraction of one flank's run", "",
            low_open=False, high=1.0),
     _range("position", (0.4, 0.7), "summit position as a fraction of the length", "", high=1.0, high_open=True),
     _relief(2.0), _run_in(100.0), _spacing(2.5, 0.01)),
    shapes.seamount, lambda p: p["base_depth"] - p["height"][1] - p["base_relief"],
    "base_depth - height max - base_relief"))

_register(Kind(
    "escarpment", "vehicle", "level floor broken by steep straight scarps (cliffs), rising or falling",
    f"{B6} ('escarpment': an elongated, characteristically linear, steep slope separating horizontal "
    "or gently sloping sectors of the sea floor)",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("base_depth", 70.0, "depth before the first scarp"),
     _count("n_cliffs", 1, 20, "number of scarps"),
     _range("height", (15.0, 40.0), "height of each scarp"),
     _slopes("cliff_slope_deg", (60.0, 88.0), "slope of each scarp face", low=0.0),
     Param("rising", True, "the bed rises at each scarp (the course meets the cliff face on)", type="bool"),
     _relief(2.0), _run_in(100.0), _spacing(2.5, 0.01)),
    shapes.escarpment,
    lambda p: p["base_depth"] - p["base_relief"] - (p["n_cliffs"] * p["height"][1] if p["rising"] else 0.0),
    "base_depth - base_relief - n_cliffs x height max when rising",
    checks=lambda p: _fits("escarpment", 2 * p["n_cliffs"] * p["height"][1] / math.tan(math.radians(
        p["cliff_slope_deg"][0])), p, "the scarps")))

_register(Kind(
    "fractal", "vehicle", "a fractional-Brownian profile of Hurst exponent H by spectral synthesis",
    "Voss (1985), Random fractal forgeries, in Fundamental Algorithms for Computer Graphics (spectral "
    "synthesis: power spectrum proportional to f^-(2H+1)); sea-floor roughness as a power-law "
    "stochastic process: Goff & Jordan (1988), JGR 93(B11)",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("mid_depth", 60.0, "middle of the depth range"),
     Param("relief", 40.0, "peak-to-peak relief", "m", low=0.0, high=1000.0),
     Param("hurst", 0.7, "Hurst exponent H (fractal dimension 2 - H): small H is rough, large smooth",
           low=0.0, high=1.0, low_open=True, high_open=True),
     Param("min_wavelength", 10.0, "shortest wavelength synthesised", "m", low=0.0, low_open=True),
     _spacing(2.5, 0.01)),
    shapes.fractal, lambda p: p["mid_depth"] - p["relief"] / 2, "mid_depth - relief / 2",
    checks=lambda p: ([] if p["min_wavelength"] >= 2 * p["spacing"] else
                      [f"fractal: min_wavelength must be at least 2 x spacing (the Nyquist limit), got "
                       f"{p['min_wavelength']:g} and spacing {p['spacing']:g}"])))

_register(Kind(
    "stairs", "vehicle", "terraces: level treads between steep risers, climbing or descending",
    f"{B6} ('terrace': a relatively flat surface bounded by a steeper ascending and a steeper "
    "descending slope); a staircase is also the classic test input of a terrain follower",
    (_length(1000.0, *VEHICLE_LENGTH), _depth("start_depth", 80.0, "depth of the first tread"),
     _count("n_steps", 5, 50, "number of risers"),
     _range("riser_height", (5.0, 12.0), "height of each riser"),
     _slopes("riser_slope_deg", (45.0, 80.0), "slope of each riser", low=5.0),
     Param("ascending", True, "climb (each riser faces the course); false: descend", type="bool"),
     _relief(1.0), _run_in(100.0), _spacing(2.5, 0.01)),
    shapes.stairs,
    lambda p: p["start_depth"] - p["base_relief"] - (p["n_steps"] * p["riser_height"][1] if p["ascending"] else 0.0),
    "start_depth - base_relief - n_steps x riser_height max when ascending",
    checks=lambda p: _fits("stairs", 2 * p["n_steps"] * p["riser_height"][1] / math.tan(math.radians(
        p["riser_slope_deg"][0])), p, "the risers (with treads as long)")))

_register(Kind(
    "tank", "tank", "the section-7 tank layout with its plates and wall folded into the profile",
    "de Barros, Maeda & Miyajima (1995), section 7 and Fig. 12 (the tank scenario); plants.terrain.tank",
    (_length(30.0, *TANK_LENGTH), _depth("floor_depth", 10.0, "depth of the tank floor"),
     _depth("valley_depth", 12.0, "depth of the valley's bottom"),
     _depth("hill_top_depth", 6.2, "depth of the highest hill's top"),
     Param("plate_slope_deg", 66.0, "slope of the wood plate on the hill's west face", "deg", low=0.0,
           high=90.0, low_open=True, high_open=True),
     Param("roughness_amplitude", 0.08, "amplitude of the plate's sinusoidal roughness", "m", low=0.0, high=1.0),
     Param("roughness_wavelength", 0.4, "wavelength of that roughness", "m", low=0.05, high=10.0),
     _depth("wall_top_depth", 6.8, "depth of the wall's top"),
     Param("jitter", 0.1, "features move and change height by up to this much", "m", low=0.0, high=1.0),
     _spacing(0.02, 0.005)),
    shapes.tank,
    lambda p: min(p["hill_top_depth"] - p["jitter"] - 0.3, p["wall_top_depth"],
                  p["floor_depth"] - 1.5 - 2 * p["jitter"], p["valley_depth"]) - 0.05 - p["roughness_amplitude"],
    "the shallowest knot (hill top - jitter - 0.3 m, wall top, floor - 1.5 m - 2 jitter, valley) "
    "- plate thickness 0.05 m - roughness_amplitude",
    checks=lambda p: ([] if p["valley_depth"] > p["hill_top_depth"] and p["length"] >= 20.0 else
                      ["tank: the layout needs valley_depth > hill_top_depth and length >= 20 m"])))

_register(Kind(
    "tank_hills", "tank", "a tank course of valleys and hills whose faces are rough steep plates",
    "de Barros, Maeda & Miyajima (1995), section 7: hills and valleys of waterproof sheets, the steeper "
    "parts wood plates covered with sinusoidal profiles; the random layout is ours",
    (_length(45.0, *TANK_LENGTH), _depth("floor_depth", 10.0, "depth of the tank floor"),
     _count("n_hills", 3, 20, "number of hills"),
     _range("hill_height", (1.5, 4.0), "height of each hill above the floor"),
     _range("valley_depth", (0.5, 2.0), "depth of the valley before each hill, below the floor", low=0.0,
            low_open=False),
     _slopes("face_slope_deg", (40.0, 70.0), "slope of each hill's face (steeper if it must fit)", low=0.0),
     Param("roughness_amplitude", 0.05, "peak-to-peak height of the faces' sinusoidal roughness", "m",
           low=0.0, high=1.0),
     Param("roughness_wavelength", 0.4, "wavelength of that roughness", "m", low=0.05, high=10.0),
     _run_in(4.0, "level floor at the start (the carriage starts there)"), _spacing(0.05, 0.005)),
    shapes.tank_hills, lambda p: p["floor_depth"] - p["hill_height"][1] - p["roughness_amplitude"],
    "floor_depth - hill_height max - roughness_amplitude",
    checks=lambda p: _fits("tank_hills", p["n_hills"] * 2.0, p, "the hills (2 m each at least)")))

_register(Kind(
    "tank_walls", "tank", "a level tank floor with thin vertical walls (plates) standing on it",
    "de Barros, Maeda & Miyajima (1995), section 7: the vertical wall (a plate) on the tank's floor; "
    "the random layout is ours",
    (_length(40.0, *TANK_LENGTH), _depth("floor_depth", 10.0, "depth of the tank floor"),
     _count("n_walls", 3, 50, "number of walls"),
     _range("wall_height", (1.5, 3.5), "height of each wall above the floor"),
     Param("wall_thickness", 0.1, "width of each wall's flat top", "m", low=0.0, low_open=True, high=2.0),
     Param("side_run", 0.01, "horizontal run of each wall's side (a polyline cannot be vertical)", "m",
           low=0.001, high=1.0),
     Param("min_gap", 3.0, "least distance between two walls", "m", low=0.0),
     _run_in(4.0, "level floor at the start (the carriage starts there)"), _spacing(0.05, 0.005)),
    shapes.tank_walls, lambda p: p["floor_depth"] - p["wall_height"][1], "floor_depth - wall_height max",
    checks=lambda p: _fits("tank_walls", p["n_walls"] * (p["min_gap"] + p["wall_thickness"] + 2 * p["side_run"])
                           + p["run_in"] / 2, p, "the walls with their gaps")))
