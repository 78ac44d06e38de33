"""One option's initiation set read from an IVF that several options share (the ``ivf`` learner of hrl)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.initiation.ivf import InitiationValueFunction
from grasp_affordance.learning.trajectory import Trajectory


class SharedIVF:
    """The option's set is the shared IVF's: ``V(s) (+ bonus) > T``. Feeding, training and saving the IVF belong
    to its owner (one goal-conditioned IVF for all options, like their policy), so this view does none of it."""

    def __init__(self, ivf: InitiationValueFunction) -> None:
        self.ivf = ivf

    def observe(self, trajectory: Trajectory) -> None:
        """Nothing: the owner gives every trajectory to the shared IVF once."""

    def update(self) -> dict[str, float]:
        """Nothing: the owner updates the shared IVF."""
        return {}

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        return self.ivf.probability(states)

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        return self.ivf.scores(states, starts)

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        return self.ivf.decide(states, starts)

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore: the owner saves the shared IVF once."""


__all__ = ["SharedIVF"]
