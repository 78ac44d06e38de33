"""Shortest paths in FourRooms over agent poses (cell and direction): the ground truth of the initiation sets."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from hrl.fourrooms.domain import FORWARD, LEFT, RIGHT, step_poses
from hrl.fourrooms.layout import FourRoomsLayout


def distances_to(layout: FourRoomsLayout, goal: tuple[int, int]) -> NDArray[np.int64]:
    """Fewest actions from every pose to the goal cell (any direction), ``(height, width, 4)``; -1 unreachable."""
    dist = np.full((layout.height, layout.width, 4), -1, dtype=np.int64)
    poses = [(int(x), int(y), d) for y, x in np.argwhere(~layout.walls) for d in range(4)]
    # Forward BFS from every pose would repeat work: build the reverse graph once and search back from the goal.
    parents: dict[tuple[int, int, int], list[tuple[int, int, int]]] = {p: [] for p in poses}
    cells = np.array([[p[0], p[1]] for p in poses], dtype=np.int64)
    dirs = np.array([p[2] for p in poses], dtype=np.int64)
    for a in (LEFT, RIGHT, FORWARD):
        nc, nd = step_poses(layout.walls, cells, dirs, np.full(len(poses), a, dtype=np.int64))
        for p, (x, y), d in zip(poses, nc, nd, strict=True):
            parents[(int(x), int(y), int(d))].append(p)
    dist[goal[1], goal[0]] = 0
    queue = deque((goal[0], goal[1], d) for d in range(4))
    while queue:
        x, y, d = queue.popleft()
        for px, py, pd in parents[(x, y, d)]:
            if dist[py, px, pd] < 0:
                dist[py, px, pd] = dist[y, x, d] + 1
                queue.append((px, py, pd))
    return dist


def shortest_path_actions(
    layout: FourRoomsLayout, dist: NDArray[np.int64], cells: NDArray[np.int64], dirs: NDArray[np.int64]
) -> NDArray[np.int64]:
    """For each pose ``(B, 2)``, ``(B,)`` an action that lowers the distance ``dist`` by one (greedy BFS policy)."""
    best = np.full(len(cells), FORWARD, dtype=np.int64)
    best_d = np.full(len(cells), np.iinfo(np.int64).max)
    for a in (FORWARD, LEFT, RIGHT):
        nc, nd = step_poses(layout.walls, cells, dirs, np.full(len(cells), a, dtype=np.int64))
        d = dist[nc[:, 1], nc[:, 0], nd]
        d = np.where(d < 0, np.iinfo(np.int64).max, d)
        better = d < best_d
        best[better], best_d[better] = a, d[better]
    return best


__all__ = ["distances_to", "shortest_path_actions"]
