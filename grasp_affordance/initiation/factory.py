"""Build an initiation learner by name: ``random``, ``binary``, ``ivf`` or ``weighted``, with optional optimism."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.base import InitiationLearner
from grasp_affordance.initiation.bonus import CompetenceProgressBonus, CountBonus
from grasp_affordance.initiation.classifier import BinaryClassifier, ClassifierConfig, StateView
from grasp_affordance.initiation.gestation import Gestation, UniformInitiation
from grasp_affordance.initiation.ivf import ActionSpec, InitiationValueFunction, IVFConfig, Policy, SharedIVF
from grasp_affordance.initiation.weighted import WeightedClassifier, WeightedConfig
from grasp_affordance.vocabulary import check_learner

COUNT_BONUS_SCALES: dict[str, float] = {"binary": 0.1, "ivf": 0.5, "weighted": 0.5}
"""Table 3: count-bonus scales of the robosuite runs."""


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of every learner kind; ``make_learner`` uses the parts its learner needs."""

    classifier: ClassifierConfig = field(default_factory=ClassifierConfig)
    """Settings of the ``binary`` and ``weighted`` classifiers."""
    ivf: IVFConfig = field(default_factory=IVFConfig)
    """Settings of the IVF (the ``ivf`` learner, or the weight source of ``weighted``)."""
    weighted: WeightedConfig = field(default_factory=WeightedConfig)
    """What the ``weighted`` classifier adds."""
    gestation_period: int = 5
    """Successes before the learner's decisions are used (0: none); not applied to ``random``."""
    bonus_scale: float | None = None
    """Optimism scale ``c``; ``None`` is Table 3's for the count bonus and 1 for competence progress."""
    count_offset: float = 1.0
    """Count bonus ``c / sqrt(N + offset)``: 1 as the authors' code, 0 as the paper's formula."""

    def __post_init__(self) -> None:
        if self.gestation_period < 0:
            raise InputError(f"gestation_period must be >= 0, got {self.gestation_period}")
        if self.bonus_scale is not None and not self.bonus_scale >= 0:
            raise InputError(f"bonus_scale must be >= 0 or None, got {self.bonus_scale}")
        if not self.count_offset >= 0:
            raise InputError(f"count_offset must be >= 0, got {self.count_offset}")


def make_learner(
    name: str,
    optimism: str,
    obs_shape: tuple[int, ...],
    policy: Policy | None = None,
    *,
    action: ActionSpec | None = None,
    seed: int = 0,
    cfg: LearnerConfig | None = None,
    count_keys: NDArray[np.int64] | None = None,
    classifier_view: StateView | None = None,
    obs_dtype: DTypeLike = np.float32,
    device: torch.device | str = "cpu",
    shared_ivf: InitiationValueFunction | None = None,
    values: Callable[[NDArray[Any]], NDArray[np.float64]] | None = None,
) -> InitiationLearner:
    """The learner ``name`` with optimism ``optimism``, wrapped in a gestation period unless it is ``random``
    or ``cfg.gestation_period`` is 0.

    ``ivf`` and ``weighted`` need an IVF: their own, built here from ``policy`` and ``action`` (seeded
    ``seed + 1``), or ``shared_ivf``, one IVF that several options read and its owner feeds, trains and saves
    (hrl's options; ``ivf`` then returns a :class:`SharedIVF` view). ``values`` replaces the IVF's ``value`` as
    the source of the weighted classifier's ``V`` (e.g. a goal-conditioned IVF read at one goal).
    ``count_keys`` maps start indices to count keys (e.g. grasp indices) for the count bonus.
    ``classifier_view`` selects what the classifier sees. With ``weighted``, the count bonus is added to the
    decision score; competence progress enters through the Eq. 1 weights only, as in the authors' code.
    """
    check_learner(name, optimism)
    cfg = cfg or LearnerConfig()
    if name == "random":
        return UniformInitiation()
    if shared_ivf is not None and name == "ivf" and optimism == "count":
        raise InputError("a shared IVF takes no per-option count bonus: use optimism 'none' or 'competence'")

    scale = cfg.bonus_scale
    if scale is None:
        scale = COUNT_BONUS_SCALES[name] if optimism == "count" else 1.0
    count = CountBonus(scale, cfg.count_offset, count_keys) if optimism == "count" else None

    learner: InitiationLearner
    if name == "binary":
        learner = BinaryClassifier(
            obs_shape, cfg.classifier, seed, bonus=count, view=classifier_view, device=device
        )
    else:
        ivf = shared_ivf
        if ivf is None:
            if policy is None or action is None:
                raise InputError(
                    f"the {name!r} learner evaluates a policy: pass policy and action, or shared_ivf"
                )
            ivf = InitiationValueFunction(
                obs_shape, action, policy, cfg.ivf, seed + 1, obs_dtype=obs_dtype, device=device
            )
        competence = CompetenceProgressBonus(ivf, scale) if optimism == "competence" else None
        if name == "ivf":
            ivf.bonus = competence or count
            learner = ivf if shared_ivf is None else SharedIVF(ivf)
        else:
            learner = WeightedClassifier(
                obs_shape,
                ivf,
                cfg.classifier,
                cfg.weighted,
                seed,
                bonus=count,
                weight_bonus=competence,
                view=classifier_view,
                device=device,
                owns_ivf=shared_ivf is None,
                values=values,
            )
    return Gestation(learner, cfg.gestation_period) if cfg.gestation_period > 0 else learner


__all__ = ["COUNT_BONUS_SCALES", "LearnerConfig", "make_learner"]
