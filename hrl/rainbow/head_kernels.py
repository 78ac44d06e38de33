"""The dueling distributional head of a Rainbow step, after its products, as compiled loops over rows.

Once the streams' products are done, a gradient step still had to form the dueling logits
``V + A − mean_a A`` of ``(rows, actions, atoms)``, take two log-softmaxes, read the double-Q action off the
online network's ``s'`` rows, project the target distribution of that action (C51), and turn the loss into its
gradient on the taken actions' logits. Through torch that was some forty calls on tensors of a few thousand
floats, 5-100 µs each, mostly call overhead: about a tenth of the step. These loops do the same arithmetic a row
at a time, touching only what the step reads: every action's expected return where an argmax needs it, the
chosen action's distribution where only it is used. The greedy actions of the mean-weight network (the IVF's
policy) take the same path. They work on numpy views of CPU tensors' memory.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, inline="always")  # type: ignore[misc]
def _logits(
    value: NDArray[np.float32], adv: NDArray[np.float32], row: int, n_actions: int, out: NDArray[np.float32]
) -> None:  # pragma: no cover (compiled)
    """``out[a, k] = (adv[row, a·K + k] − mean_a adv[row, ·K + k]) + value[row, k]``, ``out`` ``(A, K)``."""
    n_atoms = value.shape[1]
    mean = out[n_actions]  # the row after the logits: scratch for the mean advantage
    mean[:] = 0.0
    for a in range(n_actions):
        for k in range(n_atoms):
            mean[k] += adv[row, a * n_atoms + k]
    for k in range(n_atoms):
        mean[k] /= np.float32(n_actions)
    for a in range(n_actions):
        for k in range(n_atoms):
            out[a, k] = (adv[row, a * n_atoms + k] - mean[k]) + value[row, k]


@numba.njit(cache=True, inline="always")  # type: ignore[misc]
def _best_action(
    logits: NDArray[np.float32], n_actions: int, support: NDArray[np.float32]
) -> int:  # pragma: no cover (compiled)
    """The first action ``a < n_actions`` of largest expected return ``Σ_k softmax(logits[a])_k · support_k``."""
    best, best_q = 0, np.float32(-np.inf)
    for a in range(n_actions):
        top = logits[a, 0]
        for k in range(1, logits.shape[1]):
            top = max(top, logits[a, k])
        mass = weighted = np.float32(0.0)
        for k in range(logits.shape[1]):
            e = np.float32(math.exp(logits[a, k] - top))
            mass += e
            weighted += e * support[k]
        q = weighted / mass
        if q > best_q:
            best, best_q = a, q
    return best


@numba.njit(cache=True, inline="always")  # type: ignore[misc]
def _log_softmax(logits: NDArray[np.float32], a: int, out: NDArray[np.float32]) -> None:  # pragma: no cover
    """``out = log softmax(logits[a])``."""
    top = logits[a, 0]
    for k in range(1, logits.shape[1]):
        top = max(top, logits[a, k])
    mass = np.float32(0.0)
    for k in range(logits.shape[1]):
        mass += np.float32(math.exp(logits[a, k] - top))
    log_mass = np.float32(math.log(mass))
    for k in range(logits.shape[1]):
        out[k] = (logits[a, k] - top) - log_mass


@numba.njit(cache=True)  # type: ignore[misc]
def greedy_actions(
    value: NDArray[np.float32],
    adv: NDArray[np.float32],
    support: NDArray[np.float32],
    actions: NDArray[np.int64],
) -> None:  # pragma: no cover (compiled; tested through RainbowPasses)
    """``actions[i]``: the greedy action of row ``i`` of the streams' outputs ``value`` ``(R, K)`` and ``adv``
    ``(R, A·K)``."""
    n_atoms = value.shape[1]
    n_actions = adv.shape[1] // n_atoms
    logits = np.empty((n_actions + 1, n_atoms), dtype=np.float32)
    for i in range(value.shape[0]):
        _logits(value, adv, i, n_actions, logits)
        actions[i] = _best_action(logits, n_actions, support)


@numba.njit(cache=True)  # type: ignore[misc]
def step_head(
    value: NDArray[np.float32],
    adv: NDArray[np.float32],
    target_value: NDArray[np.float32],
    target_adv: NDArray[np.float32],
    actions: NDArray[np.int64],
    rewards: NDArray[np.float32],
    discounts: NDArray[np.float32],
    weights: NDArray[np.float32],
    support: NDArray[np.float32],
    losses: NDArray[np.float32],
    d_value: NDArray[np.float32],
    d_adv: NDArray[np.float32],
) -> None:  # pragma: no cover (compiled; tested through RainbowPasses)
    """One step's loss and its gradient on the streams' outputs.

    ``value`` ``(2B, K)`` and ``adv`` ``(2B, A·K)`` are the online network's on ``s`` (rows ``0..B-1``) then
    ``s'``; ``target_value`` and ``target_adv`` the target network's on ``s'``. Writes the cross-entropy
    ``losses`` ``(B,)`` of the taken ``actions``' distributions against the projected target of the double-Q
    action, and ∂L/∂value ``(B, K)`` and ∂L/∂adv ``(B, A·K)`` of ``L = Σ_i weights_i · losses_i / B``.
    """
    b, n_atoms = target_value.shape
    n_actions = adv.shape[1] // n_atoms
    v_min, v_max = support[0], support[n_atoms - 1]
    delta = (v_max - v_min) / np.float32(n_atoms - 1)
    logits = np.empty((n_actions + 1, n_atoms), dtype=np.float32)
    log_p = np.empty(n_atoms, dtype=np.float32)
    target = np.empty(n_atoms, dtype=np.float32)
    share = np.float32(1.0) / np.float32(n_actions)
    for i in range(b):
        _logits(value, adv, b + i, n_actions, logits)
        best = _best_action(logits, n_actions, support)
        _logits(target_value, target_adv, i, n_actions, logits)
        _log_softmax(logits, best, log_p)
        # The target: r + γⁿ z under the target network's distribution of the double-Q action, each shifted
        # atom's mass split between its two nearest atoms (all of it to the lower when it lands on one).
        target[:] = 0.0
        for k in range(n_atoms):
            p = np.float32(math.exp(log_p[k]))
            tz = min(max(rewards[i] + discounts[i] * support[k], v_min), v_max)
            pos = (tz - v_min) / delta
            lower = min(max(math.floor(pos), 0), n_atoms - 1)
            upper = min(max(math.ceil(pos), 0), n_atoms - 1)
            w_upper = pos - np.float32(lower)
            target[lower] += p * (np.float32(1.0) - w_upper)
            target[upper] += p * w_upper
        _logits(value, adv, i, n_actions, logits)
        a = actions[i]
        _log_softmax(logits, a, log_p)
        loss = mass = np.float32(0.0)
        for k in range(n_atoms):
            loss -= target[k] * log_p[k]
            mass += target[k]
        losses[i] = loss
        # ∂/∂logits of −Σ_z t_z log softmax(logits)_z is p Σ_z t_z − t, on the taken action's logits only; the
        # value stream collects it whole, every advantage row less its mean over the actions.
        scale = weights[i] / np.float32(b)
        for k in range(n_atoms):
            d = scale * (np.float32(math.exp(log_p[k])) * mass - target[k])
            d_value[i, k] = d
            for j in range(n_actions):
                d_adv[i, j * n_atoms + k] = -share * d
            d_adv[i, a * n_atoms + k] += d


__all__ = ["greedy_actions", "step_head"]
