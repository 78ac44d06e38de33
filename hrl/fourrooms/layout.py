"""The fixed FourRooms grid: MiniGrid's ``MiniGrid-FourRooms-v0`` reset once with a seed.

Coordinates are MiniGrid's: ``x`` to the right, ``y`` down, cell ``(x, y)``; arrays are indexed ``[y, x]``.
Directions are MiniGrid's: 0 = +x (right), 1 = +y (down), 2 = -x (left), 3 = -y (up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError

ROOM_CENTRES: tuple[tuple[int, int], ...] = ((5, 5), (14, 5), (5, 14), (14, 14))
"""Subgoal cells of the four options (MiniGrid ``(x, y)``): top-left, top-right, bottom-left, bottom-right room."""
OPTION_NAMES: tuple[str, ...] = ("top_left", "top_right", "bottom_left", "bottom_right")
"""Option names in raw MiniGrid coordinates (y down): the paper's Fig. 11 "top-right" (14, 14) is ``bottom_right``."""
DIRECTIONS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)
"""Step ``(dx, dy)`` of each MiniGrid direction."""


@dataclass(frozen=True)
class FourRoomsLayout:
    """Walls, the env's own Goal tile and the seeded reset pose."""

    walls: NDArray[np.bool_]
    """True on wall cells, ``(height, width)`` indexed ``[y, x]``."""
    goal_tile: tuple[int, int]
    """Cell ``(x, y)`` of MiniGrid's green Goal tile (stepping on it ends the episode)."""
    agent_start: tuple[int, int]
    """Cell ``(x, y)`` the seeded reset puts the agent on."""
    agent_dir: int
    """Direction of the seeded reset; every start state keeps it."""
    seed: int
    """The reset seed the layout came from."""

    def __post_init__(self) -> None:
        if self.walls.ndim != 2:
            raise InputError(f"walls must be a (height, width) grid, got shape {self.walls.shape}")
        if not 0 <= self.agent_dir < 4:
            raise InputError(f"agent_dir must be 0..3, got {self.agent_dir}")

    @property
    def height(self) -> int:
        """Grid rows."""
        return int(self.walls.shape[0])

    @property
    def width(self) -> int:
        """Grid columns."""
        return int(self.walls.shape[1])

    def free_cells(self, keep_goal_tile: bool) -> NDArray[np.int64]:
        """Every non-wall cell as ``(x, y)`` rows, row-major in ``y`` then ``x``; the Goal tile is left out when
        it is kept (it is not an empty cell), included when it has been removed."""
        ys, xs = np.nonzero(~self.walls)
        cells = np.stack([xs, ys], axis=1).astype(np.int64)
        if keep_goal_tile:
            gx, gy = self.goal_tile
            cells = cells[~((cells[:, 0] == gx) & (cells[:, 1] == gy))]
        return cells

    def ascii(self, keep_goal_tile: bool = True) -> str:
        """The grid as text: ``#`` wall, ``G`` Goal tile (if kept), ``.`` free."""
        rows = [["#" if w else "." for w in row] for row in self.walls]
        if keep_goal_tile:
            gx, gy = self.goal_tile
            rows[gy][gx] = "G"
        return "\n".join("".join(r) for r in rows)


def make_minigrid_env(max_steps: int = 1000) -> object:
    """A bare ``MiniGrid-FourRooms-v0`` (the unwrapped env), not reset yet."""
    import gymnasium as gym
    import minigrid  # noqa: F401  (registers the MiniGrid envs)

    return gym.make("MiniGrid-FourRooms-v0", max_steps=max_steps).unwrapped


def load_layout(seed: int = 42) -> FourRoomsLayout:
    """The layout MiniGrid generates for ``seed`` (the authors' ReseedWrapper used 42)."""
    env = make_minigrid_env()
    env.reset(seed=seed)  # type: ignore[attr-defined]
    grid = env.grid  # type: ignore[attr-defined]
    walls = np.zeros((grid.height, grid.width), dtype=bool)
    goal: tuple[int, int] | None = None
    for y in range(grid.height):
        for x in range(grid.width):
            cell = grid.get(x, y)
            if cell is None:
                continue
            if cell.type == "wall":
                walls[y, x] = True
            elif cell.type == "goal":
                goal = (x, y)
            else:
                raise InputError(f"unexpected {cell.type!r} tile at ({x}, {y}) in FourRooms seed {seed}")
    if goal is None:
        raise InputError(f"FourRooms seed {seed} has no Goal tile")
    x0, y0 = (int(v) for v in env.agent_pos)  # type: ignore[attr-defined]
    return FourRoomsLayout(walls, goal, (x0, y0), int(env.agent_dir), seed)  # type: ignore[attr-defined]


__all__ = [
    "DIRECTIONS",
    "OPTION_NAMES",
    "ROOM_CENTRES",
    "FourRoomsLayout",
    "load_layout",
    "make_minigrid_env",
]
