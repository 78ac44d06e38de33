"""Adam as every learner here builds it, and a step without ``torch.optim``'s per-call overhead.

``torch.optim.Adam.step`` spends more time in Python (hooks, grouping tensors by device and dtype, checks) than its
fused kernel needs for a 165 k-parameter network on one CPU thread. :func:`adam_step` calls that same kernel on
the optimiser's own state, so the numbers, ``state_dict`` and resumption are those of ``step()``.
"""

from __future__ import annotations

import torch
from torch import Tensor

_FUSED_ADAM = getattr(torch, "_fused_adam_", None)
"""torch's fused Adam kernel: a private op (pyproject bounds torch to the releases checked), so its absence
falls back to ``step()``."""


def make_adam(params: list[Tensor], lr: float, eps: float = 1e-8) -> torch.optim.Adam:
    """Adam with learning rate ``lr`` and ε ``eps`` (torch's default unless given), in the fastest
    implementation this torch offers (fused, else foreach)."""
    try:
        return torch.optim.Adam(params, lr=lr, eps=eps, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.Adam(params, lr=lr, eps=eps, foreach=True)


def adam_step(optimizer: torch.optim.Adam) -> None:
    """``optimizer.step()``, with the fused kernel called directly when that gives the same update.

    That is the case for a fused Adam with one parameter group without AMSGrad, maximisation or decoupled weight
    decay, once ``step()`` has created the state of every parameter and each has a gradient; anything else goes
    through ``step()``.
    """
    group = optimizer.param_groups[0]
    params = group["params"]
    if (
        _FUSED_ADAM is None
        or len(optimizer.param_groups) != 1
        or not group["fused"]
        or group["amsgrad"]
        or group["maximize"]
        or group.get("decoupled_weight_decay")
        or group["capturable"]
        or group["differentiable"]
        or any(p.grad is None or not optimizer.state.get(p) for p in params)
    ):
        optimizer.step()
        return
    states = [optimizer.state[p] for p in params]
    beta1, beta2 = group["betas"]
    steps = [s["step"] for s in states]
    # step() increments the step counts before its kernel reads them for the bias corrections; so must we.
    torch._foreach_add_(steps, 1)
    _FUSED_ADAM(
        [p.detach() for p in params],
        [p.grad for p in params],
        [s["exp_avg"] for s in states],
        [s["exp_avg_sq"] for s in states],
        [],
        steps,
        lr=float(group["lr"]),
        beta1=beta1,
        beta2=beta2,
        weight_decay=group["weight_decay"],
        eps=group["eps"],
        amsgrad=False,
        maximize=False,
    )


__all__ = ["adam_step", "make_adam"]
