"""``Snapshot``: the chain after one DSC episode, as the views read it from ``RUN/episodes/ep_*.npz``.

The file is a compressed ``.npz`` with one array per field of the record but ``episode`` (the file's name
holds it), named as the field: the format ``DSCExperiment.snapshot`` has written from the start, so the
snapshots of every run load.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class Snapshot:
    """One episode's path and executions and every option's region after it (``E`` executions, ``K`` options,
    ``M`` grid points, ``S`` candidate subgoals; xy in the maze's gym frame [m])."""

    episode: int
    """The training episode it was taken after (not stored in the file: its name holds it)."""
    path_xy: NDArray[np.float64]
    """The agent's xy along the episode ``(T + 1, 2)`` (``(0, 2)`` without executions)."""
    execution_option: NDArray[np.int64]
    """Option of each execution ``(E,)`` (−1 for the global option)."""
    execution_goal_xy: NDArray[np.float64]
    """Subgoal each execution pursued ``(E, 2)``."""
    execution_success: NDArray[np.bool_]
    """Whether each execution reached its subgoal ``(E,)``."""
    execution_bounds: NDArray[np.int64]
    """``(E + 1,)``: execution ``i`` moved the agent from ``path_xy[b[i]]`` to ``path_xy[b[i + 1]]``."""
    grid_xy: NDArray[np.float64]
    """The grid over free space the regions are measured on ``(M, 2)``."""
    probability: NDArray[np.float64]
    """Each option's learned initiation probability at the grid points ``(K, M)``."""
    gestating: NDArray[np.bool_]
    """Whether each option is still gestating ``(K,)``."""
    parent: NDArray[np.int64]
    """The option each option's subgoals lie in ``(K,)`` (−1: the task goal)."""
    subgoal_xy: NDArray[np.float64]
    """Every option's candidate subgoals ``(S, 2)``."""
    subgoal_option: NDArray[np.int64]
    """The option each candidate subgoal is for ``(S,)``."""
    thresholds: NDArray[np.float64]
    """The optimistic and the pessimistic initiation thresholds ``(2,)``."""
    goal_xy: NDArray[np.float64]
    """The task goal ``(2,)``."""
    true_start_xy: NDArray[np.float64]
    """The true start ``(2,)``."""

    @classmethod
    def from_arrays(cls, episode: int, arrays: Mapping[str, Any]) -> Snapshot:
        """The snapshot of ``episode`` from its named arrays (what ``DSCExperiment.snapshot`` returns); a
        ``KeyError`` names a missing one."""

        def array(key: str, dtype: type[np.generic]) -> NDArray[Any]:
            return np.asarray(arrays[key], dtype=dtype)

        return cls(
            episode=int(episode),
            path_xy=array("path_xy", np.float64).reshape(-1, 2),
            execution_option=array("execution_option", np.int64),
            execution_goal_xy=array("execution_goal_xy", np.float64).reshape(-1, 2),
            execution_success=array("execution_success", np.bool_),
            execution_bounds=array("execution_bounds", np.int64),
            grid_xy=array("grid_xy", np.float64).reshape(-1, 2),
            probability=array("probability", np.float64),
            gestating=array("gestating", np.bool_),
            parent=array("parent", np.int64),
            subgoal_xy=array("subgoal_xy", np.float64).reshape(-1, 2),
            subgoal_option=array("subgoal_option", np.int64),
            thresholds=array("thresholds", np.float64),
            goal_xy=array("goal_xy", np.float64),
            true_start_xy=array("true_start_xy", np.float64),
        )

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The named arrays the file holds: every field but ``episode``."""
        return {name: getattr(self, name) for name in ARRAY_NAMES}

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the snapshot to ``path`` (a compressed ``.npz``, atomically) and return its path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(target) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, allow_pickle=False, **self.arrays())
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str], episode: int) -> Snapshot:
        """The snapshot of ``episode`` at ``path``; ``InputError`` when the file is unreadable or lacks an
        array (arrays it has besides are passed over)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k]) for k in data.files}
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise InputError(f"snapshot {str(path)!r} is not a readable .npz file ({exc})") from None
        missing = [k for k in ARRAY_NAMES if k not in arrays]
        if missing:
            raise InputError(
                f"snapshot {str(path)!r} lacks {', '.join(missing)}; it needs every array of "
                "DSCExperiment.snapshot (re-run the episode with this version)"
            )
        return cls.from_arrays(episode, arrays)

    @property
    def n_options(self) -> int:
        """Options of the chain after the episode."""
        return int(self.probability.shape[0])

    def segments(self) -> list[NDArray[np.float64]]:
        """The path of each execution ``(T_i + 1, 2)`` [m]: consecutive ones share their end/start point."""
        b = self.execution_bounds
        return [self.path_xy[b[i] : b[i + 1] + 1] for i in range(len(b) - 1)]

    def grid_spacing(self, fallback: float) -> float:
        """The grid's spacing [m] (the smallest step between its x or y values); ``fallback`` for a grid of
        one point per row and column."""
        steps = np.concatenate([np.diff(np.unique(np.round(self.grid_xy[:, a], 6))) for a in (0, 1)])
        positive = steps[steps > 1e-6]
        return float(positive.min()) if len(positive) else fallback


ARRAY_NAMES = tuple(f.name for f in fields(Snapshot) if f.name != "episode")
"""Names of the arrays a snapshot file holds."""


__all__ = ["ARRAY_NAMES", "Snapshot"]
