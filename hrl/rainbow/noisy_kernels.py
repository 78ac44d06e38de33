"""A noisy layer's factorised-noise weight ``μ + σ ⊙ (ε_out ε_inᵀ)`` and the gradient of ``σ`` as compiled loops.

Through torch the weight took three passes over an ``(out, in)`` matrix and a fourth kept the noise matrix
``ε_out ε_inᵀ`` for the backward; on the 256-wide network that was about 0.2 ms a network per step. These loops
read ``μ`` and ``σ`` once and write the weight, forming each ``ε_out[i] · ε_in[j]`` on the fly in the float32
rounding of torch's outer product, then multiplying and adding as two roundings: the weights of
:meth:`~hrl.rainbow.noisy.NoisyLinear.forward` bit for bit (the ``torch.addcmul`` the passes used before fused
the multiply-add, one rounding). They work on numpy views of the CPU tensors' memory.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)  # type: ignore[misc]
def compose_noisy(
    mu: NDArray[np.float32],
    sigma: NDArray[np.float32],
    eps_out: NDArray[np.float32],
    eps_in: NDArray[np.float32],
    weight: NDArray[np.float32],
) -> None:  # pragma: no cover (compiled; tested through RainbowPasses)
    """``weight[i, j] = mu[i, j] + sigma[i, j] · (eps_out[i] · eps_in[j])``."""
    for i in range(weight.shape[0]):
        e = eps_out[i]
        for j in range(weight.shape[1]):
            weight[i, j] = mu[i, j] + sigma[i, j] * (e * eps_in[j])


@numba.njit(cache=True)  # type: ignore[misc]
def scale_by_noise(
    d_mu: NDArray[np.float32],
    eps_out: NDArray[np.float32],
    eps_in: NDArray[np.float32],
    d_sigma: NDArray[np.float32],
) -> None:  # pragma: no cover (compiled; tested through RainbowPasses)
    """``d_sigma[i, j] = d_mu[i, j] · (eps_out[i] · eps_in[j])``: ∂L/∂σ from ∂L/∂μ of the same weight."""
    for i in range(d_mu.shape[0]):
        e = eps_out[i]
        for j in range(d_mu.shape[1]):
            d_sigma[i, j] = d_mu[i, j] * (e * eps_in[j])


__all__ = ["compose_noisy", "scale_by_noise"]
