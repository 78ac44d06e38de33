"""The score and decision every probability-estimating learner shares: probability plus bonus, over a threshold."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.initiation.bonus import Bonus


class ThresholdedLearner(ABC):
    """``scores`` is ``probability + bonus`` and ``decide`` is ``scores > threshold``.

    Subclasses estimate the initiation probability (a classifier's output, an IVF's value) and say where their
    threshold comes from; they also set ``bonus``.
    """

    bonus: Bonus | None
    """Optimism added to the probability in ``scores`` and ``decide`` (``None``: none)."""

    @property
    @abstractmethod
    def threshold(self) -> float:
        """``decide`` is ``probability + bonus > threshold``."""

    @abstractmethod
    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """The initiation probability without any bonus, ``(N,)``."""

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Probability plus bonus, ``(N,)``."""
        p = self.probability(states)
        if self.bonus is not None:
            p = p + self.bonus(states, starts)
        return p

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """``probability + bonus > threshold``, ``(N,)``."""
        return self.scores(states, starts) > self.threshold


__all__ = ["ThresholdedLearner"]
