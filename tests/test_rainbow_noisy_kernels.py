"""The compiled noisy-weight loops against the noisy layer's own torch expressions, bit for bit."""

from __future__ import annotations

import torch

from hrl.rainbow.noisy_kernels import compose_noisy, scale_by_noise


def test_weights_and_sigma_gradients_match_torch_exactly() -> None:
    g = torch.Generator().manual_seed(0)
    mu, sigma, d_mu = (torch.randn(37, 21, generator=g) for _ in range(3))
    eps_out, eps_in = torch.randn(37, generator=g), torch.randn(21, generator=g)
    noise = torch.outer(eps_out, eps_in)
    weight, d_sigma = torch.empty(37, 21), torch.empty(37, 21)
    compose_noisy(mu.numpy(), sigma.numpy(), eps_out.numpy(), eps_in.numpy(), weight.numpy())
    scale_by_noise(d_mu.numpy(), eps_out.numpy(), eps_in.numpy(), d_sigma.numpy())
    assert torch.equal(weight, mu + sigma * noise)  # NoisyLinear.forward's weight
    assert torch.equal(d_sigma, d_mu * noise)
