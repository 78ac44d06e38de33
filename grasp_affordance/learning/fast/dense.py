"""Forward and backward passes of a chain of dense layers with ReLUs between, written out by hand: the
initiation learners' small MLPs (the IVF's encoder and head, the classifiers' encoder and head).

For 256-wide layers on batches of 32, autograd's graph building, fresh allocations and backward engine cost
several times the products. A :class:`DensePass` owns the activations of one batch size, reads the layers'
parameters in place (so optimiser steps and ``load_state_dict`` are seen at once) and writes the weight
gradients into their ``.grad`` tensors. The plain autograd step of each learner is the reference it is tested
against.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError
from grasp_affordance.learning.mlp_pass import grad_buffer, relu_backward_
from grasp_affordance.learning.networks import FlattenEncoder, MLPEncoder, StackedMLP

DenseLayer = tuple[Tensor, Tensor, bool]
"""``(weight, bias, stored_out_in)``: an ``nn.Linear``'s ``(out, in)`` weight (True), or a one-member
:class:`StackedMLP` layer's ``(1, in, out)`` weight and ``(1, 1, out)`` bias (False)."""


def dense_layers(*modules: nn.Module) -> list[DenseLayer] | None:
    """The dense layers of ``modules`` in order (``nn.Linear`` inside flatten or MLP encoders and
    ``nn.Sequential`` MLPs; one-member :class:`StackedMLP` without layer norm), or ``None`` where one holds
    something else (images, twin critics, layer norm), which the passes do not write out."""
    layers: list[DenseLayer] = []
    for module in modules:
        if isinstance(module, StackedMLP):
            if module.n != 1 or module.layer_norm:
                return None
            layers += [(w, b, False) for w, b in zip(module.weights, module.biases, strict=True)]
        elif isinstance(module, FlattenEncoder):
            continue
        elif isinstance(module, MLPEncoder | nn.Sequential):
            inner = [m for m in module.modules() if not isinstance(m, nn.Sequential | MLPEncoder)]
            if not all(isinstance(m, nn.Linear | nn.ReLU) for m in inner):
                return None
            layers += [(m.weight, m.bias, True) for m in inner if isinstance(m, nn.Linear)]
        else:
            return None
    return layers


def _in_out(t: Tensor, stored_out_in: bool) -> Tensor:
    """``t`` (a weight or its gradient) as an ``(in, out)`` view."""
    return t.T if stored_out_in else t[0]


class DensePass:
    """Forward and backward of ``layers`` (ReLU after every layer but the last) on batches of ``batch`` rows.

    Use: write the inputs into :attr:`inputs`, :meth:`forward` for the outputs ``(batch, out)``, then
    :meth:`backward` with ∂L/∂outputs. A ReLU after the encoder is the ReLU between two layers, so an MLP
    encoder and the head after it are one chain. Buffers are reused: a returned tensor is valid until the next
    call.
    """

    def __init__(self, layers: list[DenseLayer], batch: int) -> None:
        if not layers or batch < 1:
            raise InputError(f"a dense pass needs layers and batch >= 1, got {len(layers)} and {batch}")
        self._layers = layers
        self._weights = [_in_out(w.detach(), t) for w, _, t in layers]
        self._biases = [b.detach().reshape(-1) for _, b, _ in layers]
        like = self._weights[0]
        self.inputs = like.new_empty(batch, like.shape[0])
        """Input rows ``(batch, in)``."""
        self._acts = [self.inputs, *(like.new_empty(batch, w.shape[1]) for w in self._weights)]
        self._grads = [like.new_empty(batch, w.shape[1]) for w in self._weights[:-1]]

    def forward(self) -> Tensor:
        """Outputs ``(batch, out)`` of the current inputs."""
        last = len(self._weights) - 1
        with torch.no_grad():
            for i, (w, b) in enumerate(zip(self._weights, self._biases, strict=True)):
                out = torch.mm(self._acts[i], w, out=self._acts[i + 1]).add_(b)
                if i < last:
                    out.clamp_min_(0.0)
        return self._acts[-1]

    def backward(self, d_out: Tensor) -> None:
        """Write ∂L/∂θ into every layer's ``.grad`` given ``d_out`` = ∂L/∂outputs ``(batch, out)``."""
        with torch.no_grad():
            d = d_out
            for i in range(len(self._weights) - 1, -1, -1):
                weight, bias, stored_out_in = self._layers[i]
                torch.mm(self._acts[i].T, d, out=_in_out(grad_buffer(weight), stored_out_in))
                torch.sum(d, dim=0, out=grad_buffer(bias).view(-1))
                if i > 0:
                    d = relu_backward_(torch.mm(d, self._weights[i].T, out=self._grads[i - 1]), self._acts[i])


__all__ = ["DenseLayer", "DensePass", "dense_layers"]
