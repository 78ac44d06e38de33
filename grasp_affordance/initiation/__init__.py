"""Layer 4, initiation: learners of where an option can start (numpy + torch only)."""

from grasp_affordance.initiation.base import InitiationLearner
from grasp_affordance.initiation.bonus import Bonus, CompetenceProgressBonus, CountBonus, ValueEstimator
from grasp_affordance.initiation.classifier import (
    BinaryClassifier,
    ClassifierConfig,
    ExampleStates,
    StateView,
)
from grasp_affordance.initiation.factory import (
    COUNT_BONUS_SCALES,
    LEARNER_NAMES,
    OPTIMISM_NAMES,
    LearnerConfig,
    LearnerName,
    OptimismName,
    check_learner,
    make_learner,
    valid_learner,
)
from grasp_affordance.initiation.gestation import Gestation
from grasp_affordance.initiation.ivf import (
    ActionSpec,
    InitiationValueFunction,
    IVFConfig,
    Policy,
)
from grasp_affordance.initiation.sampling import SAMPLER_NAMES, SamplerName, sample_start
from grasp_affordance.initiation.scored import ThresholdedLearner
from grasp_affordance.initiation.shared_ivf import SharedIVF
from grasp_affordance.initiation.uniform import UniformInitiation
from grasp_affordance.initiation.weighted import WeightedClassifier, WeightedConfig, eq1_weights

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
    "sample_start",
    "valid_learner",
]
