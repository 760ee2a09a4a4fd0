"""The mapper's occupancy grid (the paper's section 4.3): ideal radial sensor of eq. 20, scrolling
origin, and the window search of Fig. 6.

Layout. The grid is n × n square cells of side `cell` (m). `origin` (x0, z0) is the world position
of the outer corner of cell (0, 0); cell (row, col) covers x ∈ [x0 + col·cell, x0 + (col+1)·cell)
and z ∈ [z0 + row·cell, z0 + (row+1)·cell). Rows therefore run with depth (row 0 is the shallowest),
columns with x, and an array of the grid is an image with the surface at the top.

Cell states (eq. 20). The ideal radial sensor: a measurement of range m from sensor position p along
a beam of half-width σφ defines a sector (apex p, axis the beam, ±σφ). A cell belongs to the sector
when its centre does. Cells of the sector at |r − m| ≤ cell/2 (where the pdf of eq. 20 is non-zero)
become OCCUPIED, cells of the sector nearer than that become FREE, every other cell keeps its state;
cells never scanned are UNKNOWN. A beam without echo marks its sector FREE out to its maximum range.
In "ideal" mode the latest measurement wins; the beams of one `update_beams` call are simultaneous,
so there an OCCUPIED mark beats a FREE mark of another beam of the same call.

Sector templates. Before the update the sensor's sub-cell position is snapped to a lattice of
cell/2^20 and the beam angle to one of 2^-30 rad (an approximation: the apex moves by at most
cell/2^21 per axis, the beam turns by at most 2^-31 rad). A geometry met a second time gets a cached
template of its sector's cells sorted by radius, so a range m selects FREE cells as a prefix and
OCCUPIED ones as the next slice; a first sighting uses the row-run path (`_sector_marks`).

"consistent" mode is the ideal sensor with one change: an echo's arc occupies only those of its cells
the map did not hold FREE before the ping — a cell another beam saw through did not return the echo
(the first return of a wide beam says that *some* cell of the arc is occupied); an arc held FREE
everywhere is occupied whole, as in eq. 20. FREE marks are eq. 20's.

"logodds" mode keeps a log-odds value per cell instead and adds Elfes-style increments (see
`LogOddsModel`), clamped, and reports states by thresholds.

"evidence" mode keeps log-odds too, but spreads a beam's occupied evidence over its arc by how
likely each arc cell is to have returned the echo (see `EvidenceModel`): the first return of a wide
beam says that *some* cell of the arc is occupied, not that all are (Elfes 1989; Thrun, Burgard and
Fox, Probabilistic Robotics, 2005, §9.2, on the inverse sensor model's arc; Konolige 1997). A cell
reads OCCUPIED only once its evidence exceeds what one echo can give: several pings agreeing.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Literal

import numpy as np

UNKNOWN = 0
FREE = 1
OCCUPIED = 2
STATE_NAMES = {UNKNOWN: "unknown", FREE: "free", OCCUPIED: "occupied"}
MODES = ("ideal", "consistent", "logodds", "evidence")  # the sensor models (module docstring)
_DISCRETE = ("ideal", "consistent")  # the modes that store cell states, not log-odds

# Sector templates: the sensor's sub-cell position is snapped to a lattice of cell / _SUBCELL and the
# beam angle to one of 1 / _ANGLE_LATTICE rad, so a template is keyed by integers. The snap moves the
# sensor by at most cell / 2^21 per axis and turns the beam by at most 2^-31 rad.
_SUBCELL = 1 << 20
_ANGLE_LATTICE = 1 << 30
TEMPLATE_CACHE_SIZE = 64  # templates kept per grid (least recently used evicted)
TEMPLATE_MAX_BOX = 1 << 18  # a sector whose bounding box has more cells is never cached


@dataclass(frozen=True, eq=False)
class _SectorTemplate:
    """A sector's cells relative to the sensor's cell, sorted by the distance of their centres.

    `radii` (K,) ascending, `rows`, `cols` (K,) cell offsets, `offsets` their flat offsets on this
    grid; `row_min[k]` … `col_max[k]` the bounding box of the first k + 1 cells (Python lists).
    """

    radius: float
    radii: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    offsets: np.ndarray
    row_min: list
    row_max: list
    col_min: list
    col_max: list


@dataclass(frozen=True)
class LogOddsModel:
    """Increments and clamps of the log-odds mode (values in natural-log odds).

    A hit adds `occupied_increment` (log(0.7/0.3) ≈ 0.85: a cell at the measured range is occupied
    with probability 0.7), a pass adds `free_increment` (log(0.4/0.6) ≈ −0.41); values stay within
    [`minimum`, `maximum`] so the map can change its mind after a few readings. A cell reads
    OCCUPIED at log-odds ≥ `occupied_threshold`, FREE at ≤ `free_threshold`, UNKNOWN between.
    """

    occupied_increment: float = math.log(0.7 / 0.3)
    free_increment: float = math.log(0.4 / 0.6)
    minimum: float = -2.0
    maximum: float = 3.5
    occupied_threshold: float = 0.4
    free_threshold: float = -0.4


@dataclass(frozen=True)
class EvidenceModel:
    """The evidence sensor model's increments, clamps and thresholds (natural-log odds).

    A pass through a cell adds `free_increment` (log(0.3/0.7) ≈ −0.85, Probabilistic Robotics'
    l_free). An echo at range m adds to each cell i of the arc |r − m| ≤ cell/2
    `occupied_increment` · w_i / max_j w_j with w_i = p_i · g_i: p_i the cell's current occupancy
    probability (a cell other pings found free is an unlikely source of the echo) and g_i the
    beam's sensitivity at the cell's angle δ_i off the axis. With `beam_sigma_fraction` None (the
    default) g_i = 1: the sounders of plants/sonar.py report the first return of a uniform fan, so
    the nearest surface anywhere in the beam makes the echo, on the axis or at an edge; a number s
    gives Elfes 1989's Gaussian pattern g_i = exp(−½ (δ_i / (s · σφ))²) for a sounder whose echo
    strength falls off the axis. The arc's most likely cell gets the full increment
    (log(0.7/0.3) ≈ 0.85), the rest their share. A cell reads OCCUPIED at log-odds ≥
    `occupied_threshold` — above one full increment, so one echo alone never confirms a cell —
    FREE at ≤ `free_threshold`, UNKNOWN between; values stay in [`minimum`, `maximum`] so the map
    can change its mind within a few pings.
    """

    occupied_increment: float = math.log(0.7 / 0.3)
    free_increment: float = math.log(0.3 / 0.7)
    minimum: float = -2.5
    maximum: float = 3.5
    occupied_threshold: float = 1.2
    free_threshold: float = -0.4
    beam_sigma_fraction: float | None = None


@dataclass(frozen=True)
class WindowSearchResult:
    """What the window search (Fig. 6) found.

    `found`: any OCCUPIED cell in the window. `x`, `z`: the highest obstacle's cell centre (NaN when
    none). `row`, `col`: its cell (−1 when none). `free_over`: the cells directly above it in its
    column, over the checked height, are all FREE (False when none was found).
    `free_above_m`: the height of those FREE cells directly above it, counted up to that height. `n_unknown`, `n_free`, `n_occupied`: the
    window's cell counts (cells outside the grid count as unknown).
    """

    found: bool
    x: float
    z: float
    row: int
    col: int
    free_over: bool
    free_above_m: float
    n_unknown: int
    n_free: int
    n_occupied: int


class OccupancyGrid:
    """An n × n occupancy grid with a scrolling origin (see the module docstring for the layout)."""

    def __init__(self, n: int = 500, cell: float = 0.1, origin: tuple[float, float] = (0.0, 0.0),
                 mode: Literal["ideal", "consistent", "logodds", "evidence"] = "ideal",
                 log_odds: LogOddsModel | EvidenceModel | None = None) -> None:
        if n < 1 or not cell > 0:
            raise ValueError("the grid needs n >= 1 cells a side and a positive cell size")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(map(repr, MODES))}, got {mode!r}")
        self.n = int(n)
        self.cell = float(cell)
        self.mode = mode
        if log_odds is None:
            log_odds = EvidenceModel() if mode == "evidence" else LogOddsModel()
        self.log_odds = log_odds
        self._x0, self._z0 = float(origin[0]), float(origin[1])
        self._discrete = mode in _DISCRETE
        if self._discrete:
            self._data = np.zeros((self.n, self.n), dtype=np.int8)
        else:
            self._data = np.zeros((self.n, self.n), dtype=np.float32)
        # Row a is True from column a on (a = 0..n): two gathered rows XOR-ed give any column run.
        self._at_or_after = np.arange(self.n)[None, :] >= np.arange(self.n + 1)[:, None]
        self._row_centres = self._z0 + (np.arange(self.n) + 0.5) * self.cell
        self._flat = self._data.reshape(-1)  # a view, for flat-index writes
        self._templates: OrderedDict = OrderedDict()  # geometry key -> _SectorTemplate (LRU)
        self._seen: OrderedDict = OrderedDict()  # keys met once (a second sighting builds a template)

    # -------------------------------------------------------------------------------- layout

    @property
    def origin(self) -> tuple[float, float]:
        """World (x0, z0) of the outer corner of cell (0, 0)."""
        return self._x0, self._z0

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, z_min, z_max) of the area the grid covers (m)."""
        size = self.n * self.cell
        return self._x0, self._x0 + size, self._z0, self._z0 + size

    def cell_of(self, x: np.ndarray | float, z: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) of the cell holding each world point; may lie outside [0, n)."""
        col = np.floor((np.asarray(x, dtype=float) - self._x0) / self.cell).astype(np.intp)
        row = np.floor((np.asarray(z, dtype=float) - self._z0) / self.cell).astype(np.intp)
        return row, col

    def center_of(self, row: np.ndarray | int, col: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """World (x, z) of the centre of cell (row, col)."""
        x = self._x0 + (np.asarray(col, dtype=float) + 0.5) * self.cell
        z = self._z0 + (np.asarray(row, dtype=float) + 0.5) * self.cell
        return x, z

    def contains(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """True where the world point lies on the grid."""
        row, col = self.cell_of(x, z)
        return (row >= 0) & (row < self.n) & (col >= 0) & (col < self.n)

    # ---------------------------------------------------------------------------------- states

    def states(self) -> np.ndarray:
        """The (n, n) int8 array of cell states (UNKNOWN, FREE, OCCUPIED), rows = z, cols = x.

        In ideal mode a read-only view of the grid; in log-odds mode the thresholded values.
        """
        if self._discrete:
            view = self._data.view()
            view.flags.writeable = False
            return view
        return self._threshold(self._data)

    def log_odds_values(self) -> np.ndarray:
        """A copy of the log-odds array (log-odds mode only)."""
        if self._discrete:
            raise ValueError("log_odds_values() needs mode='logodds' or 'evidence'")
        return self._data.copy()

    def state_at(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """The state of the cell holding each world point; UNKNOWN off the grid."""
        row, col = self.cell_of(x, z)
        on = (row >= 0) & (row < self.n) & (col >= 0) & (col < self.n)
        values = self._data[np.where(on, row, 0), np.where(on, col, 0)]
        states = values if self._discrete else self._threshold(values)
        return np.where(on, states, UNKNOWN).astype(np.int8)

    def counts(self) -> dict[str, int]:
        """Number of cells in each state: {"unknown": …, "free": …, "occupied": …}."""
        tally = np.bincount(self.states().reshape(-1), minlength=3)
        return {STATE_NAMES[s]: int(tally[s]) for s in (UNKNOWN, FREE, OCCUPIED)}

    def as_image(self) -> np.ndarray:
        """An (n, n) float array in [0, 1] for plotting: the occupancy probability of each cell.

        Ideal mode: FREE 0, UNKNOWN 0.5, OCCUPIED 1; log-odds mode: 1 / (1 + exp(−L)). Row 0 is the
        shallowest row, so `imshow` shows the surface at the top and x to the right.
        """
        if self._discrete:
            return np.array([0.5, 0.0, 1.0])[self._data]
        return 1.0 / (1.0 + np.exp(-self._data.astype(float)))

    def set_state(self, x: np.ndarray | float, z: np.ndarray | float, state: int) -> None:
        """Force the cells holding the world points to `state` (points off the grid are ignored).

        For seeding a map with known terrain and for constructing test maps; in log-odds mode the
        cells get the clamp value of that state (0 for UNKNOWN).
        """
        if state not in STATE_NAMES:
            raise ValueError(f"state must be UNKNOWN, FREE or OCCUPIED, got {state!r}")
        row, col = self.cell_of(x, z)
        on = (row >= 0) & (row < self.n) & (col >= 0) & (col < self.n)
        if self._discrete:
            value = state
        else:
            value = {UNKNOWN: 0.0, FREE: self.log_odds.minimum, OCCUPIED: self.log_odds.maximum}[state]
        self._data[row[on], col[on]] = value

    def clear(self) -> None:
        """Forget everything: every cell UNKNOWN."""
        self._data[...] = 0

    def _threshold(self, values: np.ndarray) -> np.ndarray:
        model = self.log_odds
        return np.where(values >= model.occupied_threshold, OCCUPIED,
                        np.where(values <= model.free_threshold, FREE, UNKNOWN)).astype(np.int8)

    # --------------------------------------------------------------------------------- updates

    def update_beam(self, position: tuple[float, float], angle: float, half_width: float,
                    measured_range: float, echo: bool = True, max_range: float = 50.0) -> None:
        """Fold one measurement into the map (eq. 20).

        `position` (x, z) the sensor, `angle` the beam axis's world angle (rad, from the downward
        vertical toward +x: a + θ), `half_width` σφ (rad, < π/2), `measured_range` m (m). With
        `echo` False the sector is FREE out to `max_range` and `measured_range` is ignored.
        """
        marks = self._beam_marks(position[0], position[1], angle, half_width, measured_range, echo,
                                 max_range)
        if marks is not None:
            self._apply((marks,), ((float(position[0]), float(position[1]), float(angle), float(half_width)),))

    def update_beams(self, positions: np.ndarray, angles: np.ndarray, half_widths: np.ndarray,
                     ranges: np.ndarray, echo: np.ndarray, max_range: float | np.ndarray = 50.0) -> None:
        """Fold several simultaneous measurements into the map (see `update_beam` for each one).

        `positions` (B, 2) or (2,) for one sensor position shared by all beams; `angles`,
        `half_widths`, `ranges`, `echo` and `max_range` are (B,) or scalars. In ideal mode all FREE
        marks are written before all OCCUPIED marks, so an echo wins over another beam's pass.
        """
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        n_beams = angles.size
        positions = np.broadcast_to(np.asarray(positions, dtype=float).reshape(-1, 2), (n_beams, 2))
        columns = [np.broadcast_to(np.asarray(v, dtype=t), (n_beams,)).tolist()
                   for v, t in ((half_widths, float), (ranges, float), (echo, bool), (max_range, float))]
        beams = list(zip(positions.tolist(), angles.tolist(), *columns))  # B is a handful of beams
        marks = [self._beam_marks(x, z, a, w, m, e, r) for (x, z), a, w, m, e, r in beams]
        self._apply([m for m in marks if m is not None],
                    [(x, z, a, w) for m, ((x, z), a, w, *_) in zip(marks, beams) if m is not None])

    def _apply(self, marks, geometry=None) -> None:
        """Write beam marks into the map: every beam's FREE cells first, then the OCCUPIED ones.

        A mark is ("flat", free_index, occupied_index) (flat cell indices, from a template) or
        ("box", (row_slice, col_slice), free_mask, occupied_mask or None) (from the row-run path).
        `geometry` (evidence mode): each mark's beam as (x, z, angle, half_width).
        """
        if self.mode == "evidence":
            self._apply_evidence(marks, geometry)
            return
        if self.mode == "consistent":
            self._apply_consistent(marks)
            return
        if self.mode == "ideal":
            for mark in marks:
                if mark[0] == "flat":
                    self._flat[mark[1]] = FREE
                else:
                    np.copyto(self._data[mark[1]], FREE, where=mark[2])
            for mark in marks:
                if mark[0] == "flat":
                    self._flat[mark[2]] = OCCUPIED
                elif mark[3] is not None:
                    np.copyto(self._data[mark[1]], OCCUPIED, where=mark[3])
            return
        model = self.log_odds
        for free, arc in map(self._flat_marks, marks):
            self._add_log_odds(free, model.free_increment)
            self._add_log_odds(arc, model.occupied_increment)

    def _add_log_odds(self, index: np.ndarray, increment: float, share: np.ndarray | None = None) -> None:
        """Add `increment` (times each cell's `share`, when given) to the log-odds of the cells at
        flat `index`, clamped to the model's [minimum, maximum]: the one store of the log-odds and
        evidence modes. A whole increment is added in float32, a share in float64."""
        if not index.size:
            return
        model = self.log_odds
        if share is None:
            values = self._flat[index] + np.float32(increment)
        else:
            values = self._flat[index].astype(float) + increment * share
        self._flat[index] = np.clip(values, model.minimum, model.maximum).astype(np.float32)

    def _apply_consistent(self, marks) -> None:
        """The consistent ideal sensor: eq. 20's marks, except that an echo's arc occupies only the
        cells of it that the map did not hold FREE before this update (another beam saw through
        them: they did not return the echo); an arc held FREE everywhere is occupied whole, as
        in eq. 20 (the map was wrong there). The beams of one update are simultaneous, as in ideal
        mode: the FREE marks go first, then the occupied cells of every arc."""
        cells = [self._flat_marks(mark) for mark in marks]
        sources = []
        for _, arc in cells:
            seen_through = self._flat[arc] == FREE
            sources.append(arc if seen_through.all() else arc[~seen_through])
        for free, _ in cells:
            self._flat[free] = FREE
        for arc in sources:
            self._flat[arc] = OCCUPIED

    def _flat_marks(self, mark) -> tuple[np.ndarray, np.ndarray]:
        """A mark's (FREE, OCCUPIED) cells as flat indices, whichever path made it."""
        if mark[0] == "flat":
            return np.asarray(mark[1], dtype=np.intp), np.asarray(mark[2], dtype=np.intp)
        (rows, cols), free, occupied = mark[1], mark[2], mark[3]

        def flat(mask):
            r, c = np.nonzero(mask)
            return (r + rows.start) * self.n + (c + cols.start)
        return flat(free), (flat(occupied) if occupied is not None else np.zeros(0, np.intp))

    def _apply_evidence(self, marks, geometry) -> None:
        """The evidence model (`EvidenceModel`): every beam's passes first, then each echo's arc
        weighted by how likely each of its cells is to have returned it."""
        model = self.log_odds
        cells = [self._flat_marks(mark) for mark in marks]
        for free, _ in cells:
            self._add_log_odds(free, model.free_increment)
        for (_, arc), (px, pz, angle, half_width) in zip(cells, geometry):
            if not arc.size:
                continue
            arc = np.unique(arc)
            likelihood = 1.0 / (1.0 + np.exp(-self._flat[arc].astype(float)))  # p_i: occupancy now
            if model.beam_sigma_fraction is not None:         # g_i: the beam pattern
                rows, cols = np.divmod(arc, self.n)
                dx = self._x0 + (cols + 0.5) * self.cell - px
                dz = self._z0 + (rows + 0.5) * self.cell - pz
                off = np.angle(np.exp(1j * (np.arctan2(dx, dz) - angle)))  # off-axis angle, wrapped
                likelihood *= np.exp(-0.5 * (off / (model.beam_sigma_fraction * half_width)) ** 2)
            self._add_log_odds(arc, model.occupied_increment, likelihood / likelihood.max())

    def update_reading(self, position: tuple[float, float], reading, sonar) -> None:
        """Fold a `SonarReading` of a single vehicle at `position` from the `SonarArray` `sonar`."""
        half_widths = [math.radians(t.half_width_deg) for t in sonar.transducers]
        max_ranges = [float(t.max_range) for t in sonar.transducers]
        x, z = float(position[0]), float(position[1])
        beams = list(zip(np.asarray(reading.beam_angles, dtype=float).reshape(-1).tolist(), half_widths,
                         np.asarray(reading.ranges, dtype=float).reshape(-1).tolist(),
                         np.asarray(reading.echo, dtype=bool).reshape(-1).tolist(), max_ranges))
        marks = [self._beam_marks(x, z, a, w, m, e, r) for a, w, m, e, r in beams]
        self._apply([m for m in marks if m is not None],
                    [(x, z, a, w) for m, (a, w, *_) in zip(marks, beams) if m is not None])

    def sector_cells(self, position: tuple[float, float], angle: float, half_width: float,
                     measured_range: float, echo: bool = True, max_range: float = 50.0
                     ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """The cells one measurement would mark: ((free_rows, free_cols), (occupied_rows, occupied_cols)).

        Same geometry and same code path as `update_beam` (template or row runs), without touching
        the map (for tests and benchmarks).
        """
        marks = self._beam_marks(position[0], position[1], angle, half_width, measured_range, echo,
                                 max_range)
        empty = (np.zeros(0, np.intp), np.zeros(0, np.intp))
        if marks is None:
            return empty, empty
        if marks[0] == "flat":
            return tuple(tuple(np.divmod(np.asarray(index, dtype=np.intp), self.n)) for index in marks[1:])
        _, (rows, cols), free, occupied = marks
        free_cells = np.nonzero(free)
        free_cells = (free_cells[0] + rows.start, free_cells[1] + cols.start)
        if occupied is None:
            return free_cells, empty
        occ_cells = np.nonzero(occupied)
        return free_cells, (occ_cells[0] + rows.start, occ_cells[1] + cols.start)

    # ------------------------------------------------------------------------ sector templates

    def _beam_marks(self, px: float, pz: float, angle: float, half_width: float, measured: float,
                    echo: bool, max_range: float):
        """One beam's marks (see `_apply`), or None when its sector misses the grid.

        The sensor position is snapped to a lattice of cell/2^20 and the beam angle to one of
        2^-30 rad (see the module docstring); then a cached template of the sector, when there is one
        for this geometry, gives the cells as a prefix (FREE) and the next slice (OCCUPIED) of its
        cells sorted by radius. A geometry seen for the first time goes through the row-run path; a
        second sighting builds the template.
        """
        px, pz, angle, half_width = float(px), float(pz), float(angle), float(half_width)
        measured, echo, max_range = float(measured), bool(echo), float(max_range)
        if not 0.0 < half_width < math.pi / 2:
            raise ValueError("beam half-width must be in (0, pi/2) radians")
        if not (math.isfinite(px) and math.isfinite(pz) and math.isfinite(angle)):
            raise ValueError("sensor position and beam angle must be finite")
        half_cell = 0.5 * self.cell
        outer = measured + half_cell if echo else max_range
        if not outer > 0:
            return None
        inner = measured - half_cell if echo else math.inf
        # Snap: sensor cell (row, col), sub-cell position as integers on the 2^20 lattice.
        u = (px - self._x0) / self.cell
        v = (pz - self._z0) / self.cell
        col, row = math.floor(u), math.floor(v)
        qx, qz = round((u - col) * _SUBCELL), round((v - row) * _SUBCELL)
        qa = round(angle * _ANGLE_LATTICE)
        key = (qx, qz, qa, half_width)
        template = self._templates.get(key)
        if template is None or template.radius < outer:
            if key in self._seen or template is not None:
                template = self._build_template(key, outer)
            else:
                self._seen[key] = None
                if len(self._seen) > 4 * TEMPLATE_CACHE_SIZE:
                    self._seen.popitem(last=False)
        if template is None:
            p = (self._x0 + (col + qx / _SUBCELL) * self.cell, self._z0 + (row + qz / _SUBCELL) * self.cell)
            marks = self._sector_marks(p, qa / _ANGLE_LATTICE, half_width, measured, echo, max_range)
            return None if marks is None else ("box",) + marks
        self._templates.move_to_end(key)
        radii = template.radii
        n_all = int(radii.searchsorted(outer, "right"))  # r ≤ outer: in the sector's disc
        n_free = int(radii.searchsorted(inner, "left")) if echo else n_all  # r < m − cell/2: FREE
        if n_all == 0:
            return None
        n_free = min(n_free, n_all)
        last = n_all - 1
        n = self.n
        if (row + template.row_min[last] >= 0 and row + template.row_max[last] < n
                and col + template.col_min[last] >= 0 and col + template.col_max[last] < n):
            offsets = template.offsets[:n_all] + (row * n + col)  # fast path: all on the grid
            return "flat", offsets[:n_free], offsets[n_free:]
        rows = template.rows[:n_all] + row  # clipped path: keep the cells on the grid
        cols = template.cols[:n_all] + col
        on = (rows >= 0) & (rows < n) & (cols >= 0) & (cols < n)
        index = rows * n + cols
        if not on.any():
            return None
        return "flat", index[:n_free][on[:n_free]], index[n_free:][on[n_free:]]

    def _build_template(self, key, radius: float):
        """The cells of a sector (geometry `key`, radius ≥ `radius`) sorted by centre distance.

        Membership is eq. 20's per-cell definition: along·tan σφ ≥ |across| and r ≤ radius, with
        (dx, dz) from the snapped sensor position to the cell centre. Returns None (use the row-run
        path) when the sector's box would be too large to cache.
        """
        qx, qz, qa, half_width = key
        cell = self.cell
        radius = max(radius * 1.25, radius + 8 * cell)  # room for longer ranges of the same beam
        fx, fz, angle = qx / _SUBCELL, qz / _SUBCELL, qa / _ANGLE_LATTICE
        r0, r1, c0, c1 = self._sector_box_cells((fx * cell, fz * cell), angle, half_width, radius)
        if (r1 - r0) * (c1 - c0) > TEMPLATE_MAX_BOX:
            return None
        dz = ((np.arange(r0, r1) + 0.5 - fz) * cell)[:, None]
        dx = ((np.arange(c0, c1) + 0.5 - fx) * cell)[None, :]
        ux, uz = math.sin(angle), math.cos(angle)
        r = np.hypot(dx, dz)
        inside = (np.abs(dx * uz - dz * ux) <= (dx * ux + dz * uz) * math.tan(half_width)) & (r <= radius)
        rows, cols = np.nonzero(inside)
        r = r[rows, cols]
        order = np.argsort(r, kind="stable")
        rows = (rows[order] + r0).astype(np.intp)
        cols = (cols[order] + c0).astype(np.intp)
        if rows.size == 0:  # a sector with no cell centre: keep an empty template
            rows = cols = np.zeros(1, np.intp)
            radii = np.array([np.inf])
        else:
            radii = r[order]
        template = _SectorTemplate(
            radius=radius, radii=radii, rows=rows, cols=cols, offsets=rows * self.n + cols,
            row_min=np.minimum.accumulate(rows).tolist(), row_max=np.maximum.accumulate(rows).tolist(),
            col_min=np.minimum.accumulate(cols).tolist(), col_max=np.maximum.accumulate(cols).tolist())
        self._templates[key] = template
        self._templates.move_to_end(key)
        while len(self._templates) > TEMPLATE_CACHE_SIZE:
            self._templates.popitem(last=False)
        return template

    def _sector_marks(self, p, angle: float, half_width: float, measured: float, echo: bool,
                      max_range: float):
        """The sector's bounding box on the grid and its FREE / OCCUPIED masks over that box only.

        Returns ((row_slice, col_slice), free_mask, occupied_mask or None), or None when the sector
        misses the grid. Each row of the box meets the (convex) sector in one run of columns, and the
        inner disc in another, so the work is per row: the run ends of every row come from a few
        vector operations over the rows, and the masks are gathered from `_at_or_after` (row a of
        it is True from column a on), never from per-cell arithmetic.
        """
        if not 0.0 < half_width < math.pi / 2:
            raise ValueError("beam half-width must be in (0, pi/2) radians")
        cell = self.cell
        half_cell = 0.5 * cell
        outer = measured + half_cell if echo else max_range
        if not outer > 0:
            return None
        box = self._sector_box(p, angle, half_width, outer)
        if box is None:
            return None
        r0, r1, c0, c1 = box
        px, pz = p
        dz = self._row_centres[r0:r1] - pz  # (H,)
        inner = measured - half_cell if echo else -1.0  # |r − m| ≤ cell/2 is OCCUPIED, nearer FREE
        # Disc half-chords: |dx| ≤ outer chord is within the sector's radius; |dx| < inner chord FREE.
        radii2 = np.array([[outer * outer], [max(inner, 0.0) ** 2]])
        chords = np.sqrt(np.maximum(radii2 - dz * dz, 0.0))  # (2, H)
        # The two beam edges: along·tan σφ ≥ ±across is b·dx + a·dz ≥ 0, a bound on dx per row.
        ux, uz, t = math.sin(angle), math.cos(angle), math.tan(half_width)
        lower = [-chords[0]]
        upper = [chords[0]]
        for b, a in ((ux * t - uz, uz * t + ux), (ux * t + uz, uz * t - ux)):
            if b > 1e-12:
                lower.append(dz * (-a / b))
            elif b < -1e-12:
                upper.append(dz * (-a / b))
            else:  # an edge parallel to x: a row lies wholly on one side of it
                lower.append(np.where(dz * a >= 0, -np.inf, np.inf))
        # In column units: cell k's centre is at dx = k·cell + (x0 + cell/2 − px).
        scale, shift = 1.0 / cell, (px - self._x0 - half_cell) / cell
        k_lower = np.array(lower) * scale + shift
        k_upper = np.array(upper) * scale + shift
        # (np.maximum / np.minimum rather than np.clip: the same, with less call overhead.)
        start = np.minimum(np.maximum(np.maximum.reduce(np.ceil(k_lower)), c0), c1)  # run's first column
        stop = np.minimum(np.maximum(np.minimum.reduce(np.floor(k_upper)) + 1, start), c1)  # one past its end
        bands = [start, stop]
        if inner > 0:
            inner_k = chords[1] * scale
            free_start = np.minimum(np.maximum(np.floor(shift - inner_k) + 1, start), stop)  # |dx| < chord
            free_stop = np.minimum(np.maximum(np.ceil(shift + inner_k), free_start), stop)
            bands += [free_start, free_stop]
        masks = self._at_or_after[np.array(bands).astype(np.intp), c0:c1]  # (2 or 4, H, W)
        sector = masks[0] ^ masks[1]
        rows_cols = (slice(r0, r1), slice(c0, c1))
        if not echo:
            return rows_cols, sector, None
        if inner <= 0:
            return rows_cols, np.zeros_like(sector), sector
        free = masks[2] ^ masks[3]
        return rows_cols, free, sector ^ free

    def _sector_box(self, p, angle: float, half_width: float, radius: float):
        """(r0, r1, c0, c1): rows and columns whose cell centres can lie in the sector, clipped to
        the grid, or None when there are none."""
        r0, r1, c0, c1 = self._sector_box_cells((p[0] - self._x0, p[1] - self._z0), angle, half_width,
                                                radius)
        r0, c0, r1, c1 = max(0, r0), max(0, c0), min(self.n, r1), min(self.n, c1)
        if c0 >= c1 or r0 >= r1:
            return None
        return r0, r1, c0, c1

    def _sector_box_cells(self, p, angle: float, half_width: float, radius: float):
        """(r0, r1, c0, c1), not clipped: the cells whose centres can lie in the sector of apex p,
        with p measured from the outer corner of cell (0, 0)."""
        px, pz = p
        edge_angles = [angle - half_width, angle + half_width]
        # The arc's extremes in x or z lie at world angles k·π/2 inside the sector's angular span.
        k = math.ceil((angle - half_width) / (math.pi / 2))
        while k * math.pi / 2 <= angle + half_width:
            edge_angles.append(k * math.pi / 2)
            k += 1
        xs = [px] + [px + radius * math.sin(a) for a in edge_angles]
        zs = [pz] + [pz + radius * math.cos(a) for a in edge_angles]
        inv = 1.0 / self.cell
        return (math.ceil(min(zs) * inv - 0.5), math.floor(max(zs) * inv - 0.5) + 1,
                math.ceil(min(xs) * inv - 0.5), math.floor(max(xs) * inv - 0.5) + 1)

    # ------------------------------------------------------------------------------- scrolling

    def scroll_to(self, origin: tuple[float, float]) -> tuple[int, int]:
        """Move the grid's origin to `origin`, keeping the cells of the overlap.

        The move is rounded to whole cells (the origin becomes the old origin plus the shift times
        the cell size, so cells stay aligned); cells that enter the grid are UNKNOWN. Returns the
        shift (rows, cols) applied.
        """
        d_col = int(round((float(origin[0]) - self._x0) / self.cell))
        d_row = int(round((float(origin[1]) - self._z0) / self.cell))
        if d_row or d_col:
            shifted = np.zeros_like(self._data)
            n = self.n
            if abs(d_row) < n and abs(d_col) < n:
                # Old cell (r, c) becomes new cell (r − d_row, c − d_col).
                shifted[max(0, -d_row):n - max(0, d_row), max(0, -d_col):n - max(0, d_col)] = \
                    self._data[max(0, d_row):n - max(0, -d_row), max(0, d_col):n - max(0, -d_col)]
            self._data = shifted
            self._flat = shifted.reshape(-1)
            self._x0 += d_col * self.cell
            self._z0 += d_row * self.cell
            self._row_centres = self._z0 + (np.arange(self.n) + 0.5) * self.cell
        return d_row, d_col

    def recenter(self, x: float, z: float) -> tuple[int, int]:
        """Scroll so the world point (x, z) lies at the grid's centre (to the nearest cell)."""
        half = 0.5 * self.n * self.cell
        return self.scroll_to((x - half, z - half))

    # ----------------------------------------------------------------------------- window search

    def window_search(self, origin_xz: tuple[float, float], size: int = 50, x_direction: int = 1,
                      z_direction: int = -1, clearance_cells: int | None = None,
                      connected: bool = True, columns: int | None = None) -> WindowSearchResult:
        """Search a size × size-cell window for the highest obstacle and free space over it (Fig. 6).

        The window's corner cell is the cell holding `origin_xz` (the pilot's reference point); the
        window extends `size` cells from it in `x_direction` (+1 forward, −1 backward) and in
        `z_direction` (−1 up toward the surface, the default, as the pilot asks about a forward
        obstacle; +1 down). The obstacle searched is the one "near the received coordinates" (§4.3):
        with `connected` (the default), the OCCUPIED cells of the window 8-connected to the OCCUPIED
        cell nearest the origin — so an echo elsewhere in the window (another surface seen through
        the window, e.g. the tank's far side behind the obstacle) is not taken for its top; without,
        every OCCUPIED cell of the window. The highest obstacle is the cell of smallest z among
        those; ties go to the one nearest the origin in x. Free space over it: the `clearance_cells` cells directly above
        it in its column (default: all cells up to the window's top row) are all FREE; an obstacle
        in the top row, or a check that leaves the grid, has no free space over it. With
        `connected`, an OCCUPIED cell nearest the origin farther than size/2 cells is not "near" it:
        the window then reports nothing (`found` False, no free space), as an empty window does.
        `columns` narrows the window to that many cells in x (default `size`): 1 searches the
        origin's own column only.
        """
        width = size if columns is None else int(columns)
        if size < 1 or not 1 <= width <= size or x_direction not in (-1, 1) or z_direction not in (-1, 1):
            raise ValueError("size must be >= 1, columns within [1, size], and x_direction, z_direction "
                             "must be +1 or -1")
        row_o, col_o = (int(v) for v in self.cell_of(*origin_xz))
        r_lo = row_o if z_direction > 0 else row_o - size + 1
        c_lo = col_o if x_direction > 0 else col_o - width + 1
        window = np.full((size, width), UNKNOWN, dtype=np.int8)  # off-grid cells stay UNKNOWN
        gr0, gr1 = max(0, r_lo), min(self.n, r_lo + size)
        gc0, gc1 = max(0, c_lo), min(self.n, c_lo + width)
        if gr0 < gr1 and gc0 < gc1:
            values = self._data[gr0:gr1, gc0:gc1]
            window[gr0 - r_lo:gr1 - r_lo, gc0 - c_lo:gc1 - c_lo] = (
                values if self._discrete else self._threshold(values))
        tally = np.bincount(window.reshape(-1), minlength=3)
        counts = dict(n_unknown=int(tally[UNKNOWN]), n_free=int(tally[FREE]),
                      n_occupied=int(tally[OCCUPIED]))
        occupied_rows = np.nonzero((window == OCCUPIED).any(axis=1))[0]
        if occupied_rows.size == 0:
            return WindowSearchResult(False, math.nan, math.nan, -1, -1, False, 0.0, **counts)
        occupied = window == OCCUPIED
        if connected:
            occupied = _component_nearest(occupied, row_o - r_lo, col_o - c_lo, radius=size / 2)
            occupied_rows = np.nonzero(occupied.any(axis=1))[0]
        if occupied_rows.size == 0:   # nothing near the origin: no obstacle, no free space reported
            return WindowSearchResult(False, math.nan, math.nan, -1, -1, False, 0.0, **counts)
        top = int(occupied_rows[0])  # smallest row = smallest z = highest
        cols = np.nonzero(occupied[top])[0] + c_lo
        col = int(cols[np.argmin(np.abs(cols - col_o))])
        row = top + r_lo
        window_top = r_lo  # the window's shallowest row, whichever way it extends
        height = clearance_cells if clearance_cells is not None else row - window_top
        free_over, free_cells = self._free_above(row, col, height)
        x, z = self.center_of(row, col)
        return WindowSearchResult(True, float(x), float(z), row, col, free_over,
                                  free_cells * self.cell, **counts)

    def free_column(self, point_xz: tuple[float, float], cells: int) -> tuple[bool, float]:
        """(the cell holding `point_xz` and the `cells` cells above it are all FREE, the height (m)
        of the FREE run from that cell up, counted up to that many cells): the free space at a point
        where no obstacle is (an empty window's origin)."""
        row, col = (int(v) for v in self.cell_of(*point_xz))
        free, run = self._free_above(row + 1, col, cells + 1)
        return free, max(0, run - 1) * self.cell

    def _free_above(self, row: int, col: int, height: int) -> tuple[bool, int]:
        """(all `height` cells above (row, col) are FREE, how many consecutive FREE cells above)."""
        if height <= 0:
            return False, 0
        lo = row - height
        if lo < 0 or not 0 <= col < self.n:
            column = np.full(height, UNKNOWN, dtype=np.int8)
            inside = max(0, lo)
            if 0 <= col < self.n and inside < row:
                part = self._data[inside:row, col]
                column[height - (row - inside):] = part if self._discrete else self._threshold(part)
        else:
            part = self._data[lo:row, col]
            column = part if self._discrete else self._threshold(part)
        upward = column[::-1]  # nearest cell first
        not_free = np.nonzero(upward != FREE)[0]
        run = int(not_free[0]) if not_free.size else height
        return run == height, run


def _component_nearest(mask: np.ndarray, row: int, col: int, radius: float) -> np.ndarray:
    """The 8-connected component of `mask` holding its True cell nearest (row, col) (Euclidean in
    cells; ties to the first in row-major order), if that cell lies within `radius` cells; else
    nothing. `mask` must hold a True cell."""
    cells = np.argwhere(mask)
    d2 = (cells[:, 0] - row) ** 2 + (cells[:, 1] - col) ** 2
    out = np.zeros_like(mask)
    if d2.min() > radius * radius:
        return out
    seed = tuple(cells[np.argmin(d2)])
    out[seed] = True
    stack = [seed]
    rows, cols = mask.shape
    while stack:
        r, c = stack.pop()
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and mask[rr, cc] and not out[rr, cc]:
                    out[rr, cc] = True
                    stack.append((rr, cc))
    return out
