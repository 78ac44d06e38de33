"""Learners that admit every state: the ``random`` baseline, and the gestation period (Konidaris & Barto, 2009)
in which a young option may start anywhere."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.base import InitiationLearner
from grasp_affordance.learning.trajectory import Trajectory


class UniformInitiation:
    """Initiation set true everywhere with score 1 (the paper's *Random* baseline): every start is equally
    likely."""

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


class Gestation:
    """Wraps a learner: until ``period`` successful executions have been observed, every state is in the
    initiation set with score 1. The wrapped learner observes and updates all along, so it is ready when the
    period ends; ``probability`` is always the wrapped learner's own estimate.
    """

    def __init__(self, learner: InitiationLearner, period: int = 5) -> None:
        if period < 0:
            raise InputError(f"gestation period must be >= 0, got {period}")
        self.learner = learner
        """The learner that takes over after gestation."""
        self.period = period
        self.successes = 0
        """Successful executions observed so far."""

    @property
    def gestating(self) -> bool:
        """True while fewer than ``period`` successes have been observed."""
        return self.successes < self.period

    def observe(self, trajectory: Trajectory) -> None:
        self.successes += int(trajectory.success)
        self.learner.observe(trajectory)

    def update(self) -> dict[str, float]:
        return self.tagged(self.learner.update())

    def tagged(self, metrics: dict[str, float]) -> dict[str, float]:
        """The wrapped learner's update ``metrics`` with whether the period still runs (``gestating``)."""
        return {**metrics, "gestating": float(self.gestating)}

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """What the wrapped learner has learned so far (gestation changes the decisions, not the estimate)."""
        return self.learner.probability(states)

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        if self.gestating:
            return np.ones(len(states))
        return self.learner.scores(states, starts)

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        if self.gestating:
            return np.ones(len(states), dtype=bool)
        return self.learner.decide(states, starts)

    def state_dict(self) -> dict[str, Any]:
        return {"successes": self.successes, "learner": self.learner.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.successes = int(state["successes"])
        self.learner.load_state_dict(state["learner"])


__all__ = ["Gestation", "UniformInitiation"]
