"""The distributional Bellman target of C51 (Bellemare et al., 2017) projected back onto the fixed support."""

from __future__ import annotations

import torch
from torch import Tensor

from grasp_affordance.errors import InputError


def project_distribution(probs: Tensor, rewards: Tensor, discounts: Tensor, support: Tensor) -> Tensor:
    """Project the distribution of ``r + discount · Z`` onto ``support``.

    ``probs`` ``(B, K)`` is the distribution of ``Z`` on ``support`` ``(K,)`` (evenly spaced, increasing);
    ``rewards`` and ``discounts`` are ``(B,)`` (a discount of 0 at terminal transitions). Each shifted atom's mass
    is split between its two nearest support atoms in proportion to closeness, after clipping to the support's
    range, so mass is conserved and, within the range, so is the mean. Returns ``(B, K)``.
    """
    if probs.ndim != 2 or support.ndim != 1 or probs.shape[1] != support.shape[0]:
        raise InputError(
            f"probs (B, K) and support (K,) disagree: {tuple(probs.shape)}, {tuple(support.shape)}"
        )
    if rewards.shape != probs.shape[:1] or discounts.shape != probs.shape[:1]:
        raise InputError("rewards and discounts must be (B,) like probs' first dimension")
    k = support.shape[0]
    v_min, v_max = support[0], support[-1]
    delta = (v_max - v_min) / (k - 1)
    tz = (rewards[:, None] + discounts[:, None] * support[None, :]).clamp(v_min, v_max)
    b = (tz - v_min) / delta
    lower = b.floor().long().clamp(0, k - 1)
    upper = b.ceil().long().clamp(0, k - 1)
    # When b is an exact atom, lower == upper and both weights below would be 0: give the mass to lower.
    w_upper = b - lower.to(b.dtype)
    w_lower = 1.0 - w_upper
    out = torch.zeros_like(probs)
    out.scatter_add_(1, lower, probs * w_lower)
    out.scatter_add_(1, upper, probs * w_upper)
    return out


__all__ = ["project_distribution"]
