"""The interface every initiation learner meets: the runner samples start states from ``scores``, and ranks
them by ``probability``; and the score and decision every probability-estimating learner shares."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.bonus import Bonus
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


class ThresholdedLearner(ABC):
    """``scores`` is ``probability + bonus`` and ``decide`` is ``scores > threshold``.

    Subclasses estimate the initiation probability (a classifier's output, an IVF's value) of states
    ``(N, *obs_shape)`` and say where their threshold comes from; they also set ``bonus``.
    """

    obs_shape: tuple[int, ...]
    """The shape of one state."""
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

    def _checked(self, states: NDArray[Any]) -> NDArray[Any]:
        """``states`` as an array, which must be ``(N, *obs_shape)``."""
        states = np.asarray(states)
        if states.shape[1:] != self.obs_shape:
            raise InputError(f"states have shape {states.shape}, expected (N, *{self.obs_shape})")
        return states

    def _load_bonus_state(self, state: dict[str, Any], what: str) -> None:
        """Restore the bonus from ``state["bonus"]`` (``None`` where the saved learner had none); ``what``
        names the saved learner and this one in the error."""
        if (state["bonus"] is None) != (self.bonus is None):
            raise InputError(f"{what} disagree on whether there is an optimism bonus")
        if self.bonus is not None:
            self.bonus.load_state_dict(state["bonus"])


__all__ = ["InitiationLearner", "ThresholdedLearner"]
