"""Layer 4, initiation: learners of where an option can start (numpy + torch only)."""

from grasp_affordance.initiation.base import InitiationLearner, ThresholdedLearner
from grasp_affordance.initiation.bonus import Bonus, CompetenceProgressBonus, CountBonus, ValueEstimator
from grasp_affordance.initiation.classifier import (
    BinaryClassifier,
    ClassifierConfig,
    ExampleStates,
    StateView,
)
from grasp_affordance.initiation.factory import COUNT_BONUS_SCALES, LearnerConfig, make_learner
from grasp_affordance.initiation.gestation import Gestation, UniformInitiation
from grasp_affordance.initiation.ivf import ActionSpec, InitiationValueFunction, IVFConfig, Policy, SharedIVF
from grasp_affordance.initiation.joint_refit import refit_together, update_together
from grasp_affordance.initiation.sampling import SAMPLER_NAMES, SamplerName, sample_start
from grasp_affordance.initiation.weighted import WeightedClassifier, WeightedConfig, eq1_weights
from grasp_affordance.vocabulary import (
    LEARNER_NAMES,
    OPTIMISM_NAMES,
    LearnerName,
    OptimismName,
    check_learner,
    valid_learner,
)

__all__ = [
    "COUNT_BONUS_SCALES",
    "LEARNER_NAMES",
    "OPTIMISM_NAMES",
    "SAMPLER_NAMES",
    "ActionSpec",
    "BinaryClassifier",
    "Bonus",
    "ClassifierConfig",
    "CompetenceProgressBonus",
    "CountBonus",
    "ExampleStates",
    "Gestation",
    "IVFConfig",
    "InitiationLearner",
    "InitiationValueFunction",
    "LearnerConfig",
    "LearnerName",
    "OptimismName",
    "Policy",
    "SamplerName",
    "SharedIVF",
    "StateView",
    "ThresholdedLearner",
    "UniformInitiation",
    "ValueEstimator",
    "WeightedClassifier",
    "WeightedConfig",
    "check_learner",
    "eq1_weights",
    "make_learner",
    "refit_together",
    "sample_start",
    "update_together",
    "valid_learner",
]
