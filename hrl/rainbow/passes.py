"""Forward and backward passes of :class:`DuelingDistributionalQ` on vector inputs, written out by hand.

A Rainbow gradient step on the symbolic FourRooms network is a few dozen small products. Through autograd, most
of its time went to building the graph, allocating every activation and gradient afresh, and the noisy layers'
per-call weight composition, not to the products. A :class:`DistributionalPass` owns the activations of one
batch size, composes each noisy layer's weights once per pass, runs the two streams' first layers as one
product, and writes every parameter's gradient into its ``.grad`` tensor, where Adam reads it. The autograd
update (``RainbowConfig.implementation = "autograd"``) is the reference it is tested against.

Only the encoders of vector inputs (``flatten`` and ``mlp``) are written out; image inputs keep autograd.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError
from grasp_affordance.learning.mlp_pass import grad_buffer, relu_backward_
from grasp_affordance.learning.networks import FlattenEncoder, MLPEncoder
from hrl.rainbow.network import DuelingDistributionalQ
from hrl.rainbow.noisy import NoisyLinear


def supports_passes(net: DuelingDistributionalQ) -> bool:
    """Whether ``net``'s encoder is one :class:`DistributionalPass` can run (vector inputs)."""
    return isinstance(net.encoder, FlattenEncoder | MLPEncoder)


class _NoisyWeights:
    """One noisy layer's effective weight ``μ_W + σ_W ⊙ (ε_out ε_inᵀ)`` and bias, composed into given buffers."""

    def __init__(self, layer: NoisyLinear, weight: Tensor, bias: Tensor) -> None:
        self.layer = layer
        self.weight = weight
        """``(out, in)``: the weight of the current noise."""
        self.bias = bias
        """``(out,)``: the bias of the current noise."""
        self.noise = torch.empty_like(weight)
        """``ε_out ε_inᵀ``, kept for the gradient of ``σ_W``."""

    def compose(self, noisy: bool) -> None:
        """The weights of the current noise, or (``noisy`` False) the mean weights."""
        m = self.layer
        with torch.no_grad():
            if not noisy:
                self.weight.copy_(m.weight_mu)
                self.bias.copy_(m.bias_mu)
                return
            torch.outer(m.eps_out, m.eps_in, out=self.noise)
            torch.addcmul(m.weight_mu, m.weight_sigma, self.noise, out=self.weight)
            torch.addcmul(m.bias_mu, m.bias_sigma, m.eps_out, out=self.bias)

    def backward(self, d_out: Tensor, inputs: Tensor) -> None:
        """Gradients of ``μ`` and ``σ`` (weight and bias) given ``d_out`` = ∂L/∂outputs ``(B, out)`` of ``inputs``."""
        m = self.layer
        d_mu = torch.mm(d_out.T, inputs, out=grad_buffer(m.weight_mu))
        torch.mul(d_mu, self.noise, out=grad_buffer(m.weight_sigma))
        d_bias = torch.sum(d_out, dim=0, out=grad_buffer(m.bias_mu))
        torch.mul(d_bias, m.eps_out, out=grad_buffer(m.bias_sigma))


class DistributionalPass:
    """Hand-written forward (and backward) of ``net`` on batches of ``rows`` rows, in its current noise.

    Use: write the inputs into :attr:`inputs`, :meth:`forward` for the log-probabilities, then :meth:`backward`
    with ∂L/∂logits of the first ``n`` rows (after a noisy forward). ``forward(noisy=False)`` is the network in
    evaluation mode (mean weights), for greedy actions. The pass reads the parameters in place, so optimiser
    steps and ``load_state_dict`` are seen at once. Buffers are reused: a returned tensor is valid until the
    next call.
    """

    def __init__(self, net: DuelingDistributionalQ, rows: int) -> None:
        if not supports_passes(net):
            raise InputError(
                f"hand-written passes need a flatten or mlp encoder, not {type(net.encoder).__name__}"
            )
        if rows < 1:
            raise InputError(f"rows must be >= 1, got {rows}")
        self.net = net
        self.rows = rows
        enc = net.encoder
        self._encoder = [m for m in enc.modules() if isinstance(m, nn.Linear)]
        value_1, value_2 = (m for m in net.value if isinstance(m, NoisyLinear))
        adv_1, adv_2 = (m for m in net.advantage if isinstance(m, NoisyLinear))
        dtype, device = value_1.weight_mu.dtype, value_1.weight_mu.device
        in_dim = self._encoder[0].in_features if self._encoder else enc.out_dim
        hidden = value_1.out_features

        def empty(*shape: int) -> Tensor:
            return torch.empty(*shape, dtype=dtype, device=device)

        self.inputs = empty(rows, in_dim)
        """Input rows ``(rows, in_dim)``: the flattened observations."""
        self._features = [self.inputs, *(empty(rows, m.out_features) for m in self._encoder)]
        # Both streams read the features: their first layers run as one product of stacked weights.
        self._first_weight, self._first_bias = empty(2 * hidden, enc.out_dim), empty(2 * hidden)
        self._value_1 = _NoisyWeights(value_1, self._first_weight[:hidden], self._first_bias[:hidden])
        self._adv_1 = _NoisyWeights(adv_1, self._first_weight[hidden:], self._first_bias[hidden:])
        self._value_2 = _NoisyWeights(value_2, empty(*value_2.weight_mu.shape), empty(value_2.out_features))
        self._adv_2 = _NoisyWeights(adv_2, empty(*adv_2.weight_mu.shape), empty(adv_2.out_features))
        self._hidden = empty(rows, 2 * hidden)
        self._value, self._adv = empty(rows, net.n_atoms), empty(rows, adv_2.out_features)
        self._logits = empty(rows, net.n_actions, net.n_atoms)
        self._d_value_hidden, self._d_adv_hidden = empty(rows, hidden), empty(rows, hidden)
        self._d_adv = empty(rows, net.n_actions, net.n_atoms)

    def product_flops(self, rows: int, backward: bool = False) -> int:
        """Floating-point operations in the matrix products of one :meth:`forward` (or, with ``backward``, one
        :meth:`backward`) on ``rows`` rows, 2·m·k·n per ``(m × k)(k × n)`` product; elementwise work is left out.
        A floor on the step's cost: no implementation of this network's update can do fewer."""
        hidden = self._value_1.weight.shape[0]
        heads = self._value_2.weight.shape[0] + self._adv_2.weight.shape[0]
        first = 2 * hidden * self._first_weight.shape[1]
        encoder = [m.in_features * m.out_features for m in self._encoder]
        if not backward:
            return 2 * rows * (sum(encoder) + first + hidden * heads)
        # Heads and first layers: weight gradient and input gradient each; the encoder's input layer has no
        # input gradient, and without an encoder the first layers' input gradient is not needed either.
        macs = (
            2 * hidden * heads
            + first * (2 if encoder else 1)
            + 2 * sum(encoder)
            - (encoder[0] if encoder else 0)
        )
        return 2 * rows * macs

    def forward(self, noisy: bool = True) -> Tensor:
        """``log p(z | s, a)`` ``(rows, n_actions, n_atoms)`` of :attr:`inputs` under the layers' current noise
        (``noisy``) or their mean weights."""
        hidden = self._value_1.weight.shape[0]
        with torch.no_grad():
            for layer in (self._value_1, self._adv_1, self._value_2, self._adv_2):
                layer.compose(noisy)
            for i, m in enumerate(self._encoder):
                torch.mm(self._features[i], m.weight.T, out=self._features[i + 1]).add_(m.bias).clamp_min_(
                    0.0
                )
            h = torch.mm(self._features[-1], self._first_weight.T, out=self._hidden)
            h.add_(self._first_bias).clamp_min_(0.0)
            v = torch.mm(h[:, :hidden], self._value_2.weight.T, out=self._value).add_(self._value_2.bias)
            a = torch.mm(h[:, hidden:], self._adv_2.weight.T, out=self._adv).add_(self._adv_2.bias)
            a3 = a.view(self.rows, self.net.n_actions, self.net.n_atoms)
            logits = torch.sub(a3, a3.mean(dim=1, keepdim=True), out=self._logits).add_(v.unsqueeze(1))
            return torch.log_softmax(logits, dim=2)

    def backward(self, d_logits: Tensor) -> None:
        """Write ∂L/∂θ into every parameter's ``.grad`` given ``d_logits`` = ∂L/∂logits ``(n, A, K)`` of the first
        ``n`` rows of the last :meth:`forward` (the logits before the log-softmax)."""
        n = d_logits.shape[0]
        if n > self.rows or d_logits.shape[1:] != self._logits.shape[1:]:
            raise InputError(
                f"d_logits must be (n <= {self.rows}, {self.net.n_actions}, {self.net.n_atoms}), "
                f"got {tuple(d_logits.shape)}"
            )
        hidden = self._value_1.weight.shape[0]
        features, h = self._features[-1][:n], self._hidden[:n]
        with torch.no_grad():
            # logits = v + a − mean_a(a): v collects every action's gradient, a its own less their mean.
            d_value = d_logits.sum(dim=1)
            d_adv = torch.sub(
                d_logits, d_value.unsqueeze(1), alpha=1.0 / self.net.n_actions, out=self._d_adv[:n]
            )
            d_adv = d_adv.view(n, -1)
            self._value_2.backward(d_value, h[:, :hidden])
            self._adv_2.backward(d_adv, h[:, hidden:])
            d_vh = torch.mm(d_value, self._value_2.weight, out=self._d_value_hidden[:n])
            d_ah = torch.mm(d_adv, self._adv_2.weight, out=self._d_adv_hidden[:n])
            relu_backward_(d_vh, h[:, :hidden])
            relu_backward_(d_ah, h[:, hidden:])
            self._value_1.backward(d_vh, features)
            self._adv_1.backward(d_ah, features)
            if not self._encoder:
                return
            d = torch.mm(d_vh, self._value_1.weight).addmm_(d_ah, self._adv_1.weight)
            for i in range(len(self._encoder) - 1, -1, -1):
                m = self._encoder[i]
                relu_backward_(d, self._features[i + 1][:n])
                torch.mm(d.T, self._features[i][:n], out=grad_buffer(m.weight))
                torch.sum(d, dim=0, out=grad_buffer(m.bias))
                if i > 0:
                    d = torch.mm(d, m.weight)


__all__ = ["DistributionalPass", "supports_passes"]
