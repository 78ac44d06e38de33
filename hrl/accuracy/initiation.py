"""The initiation sets of all options of a domain, built from ``grasp_affordance.initiation``'s learners.

One goal-conditioned IVF is shared by every option (its input is the state with the option's goal stacked
on), like the policy. Each option has its own learner behind its own gestation period:

* ``binary``: a classifier of outcomes (the baseline);
* ``ivf``: the shared IVF read at the option's goal, ``V(s, g_o) (+ bonus) > T``;
* ``weighted``: a classifier trained with Eq. 1 weights from the shared IVF.

The runner feeds the shared IVF (option and hindsight trajectories) and updates it once per sweep; the
per-option learners see their option's trajectories only.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import DTypeLike, NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import (
    ActionSpec,
    Gestation,
    InitiationLearner,
    InitiationValueFunction,
    LearnerConfig,
    Policy,
    StateView,
    make_learner,
    update_together,
)
from grasp_affordance.learning.trajectory import Trajectory
from grasp_affordance.vocabulary import check_one_of

Method = Literal["binary", "ivf", "weighted"]
METHODS: tuple[Method, ...] = ("binary", "ivf", "weighted")
Optimism = Literal["none", "competence"]
OPTIMISMS: tuple[Optimism, ...] = ("none", "competence")


class OptionInitiationSets:
    """Per-option initiation learners (each in a gestation period) plus the shared IVF they may read.

    States passed in are goal-stacked inputs ``(N, *input_shape)`` for the option concerned.
    """

    def __init__(
        self,
        method: str,
        optimism: str,
        n_options: int,
        input_shape: tuple[int, ...],
        n_actions: int,
        policy: Policy,
        cfg: LearnerConfig,
        classifier_view: StateView,
        seed: int = 0,
        input_dtype: DTypeLike = np.float32,
    ) -> None:
        check_one_of("method", method, METHODS)
        check_one_of("optimism", optimism, OPTIMISMS)
        if method == "binary" and optimism == "competence":
            raise InputError("competence progress needs an IVF: use it with 'ivf' or 'weighted'")
        if n_options < 1:
            raise InputError(f"n_options must be >= 1, got {n_options}")
        self.input_shape = tuple(input_shape)
        self.ivf: InitiationValueFunction | None = None
        """The IVF shared by all options (``None`` for the binary method)."""
        if method != "binary":
            self.ivf = InitiationValueFunction(
                self.input_shape,
                ActionSpec(n_actions, discrete=True),
                policy,
                cfg.ivf,
                seed + 1000,
                obs_dtype=input_dtype,
            )
        self.learners: list[InitiationLearner] = [
            make_learner(
                method,
                optimism,
                self.input_shape,
                seed=seed + o,
                cfg=cfg,
                classifier_view=classifier_view,
                shared_ivf=self.ivf,
            )
            for o in range(n_options)
        ]
        """One learner per option."""

    def decide(self, option: int, states: NDArray[Any]) -> NDArray[np.bool_]:
        """Membership of each state in the option's initiation set, ``(N,)``."""
        return self.learners[option].decide(states)

    def scores(self, option: int, states: NDArray[Any]) -> NDArray[np.float64]:
        """The option learner's score (probability or value, plus bonus; 1 while gestating), ``(N,)``."""
        return self.learners[option].scores(states)

    def values(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """The shared IVF's ``V`` at goal-stacked states ``(N,)``; NaN for the binary method."""
        if self.ivf is None:
            return np.full(len(states), np.nan)
        return self.ivf.value(states)

    def gestating(self, option: int) -> bool:
        """True while the option is in its gestation period."""
        learner = self.learners[option]
        return isinstance(learner, Gestation) and learner.gestating

    def observe(self, option: int, trajectory: Trajectory, hindsight: Trajectory | None) -> None:
        """An execution the initiation set allowed: the option's learner and the shared IVF take it in."""
        self.learners[option].observe(trajectory)
        if self.ivf is not None:
            self.ivf.observe(trajectory)
            if hindsight is not None:
                self.ivf.observe(hindsight)

    def update(self) -> dict[str, float]:
        """Update the shared IVF, then every option's learner (the classifiers' refits as one batched product);
        returns IVF metrics and per-option means."""
        metrics: dict[str, float] = {} if self.ivf is None else self.ivf.update()
        per_option = update_together(self.learners)
        for key in sorted({k for m in per_option for k in m}):
            values = [m[key] for m in per_option if key in m]
            metrics[key] = float(np.mean(values))
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """The shared IVF and every option learner."""
        return {
            "ivf": None if self.ivf is None else self.ivf.state_dict(),
            "learners": [learner.state_dict() for learner in self.learners],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        if (state["ivf"] is None) != (self.ivf is None) or len(state["learners"]) != len(self.learners):
            raise InputError("initiation state does not match this method and number of options")
        if self.ivf is not None:
            self.ivf.load_state_dict(state["ivf"])
        for learner, s in zip(self.learners, state["learners"], strict=True):
            learner.load_state_dict(s)


__all__ = ["METHODS", "OPTIMISMS", "Method", "Optimism", "OptionInitiationSets"]
