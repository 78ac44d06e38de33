"""Rainbow's gradient step on vector inputs through forward and backward passes written out by hand.

A Rainbow gradient step on the symbolic FourRooms network is a few dozen small products. Through autograd, most
of its time went to building the graph, allocating every activation and gradient afresh, the noisy layers'
per-call weight composition and per-tensor optimiser work, not to the products. :class:`RainbowPasses` draws the
noise of every layer of both networks into one flat tensor and scales it in one pass, composes each network's
noisy weights once per step (:class:`NoisyWeights`, compiled loops of :mod:`hrl.rainbow.noisy_kernels`), runs
each batch size through a :class:`DistributionalPass` (activations allocated once, the two streams' first
layers as one product, every gradient written into its ``.grad``), hands the streams' outputs to the compiled
head of :mod:`hrl.rainbow.head_kernels` (the dueling logits, the double-Q action, the projected target, the loss
and its gradient in one call), and keeps the online network's parameters and gradients as views of one flat
tensor, so that Adam is one fused kernel. The autograd step (``RainbowConfig.implementation = "autograd"``) is
the reference it is tested against.

Only the encoders of vector inputs (``flatten`` and ``mlp``) are written out, on the CPU; image inputs and
networks on an accelerator keep autograd.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError
from grasp_affordance.learning.adam import adam_step, make_adam
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.mlp_pass import grad_buffer, relu_backward_
from grasp_affordance.learning.networks import FlattenEncoder, MLPEncoder
from grasp_affordance.learning.replay import Batch
from hrl.rainbow.head_kernels import greedy_actions, step_head
from hrl.rainbow.network import DuelingDistributionalQ
from hrl.rainbow.noisy import NoisyLinear, noisy_layers
from hrl.rainbow.noisy_kernels import compose_noisy, scale_by_noise


def supports_passes(net: DuelingDistributionalQ) -> bool:
    """Whether ``net`` is one :class:`DistributionalPass` can run: a vector-input encoder, on the CPU (the
    noisy weights are composed by compiled CPU loops; on an accelerator autograd's overheads matter less)."""
    return (
        isinstance(net.encoder, FlattenEncoder | MLPEncoder) and next(net.parameters()).device.type == "cpu"
    )


class FlatNoise:
    """The ``ε_in`` and ``ε_out`` buffers of ``layers`` made views of one flat tensor, so that new noise for all
    of them is scaled in one pass. :meth:`draw` gives what :func:`~hrl.rainbow.noisy.reset_all_noise` gives on
    the same generator: each vector is drawn on its own, in the same order, and the scaling is elementwise."""

    def __init__(self, layers: list[NoisyLinear]) -> None:
        vectors = [(m, name) for m in layers for name in ("eps_in", "eps_out")]
        self.flat = torch.cat([getattr(m, name) for m, name in vectors])
        """Every noise vector, in drawing order."""
        self._views = self.flat.split([getattr(m, name).numel() for m, name in vectors])
        for (m, name), view in zip(vectors, self._views, strict=True):
            setattr(m, name, view)  # a registered buffer: the layer and its state_dict now read the view

    def draw(self, generator: torch.Generator) -> None:
        """New factorised noise ``f(x) = sgn(x)√|x|`` of standard normal draws in every layer."""
        for view in self._views:
            torch.randn(view.shape, generator=generator, out=view)
        x = self.flat
        torch.mul(x.sign(), x.abs().sqrt_(), out=x)


class _NoisyWeights:
    """One noisy layer's effective weight ``μ_W + σ_W ⊙ (ε_out ε_inᵀ)`` and bias, composed into given (or new)
    buffers (CPU tensors: weight and ``σ_W``'s gradient are compiled loops over numpy views of memory)."""

    def __init__(self, layer: NoisyLinear, weight: Tensor | None = None, bias: Tensor | None = None) -> None:
        self.layer = layer
        self.weight = torch.empty_like(layer.weight_mu) if weight is None else weight
        """``(out, in)``: the weight of the current noise."""
        self.bias = torch.empty_like(layer.bias_mu) if bias is None else bias
        """``(out,)``: the bias of the current noise."""
        # Views made once: the parameters and noise are updated in place (optimiser steps, load_state_dict,
        # FlatNoise draws), never replaced, and attribute lookups on the module cost more than the small ops.
        self._bias_mu, self._bias_sigma, self._eps_out = layer.bias_mu, layer.bias_sigma, layer.eps_out
        self._arrays = tuple(
            t.detach().numpy()
            for t in (layer.weight_mu, layer.weight_sigma, layer.eps_out, layer.eps_in, self.weight)
        )

    def compose(self) -> None:
        """The weights of the current noise."""
        compose_noisy(*self._arrays)
        torch.addcmul(self._bias_mu, self._bias_sigma, self._eps_out, out=self.bias)

    def backward(self, d_out: Tensor, inputs: Tensor) -> None:
        """Gradients of ``μ`` and ``σ`` (weight and bias) given ``d_out`` = ∂L/∂outputs ``(B, out)`` of ``inputs``."""
        m = self.layer
        d_mu = torch.mm(d_out.T, inputs, out=grad_buffer(m.weight_mu))
        _, _, eps_out, eps_in, _ = self._arrays
        scale_by_noise(d_mu.numpy(), eps_out, eps_in, grad_buffer(m.weight_sigma).numpy())
        d_bias = torch.sum(d_out, dim=0, out=grad_buffer(m.bias_mu))
        torch.mul(d_bias, self._eps_out, out=grad_buffer(m.bias_sigma))


class NoisyWeights:
    """The effective weights of ``net``'s four noisy layers, composed by :meth:`compose` once per noise draw and
    read by every :class:`DistributionalPass` of the network. The streams' first layers are stacked (value
    rows, then advantage rows), so that one product computes both."""

    def __init__(self, net: DuelingDistributionalQ) -> None:
        value_1, value_2 = (m for m in net.value if isinstance(m, NoisyLinear))
        adv_1, adv_2 = (m for m in net.advantage if isinstance(m, NoisyLinear))
        hidden = value_1.out_features
        self.first_weight = value_1.weight_mu.new_empty(2 * hidden, value_1.in_features)
        """``(2·hidden, features)``: both streams' first weights."""
        self.first_bias = value_1.weight_mu.new_empty(2 * hidden)
        """``(2·hidden,)``: both streams' first biases."""
        self.value_1 = _NoisyWeights(value_1, self.first_weight[:hidden], self.first_bias[:hidden])
        self.adv_1 = _NoisyWeights(adv_1, self.first_weight[hidden:], self.first_bias[hidden:])
        self.value_2, self.adv_2 = _NoisyWeights(value_2), _NoisyWeights(adv_2)

    def compose(self) -> None:
        """Every layer's weights of its current noise."""
        with torch.no_grad():
            for layer in (self.value_1, self.adv_1, self.value_2, self.adv_2):
                layer.compose()


class DistributionalPass:
    """Hand-written forward (and backward) of ``weights``' network on batches of ``rows`` rows, up to the
    outputs of its two streams (the head after them is :mod:`hrl.rainbow.head_kernels`).

    Use: write the inputs into :attr:`inputs`, :meth:`forward` for the streams' outputs, then :meth:`backward`
    with ∂L/∂outputs of the first ``n`` rows (after a noisy forward). A noisy forward reads the weights last
    composed by ``weights.compose()``; ``forward(noisy=False)`` is the network in evaluation mode (mean weights,
    read in place), for greedy actions. Optimiser steps and ``load_state_dict`` are seen at once. Buffers are
    reused: a returned tensor is valid until the next call.
    """

    def __init__(self, weights: NoisyWeights, net: DuelingDistributionalQ, rows: int) -> None:
        if not supports_passes(net):
            raise InputError(
                f"hand-written passes need a flatten or mlp encoder, not {type(net.encoder).__name__}"
            )
        if rows < 1:
            raise InputError(f"rows must be >= 1, got {rows}")
        self.net = net
        self.rows = rows
        self.weights = weights
        enc = net.encoder
        self._encoder = [m for m in enc.modules() if isinstance(m, nn.Linear)]
        in_dim = self._encoder[0].in_features if self._encoder else enc.out_dim
        hidden = weights.value_1.layer.out_features
        empty = weights.first_weight.new_empty
        self.inputs = empty(rows, in_dim)
        """Input rows ``(rows, in_dim)``: the flattened observations."""
        self._features = [self.inputs, *(empty(rows, m.out_features) for m in self._encoder)]
        self._hidden = empty(rows, 2 * hidden)
        self._value, self._adv = empty(rows, net.n_atoms), empty(rows, net.n_actions * net.n_atoms)
        self._d_hidden = empty(rows, 2 * hidden)

    def forward(self, noisy: bool = True) -> tuple[Tensor, Tensor]:
        """The value stream's outputs ``(rows, n_atoms)`` and the advantage stream's ``(rows, n_actions ·
        n_atoms)`` on :attr:`inputs`, under the weights last composed (``noisy``) or the mean weights."""
        w = self.weights
        hidden = w.value_1.weight.shape[0]
        h = self._hidden
        with torch.no_grad():
            # addmm adds the bias inside the product's accumulation: one call, not a product and an add.
            for i, m in enumerate(self._encoder):
                torch.addmm(m.bias, self._features[i], m.weight.T, out=self._features[i + 1]).clamp_min_(0.0)
            features = self._features[-1]
            if noisy:
                torch.addmm(w.first_bias, features, w.first_weight.T, out=h)
                value_weight, value_bias = w.value_2.weight, w.value_2.bias
                adv_weight, adv_bias = w.adv_2.weight, w.adv_2.bias
            else:
                for layer, half in ((w.value_1.layer, h[:, :hidden]), (w.adv_1.layer, h[:, hidden:])):
                    torch.addmm(layer.bias_mu, features, layer.weight_mu.T, out=half)
                value_weight, value_bias = w.value_2.layer.weight_mu, w.value_2.layer.bias_mu
                adv_weight, adv_bias = w.adv_2.layer.weight_mu, w.adv_2.layer.bias_mu
            h.clamp_min_(0.0)
            torch.addmm(value_bias, h[:, :hidden], value_weight.T, out=self._value)
            torch.addmm(adv_bias, h[:, hidden:], adv_weight.T, out=self._adv)
            return self._value, self._adv

    def backward(self, d_value: Tensor, d_adv: Tensor) -> None:
        """Write ∂L/∂θ into every parameter's ``.grad`` given ∂L/∂outputs of the streams, ``d_value`` ``(n, K)``
        and ``d_adv`` ``(n, A·K)``, of the first ``n`` rows of the last (noisy) :meth:`forward`."""
        n = d_value.shape[0]
        if (
            n > self.rows
            or d_value.shape[1:] != self._value.shape[1:]
            or d_adv.shape != (n, self._adv.shape[1])
        ):
            raise InputError(
                f"d_value and d_adv must be (n <= {self.rows}, {self._value.shape[1]}) and "
                f"(n, {self._adv.shape[1]}), got {tuple(d_value.shape)} and {tuple(d_adv.shape)}"
            )
        w = self.weights
        hidden = w.value_1.weight.shape[0]
        features, h, d_h = self._features[-1][:n], self._hidden[:n], self._d_hidden[:n]
        with torch.no_grad():
            w.value_2.backward(d_value, h[:, :hidden])
            w.adv_2.backward(d_adv, h[:, hidden:])
            torch.mm(d_value, w.value_2.weight, out=d_h[:, :hidden])
            torch.mm(d_adv, w.adv_2.weight, out=d_h[:, hidden:])
            relu_backward_(d_h, h)
            w.value_1.backward(d_h[:, :hidden], features)
            w.adv_1.backward(d_h[:, hidden:], features)
            if not self._encoder:
                return
            d = torch.mm(d_h, w.first_weight)
            for i in range(len(self._encoder) - 1, -1, -1):
                m = self._encoder[i]
                relu_backward_(d, self._features[i + 1][:n])
                torch.mm(d.T, self._features[i][:n], out=grad_buffer(m.weight))
                torch.sum(d, dim=0, out=grad_buffer(m.bias))
                if i > 0:
                    d = torch.mm(d, m.weight)


class RainbowPasses:
    """The passes of an online and a target network, the flat online parameters and their fused Adam:
    :class:`~hrl.rainbow.agent.Rainbow` builds this for ``implementation = "passes"`` and hands it its
    gradient steps, its noise draws and its greedy actions.

    ``online``'s parameters become views of one flat tensor (state_dict keys unchanged), and the noise buffers
    of both networks views of one :class:`FlatNoise`.
    """

    def __init__(
        self,
        online: DuelingDistributionalQ,
        target: DuelingDistributionalQ,
        batch_size: int,
        support: Tensor,
        lr: float,
        adam_eps: float,
    ) -> None:
        self.online = online
        self.noise = FlatNoise(noisy_layers(online) + noisy_layers(target))
        """Noise of the online network's layers, then of the target's (the order the reference draws them)."""
        self.optimizer = make_adam([flatten_parameters(online)], lr, adam_eps)
        """Adam over the online network's one flat parameter tensor."""
        self._online_weights, self._target_weights = NoisyWeights(online), NoisyWeights(target)
        # The online pass runs s and s' together (2B rows); the target's runs s' alone.
        self._online = DistributionalPass(self._online_weights, online, 2 * batch_size)
        self._target = DistributionalPass(self._target_weights, target, batch_size)
        self._greedy: dict[int, tuple[DistributionalPass, Tensor]] = {}
        """Mean-weight passes and their action buffers by batch size, for :meth:`greedy` (the IVF's policy)."""
        n_outputs = online.n_actions * online.n_atoms
        self._losses = support.new_empty(batch_size)
        self._d_value = support.new_empty(batch_size, online.n_atoms)
        self._d_adv = support.new_empty(batch_size, n_outputs)
        self._support = support.numpy()

    def greedy(self, states: Tensor) -> Tensor:
        """Noise-free greedy actions ``(B,)`` of the online network on ``states``."""
        n = len(states)
        entry = self._greedy.get(n)
        if entry is None:
            entry = self._greedy[n] = (
                DistributionalPass(self._online_weights, self.online, n),
                torch.empty(n, dtype=torch.int64),
            )
        p, actions = entry
        p.inputs.copy_(states.reshape(n, -1))
        value, adv = p.forward(noisy=False)
        greedy_actions(value.numpy(), adv.numpy(), self._support, actions.numpy())
        return actions.clone()

    def step(self, batch: Batch, discounts: Tensor, weights: Tensor, generator: torch.Generator) -> Tensor:
        """New noise from ``generator``, then one gradient step and Adam step on ``batch`` with importance
        ``weights``; returns the per-transition losses ``(B,)``."""
        online, target_net = self._online, self._target
        b = target_net.rows
        self.noise.draw(generator)
        self._online_weights.compose()
        self._target_weights.compose()
        torch.cat(
            [batch.observations.reshape(b, -1), batch.next_observations.reshape(b, -1)],
            out=online.inputs,
        )
        target_net.inputs.copy_(batch.next_observations.reshape(b, -1))
        value, adv = online.forward()
        target_value, target_adv = target_net.forward()
        step_head(
            value.numpy(),
            adv.numpy(),
            target_value.numpy(),
            target_adv.numpy(),
            batch.actions.long().numpy(),
            batch.rewards.numpy(),
            discounts.numpy(),
            weights.numpy(),
            self._support,
            self._losses.numpy(),
            self._d_value.numpy(),
            self._d_adv.numpy(),
        )
        online.backward(self._d_value, self._d_adv)
        adam_step(self.optimizer)
        return self._losses.clone()


__all__ = ["DistributionalPass", "FlatNoise", "NoisyWeights", "RainbowPasses", "supports_passes"]
