"""Layer 4, learning: TD3, replay buffers, network building blocks and the trajectory record (numpy + torch only)."""

from grasp_affordance.learning.adam import adam_step, make_adam
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.mlp_pass import MLPPass
from grasp_affordance.learning.networks import (
    ENCODER_KINDS,
    Actor,
    CriticEnsemble,
    Encoder,
    EncoderConfig,
    EncoderKind,
    FlattenEncoder,
    MLPEncoder,
    NatureCNNEncoder,
    StackedMLP,
    as_tensor,
    free_cores,
    make_encoder,
    mlp,
    seeded_torch,
    set_torch_threads,
)
from grasp_affordance.learning.prioritized import PrioritizedConfig, PrioritizedReplayBuffer, SumTree
from grasp_affordance.learning.replay import Batch, ReplayBuffer
from grasp_affordance.learning.schedule import UpdateSchedule
from grasp_affordance.learning.td3 import TD3, TD3Config
from grasp_affordance.learning.trajectory import Trajectory

__all__ = [
    "ENCODER_KINDS",
    "TD3",
    "Actor",
    "Batch",
    "CriticEnsemble",
    "Encoder",
    "EncoderConfig",
    "EncoderKind",
    "FlattenEncoder",
    "MLPEncoder",
    "MLPPass",
    "NatureCNNEncoder",
    "PrioritizedConfig",
    "PrioritizedReplayBuffer",
    "ReplayBuffer",
    "StackedMLP",
    "SumTree",
    "TD3Config",
    "Trajectory",
    "UpdateSchedule",
    "adam_step",
    "as_tensor",
    "flatten_parameters",
    "free_cores",
    "make_adam",
    "make_encoder",
    "mlp",
    "seeded_torch",
    "set_torch_threads",
]
