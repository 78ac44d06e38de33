"""Rainbow for the goal-conditioned option policy of the accuracy experiments."""

from hrl.rainbow.agent import Rainbow, RainbowConfig, default_encoder
from hrl.rainbow.network import DuelingDistributionalQ
from hrl.rainbow.noisy import NoisyLinear, noisy_layers, reset_all_noise
from hrl.rainbow.nstep import NStepTargets, nstep_targets
from hrl.rainbow.projection import project_distribution

__all__ = [
    "DuelingDistributionalQ",
    "NStepTargets",
    "NoisyLinear",
    "Rainbow",
    "RainbowConfig",
    "default_encoder",
    "noisy_layers",
    "nstep_targets",
    "project_distribution",
    "reset_all_noise",
]
