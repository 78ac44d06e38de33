"""Adam as every learner here builds it, and a step without ``torch.optim``'s per-call overhead.

``torch.optim.Adam.step`` spends more time in Python (hooks, grouping tensors by device and dtype, checks) than its
fused kernel needs for a 165 k-parameter network on one CPU thread. :func:`adam_step` calls that same kernel on
the optimiser's own state, so the numbers, ``state_dict`` and resumption are those of ``step()``.
:func:`load_adam_state` reads a saved state into an Adam whose parameters are cut into other tensors (TD3's plain
update keeps one per parameter, its hand-written passes one flat tensor per network).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from grasp_affordance.errors import InputError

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


def fused_kernel_applies(optimizer: torch.optim.Adam) -> bool:
    """Whether the fused kernel, called on tensors of the caller's choosing, gives ``optimizer``'s update: a
    fused Adam with one parameter group without AMSGrad, maximisation or decoupled weight decay."""
    group = optimizer.param_groups[0]
    return not (
        _FUSED_ADAM is None
        or len(optimizer.param_groups) != 1
        or not group["fused"]
        or group["amsgrad"]
        or group["maximize"]
        or group.get("decoupled_weight_decay")
        or group["capturable"]
        or group["differentiable"]
    )


def fused_adam_step(
    group: dict[str, Any],
    params: list[Tensor],
    grads: list[Tensor],
    exp_avgs: list[Tensor],
    exp_avg_sqs: list[Tensor],
    steps: list[Tensor],
) -> None:
    """One Adam step of ``params`` with the hyperparameters of an optimiser's parameter ``group``, through the
    fused kernel (:func:`fused_kernel_applies` must hold): the step counts are incremented first, as ``step()``
    does before its kernel reads them for the bias corrections."""
    assert _FUSED_ADAM is not None
    beta1, beta2 = group["betas"]
    torch._foreach_add_(steps, 1)
    _FUSED_ADAM(
        params,
        grads,
        exp_avgs,
        exp_avg_sqs,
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


def adam_step(optimizer: torch.optim.Adam) -> None:
    """``optimizer.step()``, with the fused kernel called directly when that gives the same update.

    That is the case where :func:`fused_kernel_applies`, once ``step()`` has created the state of every
    parameter and each has a gradient; anything else goes through ``step()``.
    """
    params = optimizer.param_groups[0]["params"]
    if not fused_kernel_applies(optimizer) or any(
        p.grad is None or not optimizer.state.get(p) for p in params
    ):
        optimizer.step()
        return
    states = [optimizer.state[p] for p in params]
    fused_adam_step(
        optimizer.param_groups[0],
        [p.detach() for p in params],
        [p.grad for p in params],
        [s["exp_avg"] for s in states],
        [s["exp_avg_sq"] for s in states],
        [s["step"] for s in states],
    )


def load_adam_state(optimizer: torch.optim.Adam, state: dict[str, Any]) -> None:
    """Load into ``optimizer`` the ``state`` (an Adam ``state_dict``) of an Adam over the same parameters in the
    same order, however they were cut into tensors: one flat tensor of them all, or one tensor each.

    The moments are joined in parameter order and cut to ``optimizer``'s tensors; the step count, which every
    tensor shares, is kept; the hyperparameters are ``optimizer``'s own. An optimiser that never stepped loads
    as it is.
    """
    params = [p for group in optimizer.param_groups for p in group["params"]]
    saved = state["state"]
    order = [i for group in state["param_groups"] for i in group["params"]]
    regrouped: dict[int, dict[str, Tensor]] = {}
    if saved:
        steps = {float(saved[i]["step"]) for i in order}
        moments = {k: torch.cat([saved[i][k].reshape(-1) for i in order]) for k in ("exp_avg", "exp_avg_sq")}
        size = sum(p.numel() for p in params)
        if len(steps) != 1 or moments["exp_avg"].numel() != size:
            raise InputError(
                f"the Adam state holds {moments['exp_avg'].numel()} moments at step counts {sorted(steps)}; "
                f"this optimiser needs {size} at one step count"
            )
        offset = 0
        for index, p in enumerate(params):
            n = p.numel()
            regrouped[index] = {
                "step": saved[order[0]]["step"].clone(),
                **{k: v[offset : offset + n].view_as(p).clone() for k, v in moments.items()},
            }
            offset += n
    optimizer.load_state_dict({"state": regrouped, "param_groups": optimizer.state_dict()["param_groups"]})


__all__ = ["adam_step", "fused_adam_step", "fused_kernel_applies", "load_adam_state", "make_adam"]
