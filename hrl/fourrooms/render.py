"""FourRooms as the paper's 84×84 grayscale images, rendered once per agent pose and looked up afterwards.

Nothing in FourRooms moves but the agent, so the full-grid render (MiniGrid's ``RGBImgObsWrapper`` image, tile
8, with the view-cone highlight minigrid 3.x draws) depends on the agent's cell and direction only: a cache of
``(height, width, 4)`` frames replaces rendering during rollouts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hrl.fourrooms.layout import FourRoomsLayout, make_minigrid_env

IMAGE_SIZE = 84
"""Side of the observation image [pixels]."""


def resize_bilinear(image: NDArray[np.generic], height: int, width: int) -> NDArray[np.float64]:
    """Bilinear resize of ``(H, W[, C])`` to ``(height, width[, C])`` as floats (OpenCV's ``INTER_LINEAR``:
    pixel centres aligned, edges replicated)."""
    import cv2  # robosuite's dependency already; imported here so that symbolic FourRooms runs never load it

    # On floats OpenCV interpolates exactly; on uint8 it would round its weights to 11 bits.
    img = np.asarray(image, dtype=np.float64)
    return np.asarray(cv2.resize(img, (width, height), interpolation=cv2.INTER_LINEAR), dtype=np.float64)


def to_observation(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A full-grid RGB render ``(H, W, 3)`` as the observation ``(84, 84)``: bilinear resize, channel mean."""
    small = resize_bilinear(rgb, IMAGE_SIZE, IMAGE_SIZE).mean(axis=2)
    return np.clip(np.rint(small), 0, 255).astype(np.uint8)


class PoseImages:
    """The observation of agent poses, each rendered by MiniGrid the first time it is asked for, then cached."""

    def __init__(self, layout: FourRoomsLayout, keep_goal_tile: bool, tile_size: int = 8) -> None:
        self.layout = layout
        self.keep_goal_tile = keep_goal_tile
        self.tile_size = tile_size
        self.table = np.zeros((layout.height, layout.width, 4, IMAGE_SIZE, IMAGE_SIZE), dtype=np.uint8)
        """Rendered images, ``(height, width, 4, 84, 84)`` indexed ``[y, x, direction]``."""
        self.rendered = np.zeros((layout.height, layout.width, 4), dtype=bool)
        """Which poses of ``table`` are filled."""
        self._env: object | None = None

    def _render(self, x: int, y: int, d: int) -> None:
        if self._env is None:
            env = make_minigrid_env()
            env.reset(seed=self.layout.seed)  # type: ignore[attr-defined]
            if not self.keep_goal_tile:
                env.grid.set(*self.layout.goal_tile, None)  # type: ignore[attr-defined]
            self._env = env
        env = self._env
        env.agent_pos = (x, y)  # type: ignore[attr-defined]
        env.agent_dir = d  # type: ignore[attr-defined]
        frame = env.get_frame(highlight=True, tile_size=self.tile_size)  # type: ignore[attr-defined]
        self.table[y, x, d] = to_observation(frame)
        self.rendered[y, x, d] = True

    def __call__(self, cells: NDArray[np.int64], dirs: NDArray[np.int64]) -> NDArray[np.uint8]:
        """Images of agents at ``cells`` ``(B, 2)`` ``(x, y)`` facing ``dirs`` ``(B,)``: ``(B, 84, 84)``."""
        missing = ~self.rendered[cells[:, 1], cells[:, 0], dirs]
        if missing.any():
            poses = np.unique(np.stack([cells[missing, 0], cells[missing, 1], dirs[missing]], axis=1), axis=0)
            for x, y, d in poses:
                self._render(int(x), int(y), int(d))
        return self.table[cells[:, 1], cells[:, 0], dirs]


__all__ = ["IMAGE_SIZE", "PoseImages", "resize_bilinear", "to_observation"]
