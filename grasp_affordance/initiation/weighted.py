"""The IVF-weighted initiation classifier of Eq. 1 (the ``weighted`` learner).

It is the binary classifier with every example weighted by how much the current IVF still believes its label:
``w = Y·V(s) + (1 − Y)(1 − V(s))``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.bonus import Bonus
from grasp_affordance.initiation.classifier import BinaryClassifier, ClassifierConfig, RefitPlan, StateView
from grasp_affordance.initiation.ivf import InitiationValueFunction
from grasp_affordance.learning.trajectory import Trajectory


@dataclass(frozen=True)
class WeightedConfig:
    """What the weighted classifier adds to the binary one."""

    improvement_prior: bool = False
    """Positives always get weight 1 (Sec. 3.2). Table 2 has it off for robosuite and on for DSC; the accuracy
    experiments ran the two-sided Eq. 1 (their flag had no effect), and so does ``hrl.accuracy``."""


def eq1_weights(
    labels: NDArray[np.bool_], values: NDArray[np.floating[Any]], improvement_prior: bool = False
) -> NDArray[np.float64]:
    """Eq. 1: ``w = Y·V(s) + (1 − Y)(1 − V(s))``; with the improvement prior positives get ``w = 1``."""
    y = np.asarray(labels, dtype=bool)
    v = np.asarray(values, dtype=np.float64)
    if y.shape != v.shape:
        raise InputError(f"labels {y.shape} and values {v.shape} must have the same shape")
    positive = np.ones_like(v) if improvement_prior else v
    return np.where(y, positive, 1.0 - v)


class WeightedClassifier(BinaryClassifier):
    """The classifier trained with Eq. 1 weights from an IVF it owns (the ``weighted`` learner).

    Every trajectory also goes to the IVF; ``update`` first trains the IVF, then recomputes the weights of all
    kept examples from it and refits. With ``owns_ivf=False`` the IVF is shared (e.g. one IVF for
    all options) and trained, saved and restored by its owner instead. ``weight_bonus`` (e.g. competence
    progress) is added to ``V`` before the weights are computed, clipped to ``[0, 1]``; ``bonus`` is added to the
    decision score as for the binary one. ``values`` replaces ``ivf.value`` as the source of ``V`` at the
    example states, e.g. a goal-conditioned IVF read at one goal (deep skill chaining).
    """

    def __init__(
        self,
        obs_shape: tuple[int, ...],
        ivf: InitiationValueFunction,
        cfg: ClassifierConfig | None = None,
        weighted: WeightedConfig | None = None,
        seed: int = 0,
        *,
        bonus: Bonus | None = None,
        weight_bonus: Bonus | None = None,
        view: StateView | None = None,
        device: torch.device | str = "cpu",
        owns_ivf: bool = True,
        values: Callable[[NDArray[Any]], NDArray[np.float64]] | None = None,
    ) -> None:
        super().__init__(obs_shape, cfg, seed, bonus=bonus, view=view, device=device)
        self.ivf = ivf
        """The IVF whose values weight the examples."""
        self.owns_ivf = owns_ivf
        """True when this learner trains the IVF on its trajectories and keeps its state."""
        self.weighted = weighted or WeightedConfig()
        self.weight_bonus = weight_bonus
        self.values = values or ivf.value
        """``V`` at example states ``(N, *obs_shape) -> (N,)``."""

    def observe(self, trajectory: Trajectory) -> None:
        if self.owns_ivf:
            self.ivf.observe(trajectory)
        super().observe(trajectory)

    def example_weights(self, states: NDArray[Any], labels: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Eq. 1 weights from the current IVF (plus ``weight_bonus``) at each example state."""
        v = self.values(states)
        if self.weight_bonus is not None:
            v = v + self.weight_bonus(states)
        return eq1_weights(labels, np.clip(v, 0.0, 1.0), self.weighted.improvement_prior)

    def plan_refit(self) -> RefitPlan | dict[str, float]:
        """Train the IVF first where this learner owns it (its metrics lead the refit's), then draw the refit
        with weights from it."""
        before = self.ivf.update() if self.owns_ivf else {}
        plan = super().plan_refit()
        if isinstance(plan, dict):
            return before | plan
        return replace(plan, metrics=before | plan.metrics)

    def state_dict(self) -> dict[str, Any]:
        return {"classifier": super().state_dict(), "ivf": self.ivf.state_dict() if self.owns_ivf else None}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if (state["ivf"] is None) == self.owns_ivf:
            raise InputError("weighted-classifier state and this learner disagree on who owns the IVF")
        super().load_state_dict(state["classifier"])
        if self.owns_ivf:
            self.ivf.load_state_dict(state["ivf"])


__all__ = ["WeightedClassifier", "WeightedConfig", "eq1_weights"]
