"""Several classifiers' refits as one batched product: the accuracy experiments refit every option's classifier
after each sweep.

Alone, a refit's gradient steps are products of 32 rows through 128-256-wide layers, and each step pays a few
dozen torch calls for a tenth of a millisecond of arithmetic. Stacked, the k-th steps of every classifier that
has a k-th batch are one ``baddbmm`` or ``bmm`` per layer and pass, and one Adam kernel. Each classifier draws
its batches, weights and network as its own :meth:`~BinaryClassifier.update` would, and ends with the same
parameters, optimiser state and metrics to float rounding: the classifiers' own updates are the reference it is
tested against. Classifiers must not depend on each other's training (a shared IVF that they only read is fine).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from grasp_affordance.initiation.base import InitiationLearner
from grasp_affordance.initiation.classifier import BinaryClassifier, RefitPlan
from grasp_affordance.initiation.gestation import Gestation
from grasp_affordance.learning.adam import fused_adam_step, fused_kernel_applies
from grasp_affordance.learning.mlp_pass import relu_backward_


@dataclass(frozen=True)
class _Layer:
    """Where one dense layer lies in its classifier's flat parameters."""

    weight: tuple[int, int]
    """The weight's span ``(start, stop)`` of the flat tensor."""
    bias: tuple[int, int]
    """The bias's span."""
    in_out: tuple[int, int]
    """``(in, out)`` widths."""
    stored_out_in: bool
    """True for an ``nn.Linear`` weight ``(out, in)``, False for an ``(in, out)`` one."""


def _flat(classifier: BinaryClassifier) -> Tensor:
    """The one tensor behind the classifier's parameters (its network runs through the passes)."""
    assert classifier._flat is not None
    return classifier._flat


def _flat_layout(classifier: BinaryClassifier) -> tuple[_Layer, ...]:
    """The dense layers of ``classifier``'s network as spans of its flat parameter tensor."""
    assert classifier._layers is not None and classifier._flat is not None
    base = int(classifier._flat.storage_offset())

    def span(t: Tensor) -> tuple[int, int]:
        start = int(t.storage_offset()) - base
        return start, start + int(t.numel())

    layers = []
    for w, b, stored_out_in in classifier._layers:
        out_dim = b.numel()
        layers.append(_Layer(span(w), span(b), (w.numel() // out_dim, out_dim), stored_out_in))
    return tuple(layers)


def _padded(plans: Sequence[RefitPlan], batch: int) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    """Every plan's batches laid out ``(G, K, batch, ...)``, short batches padded with zero-weight rows: inputs,
    labels, weights, rows per batch ``(G, K)`` and minority weights ``(G, K)`` (1 where a plan has no such
    batch)."""
    first = plans[0].inputs
    k_max = max(len(p.batches) for p in plans)
    g = len(plans)
    x = first.new_zeros(g, k_max * batch, *first.shape[1:])
    y = first.new_zeros(g, k_max * batch)
    w = first.new_zeros(g, k_max * batch)
    rows = np.ones((g, k_max), np.float32)
    for i, plan in enumerate(plans):
        lengths = np.array([len(b) for b in plan.batches])
        rows[i, : len(lengths)] = lengths
        # Row j of batch k goes to slot k * batch + j.
        within = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        slot = torch.from_numpy(np.repeat(np.arange(len(lengths)) * batch, lengths) + within).to(first.device)
        index = torch.cat(plan.batches)
        x[i, slot] = plan.inputs[index]
        y[i, slot] = plan.labels[index]
        w[i, slot] = plan.weights[index]
    shape = (g, k_max, batch)
    n_rows = torch.from_numpy(rows).to(first.device)
    # minority_weight of each batch's real rows (every trained batch holds a positive).
    n_pos = y.view(shape).sum(-1)
    pos = (n_rows - n_pos) / n_pos.clamp_min(1.0)
    return x.view(*shape, -1), y.view(shape), w.view(shape), n_rows, pos


class _Stack:
    """The parameters, gradients and Adam state of several classifiers of one layout, a row each, and views of
    the first ``a`` rows by layer."""

    def __init__(self, classifiers: Sequence[BinaryClassifier]) -> None:
        self.layout = _flat_layout(classifiers[0])
        self.flats = [_flat(c) for c in classifiers]
        self.params = torch.stack([f.detach() for f in self.flats])
        self.grads = torch.zeros_like(self.params)
        self.exp_avg = torch.zeros_like(self.params)
        self.exp_avg_sq = torch.zeros_like(self.params)
        self.steps: list[Tensor] = []
        for i, c in enumerate(classifiers):
            assert c._optimizer is not None
            state = c._optimizer.state.get(self.flats[i])
            if state:
                self.exp_avg[i].copy_(state["exp_avg"])
                self.exp_avg_sq[i].copy_(state["exp_avg_sq"])
            zero = torch.zeros((), dtype=torch.float32, device=self.params.device)
            self.steps.append(state["step"].clone() if state else zero)
        self._views: dict[int, _RowViews] = {}

    def rows(self, a: int) -> _RowViews:
        """Views of the first ``a`` rows."""
        if a not in self._views:
            self._views[a] = _RowViews(self, a)
        return self._views[a]

    def write_back(self, classifiers: Sequence[BinaryClassifier]) -> None:
        """Each classifier's parameters, last gradient and Adam state from its row."""
        for i, (c, flat) in enumerate(zip(classifiers, self.flats, strict=True)):
            assert flat.grad is not None and c._optimizer is not None
            flat.detach().copy_(self.params[i])
            flat.grad.copy_(self.grads[i])
            c._optimizer.state[flat] = {
                "step": self.steps[i],
                "exp_avg": self.exp_avg[i].clone(),
                "exp_avg_sq": self.exp_avg_sq[i].clone(),
            }


class _RowViews:
    """A stack's first ``a`` rows: per layer the weights ``(a, in, out)``, biases ``(a, 1, out)`` and their
    gradients in the weights' stored layout; and the rows as Adam's tensor lists."""

    def __init__(self, stack: _Stack, a: int) -> None:
        self.weights: list[Tensor] = []
        self.biases: list[Tensor] = []
        self.weight_grads: list[tuple[Tensor, bool]] = []
        self.bias_grads: list[Tensor] = []
        for layer in stack.layout:
            n_in, n_out = layer.in_out
            stored = (a, n_out, n_in) if layer.stored_out_in else (a, n_in, n_out)
            w = stack.params[:a, slice(*layer.weight)].view(stored)
            self.weights.append(w.transpose(1, 2) if layer.stored_out_in else w)
            self.biases.append(stack.params[:a, slice(*layer.bias)].view(a, 1, n_out))
            self.weight_grads.append(
                (stack.grads[:a, slice(*layer.weight)].view(stored), layer.stored_out_in)
            )
            self.bias_grads.append(stack.grads[:a, slice(*layer.bias)].view(a, 1, n_out))
        self.adam = (
            list(stack.params[:a]),
            list(stack.grads[:a]),
            list(stack.exp_avg[:a]),
            list(stack.exp_avg_sq[:a]),
        )
        """Parameters, gradients and Adam's two moments, a tensor per row."""
        self.steps = stack.steps[:a]


def _train_stacked(
    classifiers: Sequence[BinaryClassifier], plans: Sequence[RefitPlan]
) -> list[dict[str, float]]:
    """Train ``plans`` (one per classifier, networks of one layout, most batches first) as stacked steps."""
    stack = _Stack(classifiers)
    x, y, w, rows, pos = _padded(plans, classifiers[0].cfg.batch_size)
    n_batches = [len(p.batches) for p in plans]
    total = stack.params.new_zeros(len(plans))
    assert classifiers[0]._optimizer is not None
    group = classifiers[0]._optimizer.param_groups[0]
    last = len(stack.layout) - 1
    with torch.no_grad():
        for k in range(n_batches[0]):
            a = sum(n > k for n in n_batches)
            v = stack.rows(a)
            acts = [x[:a, k]]
            for i, (wt, b) in enumerate(zip(v.weights, v.biases, strict=True)):
                out = torch.baddbmm(b, acts[-1], wt)
                acts.append(out.clamp_min_(0.0) if i < last else out)
            logits, yk, wk = acts[-1][..., 0], y[:a, k], w[:a, k]
            pk, nk = pos[:a, k, None], rows[:a, k, None]
            loss = F.binary_cross_entropy_with_logits(logits, yk, weight=wk, pos_weight=pk, reduction="none")
            total[:a] += loss.sum(1).div_(nk[:, 0])
            # The single classifier's ∂loss/∂logits (see BinaryClassifier._step), per stacked row.
            positive = pk * yk
            d = torch.sigmoid(logits).mul_(positive + 1.0 - yk).sub_(positive).mul_(wk).div_(nk).unsqueeze(2)
            for i in range(last, -1, -1):
                gw, stored_out_in = v.weight_grads[i]
                if stored_out_in:
                    torch.bmm(d.transpose(1, 2), acts[i], out=gw)
                else:
                    torch.bmm(acts[i].transpose(1, 2), d, out=gw)
                torch.sum(d, dim=1, keepdim=True, out=v.bias_grads[i])
                if i > 0:
                    d = relu_backward_(torch.bmm(d, v.weights[i].transpose(1, 2)), acts[i])
            fused_adam_step(group, *v.adam, v.steps)
    stack.write_back(classifiers)
    return [plan.finished(float(t)) for plan, t in zip(plans, total, strict=True)]


def refit_together(classifiers: Sequence[BinaryClassifier]) -> list[dict[str, float]]:
    """Each classifier's :meth:`~BinaryClassifier.update`, in order; returns each one's metrics.

    The refits whose networks run through the passes with one layout and batch size, under one fused Adam
    setting, take their gradient steps together; any other refit trains alone.
    """
    plans = [c.plan_refit() for c in classifiers]
    results = {i: plan for i, plan in enumerate(plans) if isinstance(plan, dict)}
    groups: dict[tuple[object, ...], list[tuple[int, RefitPlan]]] = {}
    for i, (c, plan) in enumerate(zip(classifiers, plans, strict=True)):
        if isinstance(plan, dict):
            continue
        if c._layers is None or c._optimizer is None or not fused_kernel_applies(c._optimizer):
            results[i] = c.train(plan)
            continue
        hyper = c._optimizer.param_groups[0]
        key: tuple[object, ...] = (_flat_layout(c), c.cfg.batch_size, plan.inputs.device)
        key += tuple(hyper[k] for k in ("lr", "betas", "eps", "weight_decay"))
        groups.setdefault(key, []).append((i, plan))
    for members in groups.values():
        members.sort(key=lambda member: -len(member[1].batches))
        if len(members) == 1:
            i, plan = members[0]
            results[i] = classifiers[i].train(plan)
            continue
        trained = _train_stacked([classifiers[i] for i, _ in members], [plan for _, plan in members])
        results |= {i: metrics for (i, _), metrics in zip(members, trained, strict=True)}
    return [results[i] for i in range(len(classifiers))]


def update_together(learners: Sequence[InitiationLearner]) -> list[dict[str, float]]:
    """Each learner's ``update``, in order, with the refits of the classifiers among them (inside a gestation
    period or not) taken together by :func:`refit_together`; returns each one's metrics."""
    inner = [learner.learner if isinstance(learner, Gestation) else learner for learner in learners]
    classifiers = {i: learner for i, learner in enumerate(inner) if isinstance(learner, BinaryClassifier)}
    refits = dict(zip(classifiers, refit_together(list(classifiers.values())), strict=True))
    results = []
    for i, (learner, base) in enumerate(zip(learners, inner, strict=True)):
        metrics = refits[i] if i in refits else base.update()
        results.append(learner.tagged(metrics) if isinstance(learner, Gestation) else metrics)
    return results


__all__ = ["refit_together", "update_together"]
