"""n-step returns of one trajectory, ready for replay: ``(s_t, a_t, R_t^(m), s_{t+m}, γ^m or 0)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class NStepTargets:
    """Per step ``t`` of a trajectory: the truncated return, where to bootstrap, and with which discount."""

    returns: NDArray[np.float32]
    """``R_t = Σ_{k<m} γ^k r_{t+k}``, ``(T,)``; ``m = min(n, T − t)`` and the sum stops at a terminal step."""
    bootstrap: NDArray[np.int64]
    """Index ``t + m − 1`` into the next states: the state ``s_{t+m}`` to bootstrap from, ``(T,)``."""
    discounts: NDArray[np.float32]
    """``γ^m``, or 0 when a terminal step lies within the ``m`` steps, ``(T,)``."""


def nstep_targets(
    rewards: NDArray[np.floating], terminals: NDArray[np.bool_], n: int, gamma: float
) -> NStepTargets:
    """n-step targets of a trajectory with ``T`` steps; a trajectory cut by a time limit bootstraps from its end."""
    if n < 1:
        raise InputError(f"n-step needs n >= 1, got {n}")
    if not 0 <= gamma <= 1:
        raise InputError(f"gamma must be in [0, 1], got {gamma}")
    r = np.asarray(rewards, dtype=np.float64)
    done = np.asarray(terminals, dtype=bool)
    if r.shape != done.shape or r.ndim != 1:
        raise InputError(f"rewards {r.shape} and terminals {done.shape} must be equal 1-d shapes")
    T = len(r)
    returns = np.zeros(T)
    bootstrap = np.zeros(T, dtype=np.int64)
    discounts = np.zeros(T)
    for t in range(T):
        total, scale, m, ended = 0.0, 1.0, 0, False
        while m < n and t + m < T:
            total += scale * r[t + m]
            scale *= gamma
            m += 1
            if done[t + m - 1]:
                ended = True
                break
        returns[t] = total
        bootstrap[t] = t + m - 1
        discounts[t] = 0.0 if ended else scale
    return NStepTargets(returns.astype(np.float32), bootstrap, discounts.astype(np.float32))


__all__ = ["NStepTargets", "nstep_targets"]
