"""One contiguous tensor behind all of a module's parameters (and one behind their gradients).

An optimiser or Polyak update over a handful of small tensors spends most of its time in per-tensor Python and
dispatch overhead; over one flat tensor it is a single fused kernel. The module keeps its parameters (and its
``state_dict`` keys), each now a view into the flat tensor, so forward passes and ``load_state_dict`` work as
before and are seen through the flat tensor at once.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError


def flatten_parameters(module: nn.Module, with_grad: bool = True) -> Tensor:
    """Move ``module``'s parameters into one flat leaf tensor ``(n_params,)`` and return it.

    With ``with_grad`` the flat tensor gets a zeroed ``.grad`` and every parameter's ``.grad`` becomes the
    matching view of it, so whoever writes parameter gradients fills the flat gradient. Moving the module to
    another device afterwards breaks the sharing: flatten after ``.to(device)``.
    """
    params = list(module.parameters())
    if not params:
        raise InputError(f"{type(module).__name__} has no parameters to flatten")
    flat = torch.cat([p.detach().reshape(-1) for p in params])
    grad = torch.zeros_like(flat) if with_grad else None
    offset = 0
    for p in params:
        n = p.numel()
        p.data = flat[offset : offset + n].view_as(p)
        if grad is not None:
            p.grad = grad[offset : offset + n].view_as(p)
        offset += n
    flat.requires_grad_(with_grad)
    flat.grad = grad
    return flat


__all__ = ["flatten_parameters"]
