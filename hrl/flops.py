"""FLOPs of the learners' gradient steps, counted from their networks' shapes: the floor ``python -m hrl bench``
sets each update against.

A forward pass counts its matrix products and convolutions once: 2·m·k·n per ``(m × k)(k × n)`` product,
2·(C_in / groups)·kh·kw per output element of a convolution. A backward pass counts every layer's weight
gradient (as large as its forward) and the input gradient (as large again) of every layer whose input carries a
gradient. Elementwise work, the optimiser, target updates and replay sampling are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

from grasp_affordance.initiation import BinaryClassifier, InitiationValueFunction
from grasp_affordance.learning.networks import StackedMLP
from hrl.rainbow.agent import Rainbow
from hrl.rainbow.noisy import NoisyLinear


@dataclass(frozen=True)
class Products:
    """FLOPs of one network's matrix products and convolutions per input row."""

    forward: int
    """One forward pass."""
    backward: int
    """One backward pass: every layer's weight gradient, as large as its forward, and the input gradient, as
    large again, of every layer whose input carries a gradient (all but the network's first products)."""


def products(net: nn.Module, example: Tensor) -> Products:
    """Count ``net``'s products from its layers' shapes, found by running it once on ``example`` (one row):
    ``nn.Linear`` and ``NoisyLinear`` 2·in·out, ``nn.Conv2d`` 2·(C_in / groups)·kh·kw per output element,
    ``StackedMLP`` 2·in·out per layer of each member evaluated. The run is under autograd, so a layer's input
    is known to carry a gradient when it requires one; ``net``'s parameters must require gradients."""
    forward = backward = 0

    def count(module: nn.Module, args: tuple[Any, ...], kwargs: dict[str, Any], out: Tensor) -> None:
        nonlocal forward, backward
        x = args[0]
        if isinstance(module, StackedMLP):
            members = args[1] if len(args) > 1 else kwargs.get("members")
            layers = [
                2 * (module.n if members is None else members) * w.shape[1] * w.shape[2]
                for w in module.weights
            ]
            # The inputs of the hidden layers always carry a gradient: they come out of the first layer.
            flops, inputs = sum(layers), sum(layers[1:]) + (layers[0] if x.requires_grad else 0)
        else:
            if isinstance(module, nn.Conv2d):
                flops = 2 * out.numel() * module.in_channels // module.groups * math.prod(module.kernel_size)
            else:
                assert isinstance(module, (nn.Linear, NoisyLinear))
                flops = 2 * x.numel() * module.out_features
            inputs = flops if x.requires_grad else 0
        forward += flops
        backward += flops + inputs

    counted = [m for m in net.modules() if isinstance(m, (nn.Linear, NoisyLinear, nn.Conv2d, StackedMLP))]
    hooks = [m.register_forward_hook(count, with_kwargs=True) for m in counted]
    try:
        with torch.enable_grad():
            net(example)
    finally:
        for hook in hooks:
            hook.remove()
    return Products(forward, backward)


def rainbow_step_flops(agent: Rainbow) -> int:
    """FLOPs of one Rainbow gradient step's products (:func:`products`): the online network forward on ``s``
    and ``s'`` (``2B`` rows), the target network forward on ``s'`` (``B``), the online backward on ``s``
    (``B``). For vector inputs this is :meth:`Rainbow.step_flops` (the passes); the autograd step used for
    images runs its backward over the ``s'`` rows as well (zero gradients there), which this floor leaves out."""
    # One zero row: the counts need shapes only (image encoders take float pixels too).
    example = torch.zeros(1, *agent.input_shape)
    online, target = products(agent.online, example), products(agent.target, example)
    b = agent.cfg.batch_size
    return 2 * b * online.forward + b * target.forward + b * online.backward


def ivf_step_flops(ivf: InitiationValueFunction, policy: nn.Module) -> int:
    """FLOPs of one IVF gradient step's products (discrete actions, ``V(s') = Q'(s', π(s'))``): the target Q
    forward on ``s'`` (``B`` rows), ``policy``'s forward on ``s'`` (the network whose greedy action the IVF
    reads, ``B``), the Q forward and backward on ``s`` (``B``)."""
    example = torch.zeros(1, *ivf.obs_shape)
    q = products(ivf.q, example)
    rest = products(ivf.q_target, example).forward + products(policy, example).forward
    return ivf.cfg.batch_size * (rest + q.forward + q.backward)


def classifier_step_flops(classifier: BinaryClassifier, example: Tensor) -> int:
    """FLOPs of one gradient step of a classifier refit: forward and backward on ``batch_size`` rows of what
    the classifier sees (``example``, one row). Needs the network, so a first refit must have run."""
    assert classifier.net is not None
    net = products(classifier.net, example)
    return classifier.cfg.batch_size * (net.forward + net.backward)


__all__ = ["Products", "classifier_step_flops", "ivf_step_flops", "products", "rainbow_step_flops"]
