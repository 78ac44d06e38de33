"""FourRooms as an :class:`~hrl.domain.OptionDomain`: every empty cell a start, four room-centre options.

The dynamics are MiniGrid's for this grid (turn left, turn right, forward unless a wall is ahead; pickup, drop,
toggle and done change nothing here), run on whole batches of agents in numpy; a test checks them against
MiniGrid's own ``step``. A start is the agent on its cell facing the seeded reset direction. MiniGrid's episode
limit (1000 steps) is never met inside a 50-step option, so it is not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from hrl.domain import ActFn, OptionRollout, check_pairs
from hrl.fourrooms.layout import DIRECTIONS, OPTION_NAMES, ROOM_CENTRES, FourRoomsLayout, load_layout
from hrl.fourrooms.render import IMAGE_SIZE, PoseImages

ObsMode = Literal["symbolic", "pixels"]
OBS_MODES: tuple[ObsMode, ...] = ("symbolic", "pixels")
Encoding = Literal["onehot", "normalised"]
ENCODINGS: tuple[Encoding, ...] = ("onehot", "normalised")
N_ACTIONS = 7
"""MiniGrid's action set: left, right, forward, pickup, drop, toggle, done."""
LEFT, RIGHT, FORWARD = 0, 1, 2


@dataclass(frozen=True)
class FourRoomsConfig:
    """The FourRooms domain of the accuracy experiment."""

    obs: ObsMode = "symbolic"
    """``pixels``: the paper's 84×84 grayscale full-grid image; ``symbolic``: agent cell and direction (fast)."""
    encoding: Encoding = "onehot"
    """Symbolic states: ``onehot`` x, y and direction (42 numbers on 19×19) or ``normalised`` x, y in [0, 1]
    plus the direction's cos and sin (4 numbers). Symbolic goals are the cell alone, encoded alike."""
    keep_goal_tile: bool = False
    """Keep MiniGrid's green Goal tile at (13, 3) (faithful to the authors' env: stepping on it ends the
    rollout as a failure, and its cell is no start). Removed by default: it is not part of the task, and its
    episode-ending trap would make the true initiation set smaller than 1 for reasons no option controls."""
    horizon: int = 50
    """Option horizon ``H`` [steps] (Table 1)."""
    layout_seed: int = 42
    """Seed of MiniGrid's layout generation (the authors' ReseedWrapper seed)."""
    start_stride: int = 1
    """Use every ``start_stride``-th empty cell as a start (1: all of them, as the paper); for smoke tests."""

    def __post_init__(self) -> None:
        if self.obs not in OBS_MODES:
            raise InputError(f"obs {self.obs!r} unknown; valid: {', '.join(OBS_MODES)}")
        if self.encoding not in ENCODINGS:
            raise InputError(f"encoding {self.encoding!r} unknown; valid: {', '.join(ENCODINGS)}")
        if self.horizon < 1 or self.start_stride < 1:
            raise InputError(
                f"horizon and start_stride must be >= 1, got {self.horizon}, {self.start_stride}"
            )


def step_poses(
    walls: NDArray[np.bool_], cells: NDArray[np.int64], dirs: NDArray[np.int64], actions: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """MiniGrid's move for a batch: cells ``(B, 2)`` ``(x, y)``, directions ``(B,)``, actions ``(B,)``."""
    dirs = np.where(actions == LEFT, (dirs + 3) % 4, np.where(actions == RIGHT, (dirs + 1) % 4, dirs))
    ahead = cells + DIRECTIONS[dirs]
    blocked = walls[ahead[:, 1], ahead[:, 0]]
    move = (actions == FORWARD) & ~blocked
    return np.where(move[:, None], ahead, cells), dirs


class FourRoomsDomain:
    """The accuracy experiment's FourRooms: starts, options, batched rollouts, symbolic or pixel observations."""

    name = "fourrooms"
    n_actions = N_ACTIONS
    option_names = OPTION_NAMES
    n_options = len(OPTION_NAMES)

    def __init__(self, cfg: FourRoomsConfig | None = None, layout: FourRoomsLayout | None = None) -> None:
        self.cfg = cfg or FourRoomsConfig()
        self.layout = layout or load_layout(self.cfg.layout_seed)
        self.horizon = self.cfg.horizon
        self.subgoals = np.array(ROOM_CENTRES, dtype=np.int64)
        """Subgoal cell ``(x, y)`` of each option, ``(4, 2)``."""
        self.cells = self.layout.free_cells(self.cfg.keep_goal_tile)[:: self.cfg.start_stride]
        """Start cells ``(x, y)``, ``(n_starts, 2)``."""
        h, w = self.layout.height, self.layout.width
        if self.cfg.obs == "pixels":
            self.state_shape: tuple[int, ...] = (1, IMAGE_SIZE, IMAGE_SIZE)
            self.goal_shape: tuple[int, ...] = (1, IMAGE_SIZE, IMAGE_SIZE)
            self.state_dtype: type[np.generic] = np.uint8
        elif self.cfg.encoding == "onehot":
            self.state_shape, self.goal_shape, self.state_dtype = (w + h + 4,), (w + h,), np.float32
        else:
            self.state_shape, self.goal_shape, self.state_dtype = (4,), (2,), np.float32

    @cached_property
    def _images(self) -> PoseImages:
        return PoseImages(self.layout, self.cfg.keep_goal_tile)

    @property
    def n_starts(self) -> int:
        return len(self.cells)

    def _cell_code(self, cells: NDArray[np.int64]) -> NDArray[np.float32]:
        w, h = self.layout.width, self.layout.height
        if self.cfg.encoding == "normalised":
            return np.stack([cells[:, 0] / (w - 1), cells[:, 1] / (h - 1)], axis=1).astype(np.float32)
        code = np.zeros((len(cells), w + h), dtype=np.float32)
        rows = np.arange(len(cells))
        code[rows, cells[:, 0]] = 1.0
        code[rows, w + cells[:, 1]] = 1.0
        return code

    def observe(self, cells: NDArray[np.int64], dirs: NDArray[np.int64]) -> NDArray[Any]:
        """Observations of agents at ``cells`` ``(B, 2)`` facing ``dirs`` ``(B,)``: ``(B, *state_shape)``."""
        if self.cfg.obs == "pixels":
            return self._images(cells, dirs)[:, None]
        if self.cfg.encoding == "normalised":
            angle = dirs * (np.pi / 2)
            turn = np.stack([np.cos(angle), np.sin(angle)], axis=1).astype(np.float32)
        else:
            turn = np.eye(4, dtype=np.float32)[dirs]
        return np.concatenate([self._cell_code(cells), turn], axis=1)

    def as_goals(self, cells: NDArray[np.int64], dirs: NDArray[np.int64]) -> NDArray[Any]:
        """The poses written as goals, ``(B, *goal_shape)``: the image of the pose, or the cell's code."""
        if self.cfg.obs == "pixels":
            return self.observe(cells, dirs)
        return self._cell_code(cells)

    def _start_dirs(self, n: int) -> NDArray[np.int64]:
        return np.full(n, self.layout.agent_dir, dtype=np.int64)

    def start_states(self) -> NDArray[Any]:
        return self.observe(self.cells, self._start_dirs(self.n_starts))

    def start_positions(self) -> NDArray[np.float64]:
        return self.cells.astype(np.float64)

    def option_goals(self) -> NDArray[Any]:
        """The goal image is the observation with the agent put on the centre cell, as the authors made it."""
        return self.as_goals(self.subgoals, self._start_dirs(self.n_options))

    def start_satisfies(self) -> NDArray[np.bool_]:
        return np.all(self.cells[:, None, :] == self.subgoals[None, :, :], axis=2)

    def her_successes(self, rollout: OptionRollout) -> NDArray[np.bool_]:
        return np.all(rollout.positions[1:] == rollout.positions[-1], axis=1)

    def rollout(
        self, starts: NDArray[np.int64], options: NDArray[np.int64], act: ActFn, rng: np.random.Generator
    ) -> list[OptionRollout]:
        """Lock-step rollouts of every pair; the simulator is deterministic, ``rng`` is not used."""
        starts, options = check_pairs(starts, options, self.n_starts, self.n_options)
        n = len(starts)
        goal_obs = self.option_goals()[options]
        subgoal = self.subgoals[options]
        cells = [self.cells[starts]]
        dirs = [self._start_dirs(n)]
        actions = np.zeros((self.horizon, n), dtype=np.int64)
        reached = np.zeros((self.horizon, n), dtype=bool)
        ended = np.zeros((self.horizon, n), dtype=bool)
        length = np.full(n, self.horizon, dtype=np.int64)
        active = np.ones(n, dtype=bool)
        gx, gy = self.layout.goal_tile
        for t in range(self.horizon):
            c, d = cells[-1], dirs[-1]
            idx = np.flatnonzero(active)
            if len(idx) == 0:
                break
            a = actions[t]  # stays 0 for the pairs that have stopped
            a[idx] = act(self.observe(c[idx], d[idx]), goal_obs[idx])
            nc, nd = step_poses(self.layout.walls, c, d, a)
            nc = np.where(active[:, None], nc, c)
            nd = np.where(active, nd, d)
            reached[t] = active & np.all(nc == subgoal, axis=1)
            if self.cfg.keep_goal_tile:
                ended[t] = active & ~reached[t] & (nc[:, 0] == gx) & (nc[:, 1] == gy)
            stop = active & (reached[t] | ended[t])
            length[stop] = t + 1
            active &= ~stop
            cells.append(nc)
            dirs.append(nd)
        all_cells = np.stack(cells)
        all_dirs = np.stack(dirs)
        out = []
        for i in range(n):
            T = int(length[i])
            c, d = all_cells[: T + 1, i], all_dirs[: T + 1, i]
            out.append(
                OptionRollout(
                    start_index=int(starts[i]),
                    option=int(options[i]),
                    states=self.observe(c, d),
                    actions=actions[:T, i].copy(),
                    reached=reached[:T, i].copy(),
                    ended=ended[:T, i].copy(),
                    achieved=self.as_goals(c, d),
                    positions=c.astype(np.float64),
                )
            )
        return out


__all__ = ["ENCODINGS", "N_ACTIONS", "OBS_MODES", "Encoding", "FourRoomsConfig", "FourRoomsDomain", "ObsMode"]
