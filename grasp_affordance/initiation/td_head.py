"""The IVF's TD(0) step between its products, as one compiled loop over the batch's rows.

Between the target network's forward on ``s'`` and the online network's backward, an IVF step on discrete
actions reads one sigmoid per row from each network, forms the target ``y = c + γ (1 − terminal) V(s')``, the
weighted squared error, the TD error that sets the row's priority and the gradient on the taken action's logit.
Through torch that was some fifteen calls on tensors of 32 floats, each costing more than its arithmetic; here
it is one. It works on numpy views of CPU tensors' memory.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, inline="always")  # type: ignore[misc]
def _sigmoid(x: np.float32) -> np.float32:  # pragma: no cover (compiled)
    one = np.float32(1.0)
    return one / (one + np.float32(math.exp(-x)))


@numba.njit(cache=True)  # type: ignore[misc]
def td_head(
    next_logits: NDArray[np.float32],
    next_actions: NDArray[np.int64],
    rewards: NDArray[np.float32],
    terminals: NDArray[np.float32],
    gamma: np.float32,
    logits: NDArray[np.float32],
    actions: NDArray[np.int64],
    weights: NDArray[np.float32],
    errors: NDArray[np.float32],
    td: NDArray[np.float32],
    d_logits: NDArray[np.float32],
) -> None:  # pragma: no cover (compiled; tested through the IVF's passes)
    """One step's errors and gradient from the networks' logits ``(B, A)``.

    ``V(s')`` is the target network's sigmoid at ``next_actions`` (the policy's actions), or at its largest
    logit where ``next_actions`` is empty (the ``max`` readout: a sigmoid keeps the order of its inputs).
    Writes ``errors`` ``w (q − y)²``, ``td`` ``|q − y|`` and ``d_logits`` ∂/∂logits of their mean (the taken
    action's entry, ``2 (q − y) w q (1 − q) / B``; the others 0), ``q = σ(logits[i, actions[i]])``.
    """
    b = logits.shape[0]
    scale_all = np.float32(2.0) / np.float32(b)
    for i in range(b):
        if next_actions.shape[0] == 0:
            top = next_logits[i, 0]
            for a in range(1, next_logits.shape[1]):
                top = max(top, next_logits[i, a])
        else:
            top = next_logits[i, next_actions[i]]
        target = rewards[i] + gamma * (np.float32(1.0) - terminals[i]) * _sigmoid(top)
        q = _sigmoid(logits[i, actions[i]])
        error = q - target
        errors[i] = error * error * weights[i]
        td[i] = abs(error)
        d_logits[i, :] = 0.0
        d_logits[i, actions[i]] = error * (weights[i] * scale_all) * q * (np.float32(1.0) - q)


__all__ = ["td_head"]
