"""Choosing the next start state from the learner's scores."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError

SamplerName = Literal["proportional", "max"]
SAMPLER_NAMES: tuple[SamplerName, ...] = ("proportional", "max")


def sample_start(scores: NDArray[Any], rng: np.random.Generator, mode: SamplerName = "proportional") -> int:
    """Index of the start to run next.

    ``proportional``: ``P(i) = scores_i / Σ scores`` (uniform when every score is zero). ``max``: the highest
    score, ties broken uniformly at random.
    """
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim != 1 or len(s) == 0:
        raise InputError(f"scores must be a non-empty 1-D array, got shape {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise InputError("scores must be finite and >= 0")
    if mode == "max":
        return int(rng.choice(np.flatnonzero(s == s.max())))
    if mode != "proportional":
        raise InputError(f"sampler {mode!r} unknown; valid: {', '.join(SAMPLER_NAMES)}")
    total = s.sum()
    if total == 0:
        return int(rng.integers(len(s)))
    return int(rng.choice(len(s), p=s / total))


__all__ = ["SAMPLER_NAMES", "SamplerName", "sample_start"]
