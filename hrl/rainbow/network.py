"""Rainbow's Q-network: an encoder, then dueling noisy streams that output a value distribution per action."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError
from grasp_affordance.learning.networks import Encoder
from hrl.rainbow.noisy import NoisyLinear


class DuelingDistributionalQ(nn.Module):
    """``p(z | s, a)`` on ``n_atoms`` support atoms: ``softmax_z(V(s, z) + A(s, a, z) − mean_a A(s, a, z))``.

    The encoder turns observations into features (an MLP for symbolic states, the Nature CNN for images); each
    stream is ``NoisyLinear → ReLU → NoisyLinear``.
    """

    def __init__(self, encoder: Encoder, n_actions: int, n_atoms: int, hidden: int, sigma0: float) -> None:
        super().__init__()
        if n_actions < 1 or n_atoms < 2 or hidden < 1:
            raise InputError(
                f"need n_actions >= 1, n_atoms >= 2, hidden >= 1; got {n_actions}, {n_atoms}, {hidden}"
            )
        self.encoder = encoder
        self.n_actions = n_actions
        self.n_atoms = n_atoms
        f = encoder.out_dim
        self.value = nn.Sequential(
            NoisyLinear(f, hidden, sigma0), nn.ReLU(), NoisyLinear(hidden, n_atoms, sigma0)
        )
        self.advantage = nn.Sequential(
            NoisyLinear(f, hidden, sigma0), nn.ReLU(), NoisyLinear(hidden, n_actions * n_atoms, sigma0)
        )

    def log_probs(self, obs: Tensor) -> Tensor:
        """``log p(z | s, a)``, ``(B, n_actions, n_atoms)``."""
        x = self.encoder(obs)
        v = self.value(x).view(-1, 1, self.n_atoms)
        a = self.advantage(x).view(-1, self.n_actions, self.n_atoms)
        return torch.log_softmax(v + a - a.mean(dim=1, keepdim=True), dim=2)

    def forward(self, obs: Tensor) -> Tensor:
        """``p(z | s, a)``, ``(B, n_actions, n_atoms)``."""
        return self.log_probs(obs).exp()


__all__ = ["DuelingDistributionalQ"]
