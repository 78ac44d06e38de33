"""FourRooms as the paper's 84×84 grayscale images, rendered once per agent pose and looked up afterwards.

Nothing in FourRooms moves but the agent, so the full-grid render (MiniGrid's ``RGBImgObsWrapper`` image, tile
8, with the view-cone highlight minigrid 3.x draws) depends on the agent's cell and direction only: a table of
``(height, width, 4)`` frames replaces rendering during rollouts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hrl.fourrooms.layout import FourRoomsLayout, make_minigrid_env

IMAGE_SIZE = 84
"""Side of the observation image [pixels]."""


def _axis_weights(n_in: int, n_out: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    # Pixel centres are aligned (half-pixel offsets), as OpenCV's INTER_LINEAR does.
    src = (np.arange(n_out) + 0.5) * (n_in / n_out) - 0.5
    src = np.clip(src, 0.0, n_in - 1.0)
    lo = np.floor(src).astype(np.int64)
    hi = np.minimum(lo + 1, n_in - 1)
    return lo, hi, src - lo


def resize_bilinear(image: NDArray[np.generic], height: int, width: int) -> NDArray[np.float64]:
    """Bilinear resize of ``(H, W[, C])`` to ``(height, width[, C])`` as floats."""
    img = np.asarray(image, dtype=np.float64)
    y0, y1, wy = _axis_weights(img.shape[0], height)
    x0, x1, wx = _axis_weights(img.shape[1], width)
    wy_ = wy.reshape((-1,) + (1,) * (img.ndim - 1))
    wx_ = wx.reshape((-1,) + (1,) * (img.ndim - 2))
    top = img[y0][:, x0] * (1 - wx_) + img[y0][:, x1] * wx_
    bottom = img[y1][:, x0] * (1 - wx_) + img[y1][:, x1] * wx_
    return np.asarray(top * (1 - wy_) + bottom * wy_)


def to_observation(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A full-grid RGB render ``(H, W, 3)`` as the observation ``(84, 84)``: bilinear resize, channel mean."""
    small = resize_bilinear(rgb, IMAGE_SIZE, IMAGE_SIZE).mean(axis=2)
    return np.clip(np.rint(small), 0, 255).astype(np.uint8)


def render_table(layout: FourRoomsLayout, keep_goal_tile: bool, tile_size: int = 8) -> NDArray[np.uint8]:
    """The observation of every agent pose, ``(height, width, 4, 84, 84)`` indexed ``[y, x, direction]``.

    Wall cells hold black images (the agent never stands there).
    """
    env = make_minigrid_env()
    env.reset(seed=layout.seed)  # type: ignore[attr-defined]
    if not keep_goal_tile:
        env.grid.set(*layout.goal_tile, None)  # type: ignore[attr-defined]
    table = np.zeros((layout.height, layout.width, 4, IMAGE_SIZE, IMAGE_SIZE), dtype=np.uint8)
    for x, y in layout.free_cells(keep_goal_tile=False):
        if keep_goal_tile and (int(x), int(y)) == layout.goal_tile:
            continue
        for d in range(4):
            env.agent_pos = (int(x), int(y))  # type: ignore[attr-defined]
            env.agent_dir = d  # type: ignore[attr-defined]
            frame = env.get_frame(highlight=True, tile_size=tile_size)  # type: ignore[attr-defined]
            table[y, x, d] = to_observation(frame)
    return table


__all__ = ["IMAGE_SIZE", "render_table", "resize_bilinear", "to_observation"]
