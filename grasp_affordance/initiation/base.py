"""The interface every initiation learner meets: the runner samples start states from ``scores``, and ranks
them by ``probability``."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning.trajectory import Trajectory


@runtime_checkable
class InitiationLearner(Protocol):
    """Learns where an option can start.

    ``states`` are batches of observations ``(N, *obs_shape)`` (a goal-conditioned option, as in ``hrl``, stacks
    its goal into the state); ``starts`` (``(N,)`` ints) are the states' indices in the runner's start set, for
    count-based bonuses (which map them to what they count: the start, or its grasp).
    """

    def observe(self, trajectory: Trajectory) -> None:
        """Take in one execution of the option (its outcome is ``trajectory.success``)."""

    def update(self) -> dict[str, float]:
        """Refit on what has been observed; return scalar metrics (losses) for logging."""

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """The learned initiation probability without any bonus, shape ``(N,)`` in ``[0, 1]`` (a gestation
        period, which admits every state meanwhile, does not change it)."""

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Initiation probability plus optimism bonus, shape ``(N,)``, non-negative."""

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """Membership of each state in the initiation set, shape ``(N,)``."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: networks, optimisers, buffers, counts."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""


__all__ = ["InitiationLearner"]
