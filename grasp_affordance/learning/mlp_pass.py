"""Forward and backward passes of a :class:`StackedMLP` written out by hand, into buffers allocated once.

TD3 trains the same small MLPs hundreds of thousands of times on one batch size. Autograd rebuilds its graph and
allocates every activation and gradient afresh on each step, which for 256-wide networks on a CPU costs about as
much as the matrix products themselves. An :class:`MLPPass` owns the activations and activation gradients for one
batch size and writes the weight gradients straight into the parameters' ``.grad`` tensors, where a
``torch.optim`` optimiser reads them.

A pass reads the parameters through views of their storage, so optimiser steps, Polyak averaging and
``load_state_dict`` (all in place) are seen at once; moving the network to another device needs a new pass.
"""

from __future__ import annotations

import torch
from torch import Tensor

from grasp_affordance.errors import InputError
from grasp_affordance.learning.networks import LAYER_NORM_EPS, StackedMLP

# ReLU's own backward kernel: one fused pass over (grad, activation), unlike `grad * (act > 0)`, which
# materialises a mask first and is several times slower on a CPU.
_THRESHOLD_BACKWARD = torch.ops.aten.threshold_backward.grad_input


class MLPPass:
    """Hand-written forward and backward of the first ``members`` MLPs of ``net`` on batches of ``batch`` rows.

    Use: fill the input columns (:meth:`load`, or write into :attr:`inputs`), :meth:`forward`, then
    :meth:`backward` (weight gradients into ``.grad``) or :meth:`input_grad` (input gradient only). Buffers are
    reused: a returned tensor is valid until the next call of the same method.

    ``inputs`` may be given: rows ``(batch, in_dim)`` to read instead of an own buffer, typically columns of
    another pass's inputs, so that chained networks (a critic taking ``s ⊕ π(s)``) share one copy of ``s``.
    """

    def __init__(
        self, net: StackedMLP, batch: int, members: int | None = None, inputs: Tensor | None = None
    ) -> None:
        k = net.n if members is None else members
        if not 1 <= k <= net.n:
            raise InputError(f"members must be in [1, {net.n}] for this stack, got {k}")
        if batch < 1:
            raise InputError(f"batch must be >= 1, got {batch}")
        self.net = net
        self.members = k
        self.batch = batch
        self._weights = [w.detach()[:k] for w in net.weights]
        self._biases = [b.detach()[:k] for b in net.biases]
        self._gains = [g.detach()[:k] for g in net.norm_gains]
        self._offsets = [o.detach()[:k] for o in net.norm_offsets]
        first = self._weights[0]
        widths = [w.shape[1] for w in self._weights] + [self._weights[-1].shape[2]]
        self.in_dim = widths[0]
        """Input width."""
        if inputs is None:
            inputs = first.new_empty(batch, self.in_dim)
        elif (inputs.shape, inputs.dtype, inputs.device) != ((batch, self.in_dim), first.dtype, first.device):
            raise InputError(
                f"inputs must be ({batch}, {self.in_dim}) {first.dtype} on {first.device}, "
                f"got {tuple(inputs.shape)} {inputs.dtype} on {inputs.device}"
            )
        self.inputs = inputs
        """Input rows ``(batch, in_dim)``, shared by every member."""

        # Layer i reads _acts[i]; every member reads the same input rows (a stride-0 view, no copy).
        self._acts = [
            inputs.unsqueeze(0).expand(k, batch, self.in_dim),
            *(first.new_empty(k, batch, w) for w in widths[1:]),
        ]
        # _hidden_grads[i - 1] holds ∂L/∂_acts[i] for the hidden layers i = 1 … L − 1; made on the first backward
        # pass, since target networks and policies only ever run forward.
        self._hidden_grads: list[Tensor] = []
        # With layer norm, hidden layer i keeps its normalised output x̂ and 1/σ per row for the backward pass.
        self._normed = [torch.empty_like(a) for a in self._acts[1:-1]] if self._gains else []
        self._inv_std = [first.new_empty(k, batch, 1) for _ in self._normed]

    def load(self, *parts: Tensor, start: int = 0) -> None:
        """Write ``parts`` (each ``(batch, …)``, flattened per row) side by side into the input columns from
        ``start`` on. Columns not written keep what they held."""
        # cat writes into the columns directly (casting to the input dtype); this runs several times per step.
        rows = [p if p.dim() == 2 else p.reshape(p.shape[0], -1) for p in parts]
        end = start
        for r in rows:
            if r.shape[0] != self.batch:
                raise InputError(f"this pass takes batches of {self.batch} rows, got {r.shape[0]}")
            end += r.shape[1]
        if start < 0 or end > self.in_dim:
            raise InputError(f"input parts fill columns {start}:{end}, the network takes {self.in_dim}")
        torch.cat(rows, dim=1, out=self.inputs[:, start:end])

    def forward(self) -> Tensor:
        """Outputs ``(members, batch, out_dim)`` of the current input; the caller may overwrite them in place."""
        last = len(self._weights) - 1
        with torch.no_grad():
            for i, (w, b) in enumerate(zip(self._weights, self._biases, strict=True)):
                # bmm then add_ beats baddbmm here: baddbmm first copies the broadcast bias over the output.
                out = torch.bmm(self._acts[i], w, out=self._acts[i + 1]).add_(b)
                if i < last:
                    if self._normed:
                        self._normalise(out, i)
                    out.clamp_min_(0.0)
        return self._acts[-1]

    def _normalise(self, out: Tensor, i: int) -> None:
        """Layer norm of hidden layer ``i``'s output in place, keeping x̂ and 1/σ."""
        var, mean = torch.var_mean(out, dim=2, keepdim=True, correction=0)
        inv_std = torch.rsqrt(var.add_(LAYER_NORM_EPS), out=self._inv_std[i])
        normed = torch.sub(out, mean, out=self._normed[i]).mul_(inv_std)
        torch.addcmul(self._offsets[i], normed, self._gains[i], out=out)

    def backward(self, d_out: Tensor) -> None:
        """Write ``∂L/∂θ`` into every parameter's ``.grad`` given ``d_out`` = ``∂L/∂outputs`` ``(members, batch, out)``.

        Needs a pass over all members (each gradient tensor covers the whole stack).
        """
        if self.members != self.net.n:
            raise InputError(
                f"weight gradients need a pass over all {self.net.n} members, not {self.members}"
            )
        grads_w = [grad_buffer(w) for w in self.net.weights]
        grads_b = [grad_buffer(b) for b in self.net.biases]
        with torch.no_grad():
            d = d_out
            for i in range(len(self._weights) - 1, -1, -1):
                if d.shape[2] < self._acts[i].shape[2]:
                    # Narrow outputs (a critic's one value): MKL is several times faster at (dᵀ·h)ᵀ than at hᵀ·d.
                    torch.bmm(d.mT, self._acts[i], out=grads_w[i].mT)
                else:
                    torch.bmm(self._acts[i].mT, d, out=grads_w[i])
                torch.sum(d, dim=1, keepdim=True, out=grads_b[i])
                if i > 0:
                    d = self._through_hidden(d, i, norm_grads=True)

    def input_grad(self, d_out: Tensor, columns: slice = slice(None)) -> Tensor:
        """``∂L/∂inputs[:, columns]`` ``(members, batch, n_columns)`` given ``d_out`` = ``∂L/∂outputs``.

        No weight gradients; asking only for the columns needed (an actor's action) skips the rest of the product.
        """
        with torch.no_grad():
            d = d_out
            for i in range(len(self._weights) - 1, 0, -1):
                d = self._through_hidden(d, i)
            return torch.bmm(d, self._weights[0][:, columns, :].mT)

    def _through_hidden(self, d: Tensor, i: int, norm_grads: bool = False) -> Tensor:
        """From ``d`` = ∂L/∂(layer i's pre-activation output) to ∂L/∂(layer i − 1's): back through layer i's
        weights, then through the ReLU between the two layers (and layer i − 1's layer norm, whose gain and
        offset gradients are written with ``norm_grads``)."""
        if not self._hidden_grads:
            self._hidden_grads = [torch.empty_like(a) for a in self._acts[1:-1]]
        grad = relu_backward_(torch.bmm(d, self._weights[i].mT, out=self._hidden_grads[i - 1]), self._acts[i])
        if not self._normed:
            return grad
        j = i - 1
        normed = self._normed[j]
        if norm_grads:
            torch.sum(grad * normed, dim=1, keepdim=True, out=grad_buffer(self.net.norm_gains[j]))
            torch.sum(grad, dim=1, keepdim=True, out=grad_buffer(self.net.norm_offsets[j]))
        # Through x̂ = (z − μ)/σ: ∂z = (∂x̂ − mean(∂x̂) − x̂ · mean(∂x̂ ⊙ x̂)) / σ, with ∂x̂ = ∂y ⊙ gain.
        d_normed = grad.mul_(self._gains[j])
        mean_d = d_normed.mean(dim=2, keepdim=True)
        mean_dx = (d_normed * normed).mean(dim=2, keepdim=True)
        return d_normed.sub_(mean_d).sub_(normed * mean_dx).mul_(self._inv_std[j])


def grad_buffer(param: Tensor) -> Tensor:
    """The parameter's ``.grad`` tensor, created once and then overwritten in place by every backward pass."""
    if param.grad is None:
        param.grad = torch.zeros_like(param)
    return param.grad


def relu_backward_(grad: Tensor, activation: Tensor) -> Tensor:
    """``grad`` ⊙ ``[activation > 0]`` written into ``grad``: back through a ReLU whose output was ``activation``."""
    return _THRESHOLD_BACKWARD(grad, activation, 0.0, grad_input=grad)


__all__ = ["MLPPass", "grad_buffer", "relu_backward_"]
