"""Maze geometry as data, independent of MuJoCo: which cells are walls, where they are in metres, and where a
point may be placed.

Frame: gymnasium-robotics' (``AntMaze_*``/``PointMaze_*``). The origin is the centre of the map, ``x`` grows with
the column index and ``y`` *shrinks* with the row index: cell ``(r, c)`` of an ``R × C`` map with cells of
``s`` metres has its centre at ``(s·(c + ½) − s·C/2, s·R/2 − s·(r + ½))``; for the 8×8 medium map that is
``(4c − 14, 14 − 4r)``. D4RL's frame (the authors' ``antmaze-medium-play-v0``) puts the origin at the centre of
its robot cell (1, 1) with ``y`` growing with the row, so it is the mirror image: gym ``(x, y) =
(x_d4rl − 10, 10 − y_d4rl)`` on the medium map (``to_d4rl_xy`` / ``from_d4rl_xy``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp_affordance.errors import InputError

MEDIUM_MAP: tuple[tuple[int, ...], ...] = (
    (1, 1, 1, 1, 1, 1, 1, 1),
    (1, 0, 0, 1, 1, 0, 0, 1),
    (1, 0, 0, 1, 0, 0, 0, 1),
    (1, 1, 0, 0, 0, 1, 1, 1),
    (1, 0, 0, 1, 0, 0, 0, 1),
    (1, 0, 1, 0, 0, 1, 0, 1),
    (1, 0, 0, 0, 1, 0, 0, 1),
    (1, 1, 1, 1, 1, 1, 1, 1),
)
"""gymnasium-robotics' ``MEDIUM_MAZE`` (``AntMaze_Medium-v5``), the walls of D4RL's antmaze-medium: 1 = wall."""
MEDIUM_CELL_M = 4.0
"""Cell side of the ant mazes [m] (gymnasium-robotics' ``maze_size_scaling`` for the ant, D4RL's scaling)."""
TINY_MAP: tuple[tuple[int, ...], ...] = (
    (1, 1, 1, 1, 1),
    (1, 0, 0, 0, 1),
    (1, 1, 1, 0, 1),
    (1, 0, 0, 0, 1),
    (1, 1, 1, 1, 1),
)
"""A U-turn corridor: free cells (1, 1)-(1, 3), (2, 3), (3, 1)-(3, 3); the wall (2, 1)-(2, 2) separates the two
ends, so they are one cell apart as the crow flies but five cells apart along the corridor."""
TINY_CELL_M = 2.0
"""Cell side of :data:`TINY_MAP` [m]."""

_SAMPLE_BATCH = 64
"""Candidates drawn at once by ``sample_free_xy`` (the first accepted one is returned, so the draw is still
uniform over the accepted region)."""


@dataclass(frozen=True)
class MazeLayout:
    """A rectangular map of square cells, each a wall block or free, enclosed by walls."""

    cells: tuple[tuple[int, ...], ...] = MEDIUM_MAP
    """The map, top row first (row ``r`` is at larger ``y`` the smaller ``r`` is): 1 = wall block, 0 = free.
    Lists are accepted and stored as tuples."""
    cell_size_m: float = MEDIUM_CELL_M
    """Side of one cell [m]."""
    d4rl_origin_cell: tuple[int, int] = (1, 1)
    """The cell ``(r, c)`` whose centre is D4RL's origin (its robot cell ``r``; (1, 1) in antmaze-medium)."""

    def __post_init__(self) -> None:
        try:
            rows = tuple(tuple(int(v) for v in row) for row in self.cells)
        except (TypeError, ValueError):
            raise InputError("cells must be rows of 0 (free) and 1 (wall)") from None
        object.__setattr__(self, "cells", rows)  # normalised once, so equal maps compare and hash equal
        if len(rows) < 3 or len({len(r) for r in rows}) != 1 or len(rows[0]) < 3:
            raise InputError(
                f"cells must be a rectangular map of at least 3×3 cells, got row lengths {[len(r) for r in rows]}"
            )
        if any(v not in (0, 1) for row in rows for v in row):
            raise InputError("cells may only hold 0 (free) and 1 (wall)")
        border = [*rows[0], *rows[-1], *(r[0] for r in rows), *(r[-1] for r in rows)]
        if not all(border):
            raise InputError(
                "the map must be enclosed: its first and last rows and columns must be walls (1)"
            )
        if not any(v == 0 for row in rows for v in row):
            raise InputError("the map has no free cell (0)")
        if not (math.isfinite(self.cell_size_m) and self.cell_size_m > 0):
            raise InputError(f"cell_size_m must be a finite number > 0, got {self.cell_size_m}")
        r, c = self.d4rl_origin_cell
        if not (0 <= r < len(rows) and 0 <= c < len(rows[0])) or rows[r][c] != 0:
            raise InputError(f"d4rl_origin_cell {self.d4rl_origin_cell} must be a free cell of the map")

    @classmethod
    def medium(cls) -> MazeLayout:
        """AntMaze medium: the 8×8 :data:`MEDIUM_MAP` with 4 m cells (interior [−12, 12]² m)."""
        return cls(MEDIUM_MAP, MEDIUM_CELL_M, (1, 1))

    @classmethod
    def tiny(cls) -> MazeLayout:
        """The 5×5 U-turn :data:`TINY_MAP` with 2 m cells (interior [−3, 3]² m), for the point maze and tests."""
        return cls(TINY_MAP, TINY_CELL_M, (1, 1))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, columns)`` of the map."""
        return len(self.cells), len(self.cells[0])

    @cached_property
    def walls(self) -> NDArray[np.bool_]:
        """True on wall cells, ``(rows, columns)`` indexed ``[r, c]`` (read-only)."""
        walls = np.array(self.cells, dtype=bool)
        walls.flags.writeable = False
        return walls

    @property
    def _half_extent_m(self) -> tuple[float, float]:
        rows, cols = self.shape
        return cols * self.cell_size_m / 2, rows * self.cell_size_m / 2

    def cell_center_xy(self, r: int, c: int) -> NDArray[np.float64]:
        """Centre of cell ``(r, c)`` [m, gym frame], ``(2,)``."""
        rows, cols = self.shape
        if not (0 <= r < rows and 0 <= c < cols):
            raise InputError(
                f"cell ({r}, {c}) is outside the {rows}×{cols} map; valid rows 0..{rows - 1}, "
                f"columns 0..{cols - 1}"
            )
        hx, hy = self._half_extent_m
        s = self.cell_size_m
        return np.array([s * (c + 0.5) - hx, hy - s * (r + 0.5)])

    def cell_of(self, xy: ArrayLike) -> tuple[int, int]:
        """The cell ``(r, c)`` holding the point ``xy`` [m, gym frame]; a point on a shared edge belongs to the
        cell of larger ``x`` and smaller ``y``, as gymnasium-robotics' ``cell_xy_to_rowcol``."""
        x, y = self._point(xy)
        hx, hy = self._half_extent_m
        r, c = math.floor((hy - y) / self.cell_size_m), math.floor((x + hx) / self.cell_size_m)
        rows, cols = self.shape
        if not (0 <= r < rows and 0 <= c < cols):
            raise InputError(f"point ({x:.3g}, {y:.3g}) m is outside the map [{-hx}, {hx}] × [{-hy}, {hy}] m")
        return r, c

    @staticmethod
    def _point(xy: ArrayLike) -> tuple[float, float]:
        p = np.asarray(xy, dtype=np.float64)
        if p.shape != (2,) or not np.isfinite(p).all():
            raise InputError(f"a point must be a finite (x, y) pair [m], got shape {p.shape}: {p!r}")
        return float(p[0]), float(p[1])

    @cached_property
    def _boxes(self) -> NDArray[np.float64]:
        rc = np.argwhere(self.walls)
        hx, hy = self._half_extent_m
        s = self.cell_size_m
        x0 = rc[:, 1] * s - hx
        y1 = hy - rc[:, 0] * s
        boxes = np.stack([x0, y1 - s, x0 + s, y1], axis=1)
        boxes.flags.writeable = False
        return boxes

    def wall_boxes(self) -> NDArray[np.float64]:
        """Every wall block as ``[xmin, ymin, xmax, ymax]`` [m, gym frame], ``(W, 4)``, row-major (for drawing)."""
        return self._boxes.copy()

    def free_cells(self) -> NDArray[np.int64]:
        """Every free cell as ``(r, c)`` rows, row-major, ``(K, 2)``."""
        return np.argwhere(~self.walls).astype(np.int64)

    @property
    def bounds_xy(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` [m] of the free cells' bounding box (the interior inside the outer wall)."""
        rc = self.free_cells()
        lo = self.cell_center_xy(int(rc[:, 0].max()), int(rc[:, 1].min())) - self.cell_size_m / 2
        hi = self.cell_center_xy(int(rc[:, 0].min()), int(rc[:, 1].max())) + self.cell_size_m / 2
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def wall_distance(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Euclidean distance [m] from each point to the nearest wall block (0 inside one), ``(...)`` for
        points ``(..., 2)``; points outside the map count as inside a wall."""
        p = np.asarray(xy, dtype=np.float64)
        if p.shape[-1:] != (2,):
            raise InputError(f"points must have a last axis of 2 (x, y) [m], got shape {p.shape}")
        b = self._boxes
        x, y = p[..., 0, None], p[..., 1, None]
        dx = np.maximum(np.maximum(b[:, 0] - x, x - b[:, 2]), 0.0)
        dy = np.maximum(np.maximum(b[:, 1] - y, y - b[:, 3]), 0.0)
        dist = np.hypot(dx, dy).min(axis=-1)
        hx, hy = self._half_extent_m
        outside = (np.abs(p[..., 0]) > hx) | (np.abs(p[..., 1]) > hy) | ~np.isfinite(p).all(axis=-1)
        return np.where(outside, 0.0, dist)

    def free_mask(self, xy: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """True where a point is farther than ``margin_m`` from every wall block, ``(...)`` for ``(..., 2)``."""
        _check_margin(margin_m)
        return self.wall_distance(xy) > margin_m

    def is_free(self, xy: ArrayLike, margin_m: float = 0.0) -> bool:
        """True when the point ``xy`` [m] is farther than ``margin_m`` from every wall block (with margin 0:
        strictly outside them). Points outside the map are not free."""
        return bool(self.free_mask(np.asarray(self._point(xy)), margin_m))

    def sample_free_xy(
        self, rng: np.random.Generator, margin_m: float, max_tries: int = 10_000
    ) -> NDArray[np.float64]:
        """A point uniform over the free space at least ``margin_m`` from every wall [m, gym frame], ``(2,)``:
        rejection sampling over ``bounds_xy``; an ``InputError`` when ``max_tries`` candidates all fail."""
        _check_margin(margin_m)
        if max_tries < 1:
            raise InputError(f"max_tries must be >= 1, got {max_tries}")
        lo, hi = np.array(self.bounds_xy[:2]), np.array(self.bounds_xy[2:])
        tried = 0
        while tried < max_tries:
            n = min(_SAMPLE_BATCH, max_tries - tried)
            xy = rng.uniform(lo, hi, size=(n, 2))
            ok = np.flatnonzero(self.free_mask(xy, margin_m))
            if len(ok):
                return np.asarray(xy[ok[0]], dtype=np.float64)
            tried += n
        raise InputError(
            f"no point {margin_m} m clear of the walls in {max_tries} tries: the margin leaves (almost) no free "
            f"space; use a margin well below half a cell ({self.cell_size_m / 2} m)"
        )

    def to_d4rl_xy(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Gym-frame points ``(..., 2)`` [m] in D4RL's frame (origin at ``d4rl_origin_cell``, ``y`` flipped);
        on the medium map ``(x + 10, 10 − y)``."""
        p = np.asarray(xy, dtype=np.float64)
        o = self.cell_center_xy(*self.d4rl_origin_cell)
        return np.stack([p[..., 0] - o[0], o[1] - p[..., 1]], axis=-1)

    def from_d4rl_xy(self, xy_d4rl: ArrayLike) -> NDArray[np.float64]:
        """D4RL-frame points ``(..., 2)`` [m] in the gym frame; on the medium map ``(x − 10, 10 − y)``."""
        p = np.asarray(xy_d4rl, dtype=np.float64)
        o = self.cell_center_xy(*self.d4rl_origin_cell)
        return np.stack([p[..., 0] + o[0], o[1] - p[..., 1]], axis=-1)


def _check_margin(margin_m: float) -> None:
    if not (math.isfinite(margin_m) and margin_m >= 0):
        raise InputError(f"margin_m must be a finite distance >= 0 [m], got {margin_m}")


__all__ = ["MEDIUM_CELL_M", "MEDIUM_MAP", "TINY_CELL_M", "TINY_MAP", "MazeLayout"]
