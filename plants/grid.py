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

"logodds" mode keeps a log-odds value per cell instead and adds Elfes-style increments (see
`LogOddsModel`), clamped, and reports states by thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

UNKNOWN = 0
FREE = 1
OCCUPIED = 2
STATE_NAMES = {UNKNOWN: "unknown", FREE: "free", OCCUPIED: "occupied"}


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
class WindowSearchResult:
    """What the window search (Fig. 6) found.

    `found`: any OCCUPIED cell in the window. `x`, `z`: the highest obstacle's cell centre (NaN when
    none). `row`, `col`: its cell (−1 when none). `free_over`: the cells directly above it in its
    column, over the checked height, are all FREE. `free_above_m`: the height of FREE cells
    directly above it, counted up to that checked height. `n_unknown`, `n_free`, `n_occupied`: the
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
                 mode: Literal["ideal", "logodds"] = "ideal",
                 log_odds: LogOddsModel = LogOddsModel()) -> None:
        if n < 1 or not cell > 0:
            raise ValueError("the grid needs n >= 1 cells a side and a positive cell size")
        if mode not in ("ideal", "logodds"):
            raise ValueError(f"mode must be 'ideal' or 'logodds', got {mode!r}")
        self.n = int(n)
        self.cell = float(cell)
        self.mode = mode
        self.log_odds = log_odds
        self._x0, self._z0 = float(origin[0]), float(origin[1])
        if mode == "ideal":
            self._data = np.zeros((self.n, self.n), dtype=np.int8)
        else:
            self._data = np.zeros((self.n, self.n), dtype=np.float32)
        # Row a is True from column a on (a = 0..n): two gathered rows XOR-ed give any column run.
        self._at_or_after = np.arange(self.n)[None, :] >= np.arange(self.n + 1)[:, None]
        self._row_centres = self._z0 + (np.arange(self.n) + 0.5) * self.cell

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
        if self.mode == "ideal":
            view = self._data.view()
            view.flags.writeable = False
            return view
        return self._threshold(self._data)

    def log_odds_values(self) -> np.ndarray:
        """A copy of the log-odds array (log-odds mode only)."""
        if self.mode != "logodds":
            raise ValueError("log_odds_values() needs mode='logodds'")
        return self._data.copy()

    def state_at(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """The state of the cell holding each world point; UNKNOWN off the grid."""
        row, col = self.cell_of(x, z)
        on = (row >= 0) & (row < self.n) & (col >= 0) & (col < self.n)
        values = self._data[np.where(on, row, 0), np.where(on, col, 0)]
        states = values if self.mode == "ideal" else self._threshold(values)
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
        if self.mode == "ideal":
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
        if self.mode == "ideal":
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
        marks = self._sector_marks((float(position[0]), float(position[1])), float(angle),
                                   float(half_width), float(measured_range), bool(echo), float(max_range))
        if marks is not None:
            self._apply([marks])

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
        half_widths = np.broadcast_to(np.asarray(half_widths, dtype=float), (n_beams,))
        ranges = np.broadcast_to(np.asarray(ranges, dtype=float), (n_beams,))
        echo = np.broadcast_to(np.asarray(echo, dtype=bool), (n_beams,))
        max_range = np.broadcast_to(np.asarray(max_range, dtype=float), (n_beams,))
        marks = [self._sector_marks(positions[b], angles[b], half_widths[b], ranges[b], echo[b],
                                    max_range[b]) for b in range(n_beams)]  # B is a handful of beams
        self._apply([m for m in marks if m is not None])

    def _apply(self, marks: list) -> None:
        """Write sector marks (box, free, occupied) into the map: FREE first, then OCCUPIED."""
        if self.mode == "ideal":
            for box, free, _ in marks:
                np.copyto(self._data[box], FREE, where=free)
            for box, _, occupied in marks:
                if occupied is not None:
                    np.copyto(self._data[box], OCCUPIED, where=occupied)
            return
        model = self.log_odds
        for box, free, occupied in marks:
            view = self._data[box]
            view += np.float32(model.free_increment) * free
            if occupied is not None:
                view += np.float32(model.occupied_increment) * occupied
            np.clip(view, model.minimum, model.maximum, out=view)

    def update_reading(self, position: tuple[float, float], reading, sonar) -> None:
        """Fold a `SonarReading` of a single vehicle at `position` from the `SonarArray` `sonar`."""
        half_widths = np.radians([t.half_width_deg for t in sonar.transducers])
        max_ranges = np.array([t.max_range for t in sonar.transducers])
        self.update_beams(position, reading.beam_angles, half_widths, reading.ranges, reading.echo,
                          max_ranges)

    def sector_cells(self, position: tuple[float, float], angle: float, half_width: float,
                     measured_range: float, echo: bool = True, max_range: float = 50.0
                     ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """The cells one measurement would mark: ((free_rows, free_cols), (occupied_rows, occupied_cols)).

        Same geometry as `update_beam`, without touching the map (for tests and benchmarks).
        """
        marks = self._sector_marks(np.asarray(position, dtype=float), float(angle), float(half_width),
                                   float(measured_range), bool(echo), float(max_range))
        empty = (np.zeros(0, np.intp), np.zeros(0, np.intp))
        if marks is None:
            return empty, empty
        (rows, cols), free, occupied = marks
        free_cells = np.nonzero(free)
        free_cells = (free_cells[0] + rows.start, free_cells[1] + cols.start)
        if occupied is None:
            return free_cells, empty
        occ_cells = np.nonzero(occupied)
        return free_cells, (occ_cells[0] + rows.start, occ_cells[1] + cols.start)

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
        c0 = max(0, math.ceil((min(xs) - self._x0) * inv - 0.5))
        c1 = min(self.n, math.floor((max(xs) - self._x0) * inv - 0.5) + 1)
        r0 = max(0, math.ceil((min(zs) - self._z0) * inv - 0.5))
        r1 = min(self.n, math.floor((max(zs) - self._z0) * inv - 0.5) + 1)
        if c0 >= c1 or r0 >= r1:
            return None
        return r0, r1, c0, c1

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
                      z_direction: int = -1, clearance_cells: int | None = None) -> WindowSearchResult:
        """Search a size × size-cell window for the highest obstacle and free space over it (Fig. 6).

        The window's corner cell is the cell holding `origin_xz` (the pilot's reference point); the
        window extends `size` cells from it in `x_direction` (+1 forward, −1 backward) and in
        `z_direction` (−1 up toward the surface, the default, as the pilot asks about a forward
        obstacle; +1 down). The highest obstacle is the OCCUPIED cell of smallest z; ties go to the
        one nearest the origin in x. Free space over it: the `clearance_cells` cells directly above
        it in its column (default: all cells up to the window's top row) are all FREE; an obstacle
        in the top row, or a check that leaves the grid, has no free space over it.
        """
        if size < 1 or x_direction not in (-1, 1) or z_direction not in (-1, 1):
            raise ValueError("size must be >= 1 and x_direction, z_direction must be +1 or -1")
        row_o, col_o = (int(v) for v in self.cell_of(*origin_xz))
        r_lo = row_o if z_direction > 0 else row_o - size + 1
        c_lo = col_o if x_direction > 0 else col_o - size + 1
        window = np.full((size, size), UNKNOWN, dtype=np.int8)  # off-grid cells stay UNKNOWN
        gr0, gr1 = max(0, r_lo), min(self.n, r_lo + size)
        gc0, gc1 = max(0, c_lo), min(self.n, c_lo + size)
        if gr0 < gr1 and gc0 < gc1:
            values = self._data[gr0:gr1, gc0:gc1]
            window[gr0 - r_lo:gr1 - r_lo, gc0 - c_lo:gc1 - c_lo] = (
                values if self.mode == "ideal" else self._threshold(values))
        tally = np.bincount(window.reshape(-1), minlength=3)
        counts = dict(n_unknown=int(tally[UNKNOWN]), n_free=int(tally[FREE]),
                      n_occupied=int(tally[OCCUPIED]))
        occupied_rows = np.nonzero((window == OCCUPIED).any(axis=1))[0]
        if occupied_rows.size == 0:
            return WindowSearchResult(False, math.nan, math.nan, -1, -1, False, 0.0, **counts)
        top = int(occupied_rows[0])  # smallest row = smallest z = highest
        cols = np.nonzero(window[top] == OCCUPIED)[0] + c_lo
        col = int(cols[np.argmin(np.abs(cols - col_o))])
        row = top + r_lo
        window_top = r_lo  # the window's shallowest row, whichever way it extends
        height = clearance_cells if clearance_cells is not None else row - window_top
        free_over, free_cells = self._free_above(row, col, height)
        x, z = self.center_of(row, col)
        return WindowSearchResult(True, float(x), float(z), row, col, free_over,
                                  free_cells * self.cell, **counts)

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
                column[height - (row - inside):] = part if self.mode == "ideal" else self._threshold(part)
        else:
            part = self._data[lo:row, col]
            column = part if self.mode == "ideal" else self._threshold(part)
        upward = column[::-1]  # nearest cell first
        not_free = np.nonzero(upward != FREE)[0]
        run = int(not_free[0]) if not_free.size else height
        return run == height, run
