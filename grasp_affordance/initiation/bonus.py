"""Optimism bonuses (Section 3.3): states where the policy may improve are added to the initiation set."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.trajectory import Trajectory


class Bonus(Protocol):
    """An optimism bonus ``B(s) >= 0`` added to an initiation score."""

    def observe(self, trajectory: Trajectory) -> None:
        """Take in one execution of the option."""

    def __call__(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Bonus for each state, ``(N,)``."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""


class ValueEstimator(Protocol):
    """What the competence-progress bonus needs from an IVF: its online and target value estimates."""

    def value(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """Online estimate ``V_t(s)``, ``(N,)``."""

    def target_value(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """Target-network estimate, a slow average standing in for ``V_{t-K}(s)``, ``(N,)``."""


class CountBonus:
    """``B(key) = scale / sqrt(N(key) + offset)``, ``N`` the number of executions counted under ``key``.

    A key is a start index, or a grasp index when all IK solutions of a grasp share one count: ``key_of_start``
    maps a trajectory's ``start_index`` to its key (identity when ``None``). The authors' robot code used
    ``offset = 1``, so an unexecuted key gets the full ``scale``. With ``offset = 0`` (the paper's
    ``scale / sqrt(N)``) an unexecuted key would get an infinite bonus; ``N + offset`` is therefore raised to at
    least 1, so an unexecuted key gets ``scale`` (as if executed once) and scores stay finite for proportional
    start sampling. Trajectories with ``start_index < 0`` are not counted.
    """

    def __init__(
        self, scale: float, offset: float = 1.0, key_of_start: NDArray[np.int64] | None = None
    ) -> None:
        if not scale >= 0:
            raise InputError(f"count bonus scale must be >= 0, got {scale}")
        if not offset >= 0:
            raise InputError(
                f"count bonus offset must be >= 0 (0: paper's c/sqrt(N), 1: authors' c/sqrt(N+1)), got {offset}"
            )
        self.scale = scale
        self.offset = offset
        self.key_of_start = None if key_of_start is None else np.asarray(key_of_start, dtype=np.int64)
        self.counts: dict[int, int] = {}
        """Executions per key."""

    def key(self, start_index: int) -> int:
        """The count key of start ``start_index``."""
        if self.key_of_start is None:
            return start_index
        if not 0 <= start_index < len(self.key_of_start):
            raise InputError(
                f"start_index {start_index} outside key_of_start (length {len(self.key_of_start)})"
            )
        return int(self.key_of_start[start_index])

    def observe(self, trajectory: Trajectory) -> None:
        if trajectory.start_index < 0:
            return
        k = self.key(trajectory.start_index)
        self.counts[k] = self.counts.get(k, 0) + 1

    def __call__(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        if starts is None:
            raise InputError("the count bonus needs starts (N,): each state's index in the start set")
        starts = np.asarray(starts, dtype=np.int64)
        if starts.shape != (len(states),):
            raise InputError(f"starts must have shape ({len(states)},), got {starts.shape}")
        n = np.array([self.counts.get(self.key(int(s)), 0) for s in starts], dtype=np.float64)
        return self.scale / np.sqrt(np.maximum(n + self.offset, 1.0))

    def state_dict(self) -> dict[str, Any]:
        return {"counts": dict(self.counts)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counts = {int(k): int(v) for k, v in state["counts"].items()}


class CompetenceProgressBonus:
    """``B(s) = scale · |V_online(s) − V_target(s)|``: large where the IVF is still changing.

    The IVF's Polyak target network plays the role of "the IVF K steps ago" (τ = 5e-3 averages over roughly
    200 updates). Stateless: the IVF's own state is saved by the learner that owns it.
    """

    def __init__(self, ivf: ValueEstimator, scale: float = 1.0) -> None:
        if not scale >= 0:
            raise InputError(f"competence bonus scale must be >= 0, got {scale}")
        self.ivf = ivf
        self.scale = scale

    def observe(self, trajectory: Trajectory) -> None:
        """Nothing to count: the IVF itself learns from the trajectory."""

    def __call__(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        return self.scale * np.abs(self.ivf.value(states) - self.ivf.target_value(states))

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore (see the class docstring)."""


__all__ = ["Bonus", "CompetenceProgressBonus", "CountBonus", "ValueEstimator"]
