"""The ``random`` baseline: the option may start anywhere, every start is equally likely."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning.trajectory import Trajectory


class UniformInitiation:
    """Initiation set true everywhere with score 1 (the paper's *Random* baseline)."""

    def __init__(self) -> None:
        self.n_observed = 0
        """Trajectories observed (reported as a metric; nothing is learned from them)."""

    def observe(self, trajectory: Trajectory) -> None:
        self.n_observed += 1

    def update(self) -> dict[str, float]:
        return {"observed": float(self.n_observed)}

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        return np.ones(len(states))

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        return np.ones(len(states))

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        return np.ones(len(states), dtype=bool)

    def state_dict(self) -> dict[str, Any]:
        return {"n_observed": self.n_observed}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.n_observed = int(state["n_observed"])


__all__ = ["UniformInitiation"]
