"""One option of the skill chain: its place in the chain, its initiation classifier, its gestation count, and
the positive states that later options aim at."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.initiation import BinaryClassifier

GLOBAL = -1
"""``Option.index`` of the global option (initiation set: everywhere, no learner)."""


class Option:
    """A skill of the chain; the goal option has ``index`` 0 and no parent, option ``k`` aims at the region
    of option ``parent``, and the global option has index :data:`GLOBAL`.

    ``classifier`` is ``None`` for the global option and for IVF initiation (whose probability the chain
    reads from the shared IVF at the option's subgoals).
    """

    def __init__(
        self,
        index: int,
        parent: int | None,
        classifier: BinaryClassifier | None,
        gestation: int,
        max_positive_trajectories: int,
    ) -> None:
        self.index = index
        self.parent = parent
        """Index of the option whose pessimistic region this one ends in (``None``: the task goal)."""
        self.classifier = classifier
        self.gestation = gestation
        """Successes needed before the option's learned initiation set replaces "everywhere"."""
        self.successes = 0
        """Successful executions so far (the authors' ``num_goal_hits``; the global option's are those that
        reached the task goal)."""
        self.executions = 0
        """Executions so far."""
        self.positives: deque[NDArray[np.float32]] = deque(maxlen=max_positive_trajectories)
        """Per successful execution: its start and last states ``(K, D)``, the states its children aim at."""
        self.weight_goal: NDArray[np.float64] | None = None
        """``weighted``: the subgoal the Eq. 1 weights were last computed at (xy)."""

    @property
    def name(self) -> str:
        """``goal``, ``global`` or ``option<k>``."""
        return "global" if self.index == GLOBAL else "goal" if self.index == 0 else f"option{self.index}"

    @property
    def gestating(self) -> bool:
        """True while the option may start anywhere: fewer than ``gestation`` successes, or a classifier that
        has not been fitted yet (never the global option). The second condition is not the authors': an
        unfitted classifier admits nothing once a failure is recorded, so an option that matured before its
        first refit (too few examples for one batch) would never run, nor learn, again."""
        if self.index == GLOBAL:
            return False
        unfitted = self.classifier is not None and not self.classifier.fitted
        return self.successes < self.gestation or unfitted

    def positive_states(self) -> NDArray[np.float32]:
        """All kept positive states, ``(N, D)`` (``(0, 0)`` when there are none)."""
        if not self.positives:
            return np.zeros((0, 0), dtype=np.float32)
        return np.concatenate(list(self.positives))

    def state_dict(self) -> dict[str, Any]:
        """Counters, positives, the weighting goal and the classifier's state."""
        return {
            "index": self.index,
            "parent": self.parent,
            "successes": self.successes,
            "executions": self.executions,
            "positives": [p.copy() for p in self.positives],
            "weight_goal": self.weight_goal,
            "classifier": None if self.classifier is None else self.classifier.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the option must have been built with the same learner)."""
        self.successes = int(state["successes"])
        self.executions = int(state["executions"])
        self.positives.clear()
        self.positives.extend(np.asarray(p) for p in state["positives"])
        self.weight_goal = None if state["weight_goal"] is None else np.asarray(state["weight_goal"])
        if self.classifier is not None:
            self.classifier.load_state_dict(state["classifier"])


__all__ = ["GLOBAL", "Option"]
