"""Factorised Gaussian noisy linear layers (Fortunato et al., 2018), Rainbow's exploration."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError


def _scaled_noise(n: int, generator: torch.Generator | None, device: torch.device) -> Tensor:
    x = torch.randn(n, generator=generator, device=device)
    return x.sign() * x.abs().sqrt()


class NoisyLinear(nn.Module):
    """``y = (μ_W + σ_W ⊙ ε_W) x + μ_b + σ_b ⊙ ε_b`` with ``ε_W = f(ε_out) f(ε_in)ᵀ``, ``f(x) = sgn(x)√|x|``.

    In training mode the current noise is used; :meth:`reset_noise` draws new noise. In eval mode the layer is
    the deterministic mean ``μ_W x + μ_b``.
    """

    eps_in: Tensor
    eps_out: Tensor

    def __init__(self, in_features: int, out_features: int, sigma0: float = 0.5) -> None:
        super().__init__()
        if in_features < 1 or out_features < 1:
            raise InputError(f"NoisyLinear needs positive sizes, got {in_features} -> {out_features}")
        if not sigma0 >= 0:
            raise InputError(f"sigma0 must be >= 0, got {sigma0}")
        self.in_features = in_features
        self.out_features = out_features
        bound = 1.0 / math.sqrt(in_features)
        sigma = sigma0 / math.sqrt(in_features)
        self.weight_mu = nn.Parameter(torch.empty(out_features, in_features).uniform_(-bound, bound))
        self.weight_sigma = nn.Parameter(torch.full((out_features, in_features), sigma))
        self.bias_mu = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))
        self.bias_sigma = nn.Parameter(torch.full((out_features,), sigma))
        self.register_buffer("eps_in", torch.zeros(in_features))
        self.register_buffer("eps_out", torch.zeros(out_features))

    def reset_noise(self, generator: torch.Generator | None = None) -> None:
        """Draw new factorised noise (from ``generator`` when given)."""
        device = self.weight_mu.device
        self.eps_in.copy_(_scaled_noise(self.in_features, generator, device))
        self.eps_out.copy_(_scaled_noise(self.out_features, generator, device))

    def forward(self, x: Tensor) -> Tensor:
        if not self.training:
            return nn.functional.linear(x, self.weight_mu, self.bias_mu)
        weight = self.weight_mu + self.weight_sigma * torch.outer(self.eps_out, self.eps_in)
        bias = self.bias_mu + self.bias_sigma * self.eps_out
        return nn.functional.linear(x, weight, bias)


def noisy_layers(module: nn.Module) -> list[NoisyLinear]:
    """Every :class:`NoisyLinear` inside ``module``, in module order (the order noise is drawn in)."""
    return [m for m in module.modules() if isinstance(m, NoisyLinear)]


def reset_all_noise(layers: nn.Module | list[NoisyLinear], generator: torch.Generator | None = None) -> None:
    """Draw new noise in every :class:`NoisyLinear` inside a module, or in a list from :func:`noisy_layers`
    (which a caller drawing noise thousands of times keeps, rather than walking the module each time)."""
    for m in noisy_layers(layers) if isinstance(layers, nn.Module) else layers:
        m.reset_noise(generator)


__all__ = ["NoisyLinear", "noisy_layers", "reset_all_noise"]
