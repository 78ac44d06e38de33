"""The baseline initiation classifier (``binary``), which the IVF-weighted classifier of Eq. 1 extends.

Examples are the states of executed trajectories labelled with the trajectory's outcome. The classifier keeps
the last ``max_positive_trajectories`` successful and ``max_negative_trajectories`` failed trajectories and
minimises a cross-entropy in which the minority class of each batch is upweighted (``pos_weight = n_neg/n_pos``);
batches that hold only one class are skipped.
Subclasses may weight the examples further (:mod:`grasp_affordance.initiation.weighted`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from torch import Tensor, nn

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.base import ThresholdedLearner
from grasp_affordance.initiation.bonus import Bonus
from grasp_affordance.initiation.ivf import evaluate_in_chunks
from grasp_affordance.learning.adam import adam_step, load_adam_state, make_adam
from grasp_affordance.learning.fast.dense import DenseLayer, DensePass, dense_layers
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.networks import (
    Encoder,
    EncoderConfig,
    as_tensor,
    make_encoder,
    mlp,
    seeded_torch,
)
from grasp_affordance.learning.trajectory import Trajectory

ExampleStates = Literal["next_states", "start", "start_and_tail"]

StateView = Callable[[NDArray[Any]], NDArray[Any]]
"""Maps states ``(N, *obs_shape)`` to what the classifier sees (e.g. the last frame of a frame stack)."""


@dataclass(frozen=True)
class ClassifierConfig:
    """Classifier settings; defaults are the authors' robot code (DSC used 3 epochs, batch 128)."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the MLP after the encoder (the same shape as the TD3 critic)."""
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    """How (viewed) observations become features."""
    examples: ExampleStates = "next_states"
    """Which states of a trajectory become examples: every ``next_states`` (authors' robot and accuracy code),
    only the ``start``, or ``start_and_tail`` (deep skill chaining: a success gives ``s_0`` and its last ``tail``
    states, a failure ``s_0`` alone, since only the start is known to have failed)."""
    tail: int = 50
    """``start_and_tail``: states at the end of a successful execution kept as positives (final state included)."""
    max_positive_trajectories: int = 100
    """Successful trajectories kept (oldest dropped first)."""
    max_negative_trajectories: int = 100
    """Failed trajectories kept (oldest dropped first)."""
    reinitialize: bool = True
    """Re-create the network and optimiser from scratch at every refit (authors) instead of warm-starting."""
    epochs: int = 1
    """Passes over the examples per refit."""
    batch_size: int = 32
    """Examples per gradient step; a refit needs at least this many, of both classes, and trains only on
    the batches that hold both."""
    lr: float = 1e-3
    """Adam learning rate."""
    threshold: float = 0.5
    """``decide`` is ``probability + bonus > threshold`` (0.5 optimistic, 0.75 pessimistic)."""

    def __post_init__(self) -> None:
        if self.examples not in ("next_states", "start", "start_and_tail"):
            raise InputError(
                f"examples must be 'next_states', 'start' or 'start_and_tail', got {self.examples!r}"
            )
        for name in (
            "tail",
            "max_positive_trajectories",
            "max_negative_trajectories",
            "epochs",
            "batch_size",
            "lr",
        ):
            if not getattr(self, name) > 0:
                raise InputError(f"ClassifierConfig.{name} must be > 0, got {getattr(self, name)}")
        if not self.hidden or min(self.hidden) < 1:
            raise InputError(f"ClassifierConfig.hidden must be non-empty positive widths, got {self.hidden}")
        if not 0 <= self.threshold <= 1:
            raise InputError(f"ClassifierConfig.threshold must be in [0, 1], got {self.threshold}")


def minority_weight(labels: Tensor) -> Tensor:
    """The per-batch upweighting of positives, ``n_neg / n_pos``, of a batch's 0/1 ``labels`` (last dimension);
    the batch must hold a positive."""
    n_pos = labels.sum(-1)
    return (labels.shape[-1] - n_pos) / n_pos


def _mixed(labels: NDArray[np.bool_], perms: list[NDArray[np.int64]], batch: int) -> NDArray[np.bool_]:
    """Whether each batch of ``batch`` consecutive examples of each permutation holds both classes."""
    starts = np.arange(0, len(labels), batch)
    sizes = np.minimum(batch, len(labels) - starts)
    positives = np.concatenate([np.add.reduceat(labels[perm].astype(np.int64), starts) for perm in perms])
    return (positives > 0) & (positives < np.tile(sizes, len(perms)))


@dataclass(frozen=True)
class RefitPlan:
    """A refit drawn and ready to train: what the network sees of the kept examples, their labels and weights,
    and the batches that hold both classes. The network it trains is already (re)built."""

    inputs: Tensor
    """What the network sees of every kept example, ``(m, *input_shape)``."""
    labels: Tensor
    """1.0 for the examples of successful trajectories, else 0.0, ``(m,)``."""
    weights: Tensor
    """Per-example loss weights before the minority upweighting, ``(m,)``."""
    batches: tuple[Tensor, ...]
    """Indices into the examples of each gradient step's batch, in order."""
    metrics: dict[str, float]
    """The refit's metrics; ``classifier_loss`` is known once the batches are trained (:meth:`finished`)."""

    def finished(self, total_loss: float) -> dict[str, float]:
        """The metrics, given the sum of the batches' losses."""
        return {**self.metrics, "classifier_loss": total_loss / len(self.batches)}


class _ClassifierNet(nn.Module):
    def __init__(self, encoder: Encoder, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.encoder = encoder
        self.head = mlp(encoder.out_dim, hidden, 1)

    def forward(self, obs: Tensor) -> Tensor:
        return self.head(self.encoder(obs))[:, 0]


class BinaryClassifier(ThresholdedLearner):
    """Initiation probability = a classifier of trajectory outcomes (the baseline ``binary`` learner).

    Before the first refit it predicts 1 if it has seen successes but no failures, else 0.
    """

    def __init__(
        self,
        obs_shape: tuple[int, ...],
        cfg: ClassifierConfig | None = None,
        seed: int = 0,
        *,
        bonus: Bonus | None = None,
        view: StateView | None = None,
        device: torch.device | str = "cpu",
        implementation: Literal["passes", "autograd"] = "passes",
    ) -> None:
        """``implementation``: ``passes`` takes the refits' gradient steps through hand-written passes
        (:mod:`grasp_affordance.learning.fast.dense`) where they apply (vector inputs), ``autograd`` as usually
        written (the reference); both compute the same refit to float rounding."""
        self.cfg = cfg or ClassifierConfig()
        self.implementation = implementation
        self.obs_shape = tuple(obs_shape)
        self.bonus = bonus
        """Optimism added to the probability in ``scores`` and ``decide``."""
        self.view = view
        self.device = torch.device(device)
        self._input_shape = self.obs_shape if view is None else view(np.zeros((1, *self.obs_shape)))[0].shape
        self._rng = np.random.default_rng(seed)
        self.positives: deque[NDArray[Any]] = deque(maxlen=self.cfg.max_positive_trajectories)
        self.negatives: deque[NDArray[Any]] = deque(maxlen=self.cfg.max_negative_trajectories)
        self.net: _ClassifierNet | None = None
        self._optimizer: torch.optim.Adam | None = None
        self._layers: list[DenseLayer] | None = None
        """The current network's dense layers where the passes run it (``passes``, vector inputs)."""
        self._passes: dict[int, DensePass] = {}
        """Passes of the current network by batch size."""
        self._flat: Tensor | None = None
        """The one tensor behind the current network's parameters where the passes run it."""

    @property
    def threshold(self) -> float:
        """``decide`` is ``probability + bonus > cfg.threshold``."""
        return self.cfg.threshold

    @property
    def fitted(self) -> bool:
        """True once a refit has trained the network."""
        return self.net is not None

    def observe(self, trajectory: Trajectory) -> None:
        """Keep the trajectory's example states under its outcome."""
        states = self.example_states(trajectory)
        if states.shape[1:] != self.obs_shape:
            raise InputError(f"trajectory states have shape {states.shape[1:]}, expected {self.obs_shape}")
        (self.positives if trajectory.success else self.negatives).append(states.copy())
        if self.bonus is not None:
            self.bonus.observe(trajectory)

    def example_states(self, trajectory: Trajectory) -> NDArray[Any]:
        """The states of ``trajectory`` that become examples under ``cfg.examples``."""
        if self.cfg.examples == "next_states":
            return trajectory.next_observations
        start = trajectory.observations[:1]
        if self.cfg.examples == "start" or not trajectory.success:
            return start
        return np.concatenate([start, trajectory.next_observations[-self.cfg.tail :]])

    def example_weights(self, states: NDArray[Any], labels: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Per-example loss weights before minority upweighting: all 1 for the binary classifier."""
        return np.ones(len(labels))

    def _new_network(self) -> None:
        seed = int(self._rng.integers(2**62))
        built = self.net is not None and self._flat is not None and self._optimizer is not None
        if built and self.device.type == "cpu":
            # Redrawn in place: every layer's reset_parameters, in construction order under the same seed, draws
            # what building the network anew would, without rebuilding the modules, flat tensor and optimiser
            # (about 1 ms a refit at the accuracy runs' sizes). Dense layers only (the passes'), drawn on the CPU
            # as construction draws them.
            assert self.net is not None and self._optimizer is not None
            with seeded_torch(seed):
                for module in self.net.modules():
                    if isinstance(module, nn.Linear):
                        module.reset_parameters()
            self._optimizer.state.clear()
            return
        with seeded_torch(seed):
            encoder = make_encoder(self.cfg.encoder, self._input_shape)
            self.net = _ClassifierNet(encoder, self.cfg.hidden).to(self.device)
        self._passes = {}
        self._layers = None
        if self.implementation == "passes":
            self._layers = dense_layers(self.net.encoder, self.net.head)
        self._flat = None
        if self._layers is not None:
            # One flat tensor: Adam is one kernel.
            self._flat = flatten_parameters(self.net)
            self._optimizer = make_adam([self._flat], self.cfg.lr)
        else:
            self._optimizer = make_adam(list(self.net.parameters()), self.cfg.lr)

    def _inputs(self, states: NDArray[Any]) -> Tensor:
        """What the network sees of ``states``: their view, as a tensor on the device."""
        return as_tensor(states if self.view is None else self.view(states), self.device)

    def _step(self, x: Tensor, y: Tensor, w: Tensor, pos_weight: Tensor) -> Tensor:
        """One gradient step on examples ``x`` with labels ``y``, weights ``w`` and the minority upweighting
        ``pos_weight``; returns the loss."""
        assert self.net is not None and self._optimizer is not None
        if self._layers is None:
            loss = F.binary_cross_entropy_with_logits(self.net(x), y, weight=w, pos_weight=pos_weight)
            self._optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self._optimizer.step()
            return loss.detach()
        n = len(y)
        p = self._passes.get(n)
        if p is None:
            p = self._passes[n] = DensePass(self._layers, n)
        with torch.no_grad():
            p.inputs.copy_(x.reshape(n, -1))
            logits = p.forward()[:, 0]
            loss = F.binary_cross_entropy_with_logits(logits, y, weight=w, pos_weight=pos_weight)
            # ∂/∂x of −w (p y log σ(x) + (1 − y) log(1 − σ(x))), averaged: w (σ(x)(p y + 1 − y) − p y) / n.
            positive = pos_weight * y
            d_logits = torch.sigmoid(logits).mul_(positive + 1.0 - y).sub_(positive).mul_(w).div_(n)
            p.backward(d_logits.unsqueeze(1))
            adam_step(self._optimizer)
        return loss

    def update(self) -> dict[str, float]:
        """Refit on the kept examples (needs ``batch_size`` examples of both classes)."""
        plan = self.plan_refit()
        return plan if isinstance(plan, dict) else self.train(plan)

    def plan_refit(self) -> RefitPlan | dict[str, float]:
        """Draw the refit's batches and weights and (re)build the network, ready to :meth:`train`; or the
        metrics of a refit that has nothing to train on. :meth:`update` is ``train(plan_refit())``; a joint
        refit of several classifiers (:func:`~grasp_affordance.initiation.joint_refit.refit_together`) draws
        the same plans and trains them together."""
        if not self.positives or not self.negatives:
            return {"classifier_trained": 0.0}
        states = np.concatenate([*self.positives, *self.negatives])
        m = len(states)
        labels = np.arange(m) < sum(len(g) for g in self.positives)
        if m < self.cfg.batch_size:
            return {"classifier_trained": 0.0}
        # Batches holding one class are skipped, as in the authors' code: where positives are rare most batches
        # would otherwise be all-negative steps that pull every prediction down.
        y = torch.from_numpy(labels.astype(np.float32)).to(self.device)
        perms = [self._rng.permutation(m) for _ in range(self.cfg.epochs)]
        batches = [
            idx for perm in perms for idx in torch.from_numpy(perm).to(self.device).split(self.cfg.batch_size)
        ]
        mixed = [
            idx for idx, keep in zip(batches, _mixed(labels, perms, self.cfg.batch_size), strict=True) if keep
        ]
        if not mixed:
            return {"classifier_trained": 0.0, "classifier_skipped_batches": float(len(batches))}
        weights = self.example_weights(states, labels)
        if self.cfg.reinitialize or self.net is None:
            self._new_network()
        return RefitPlan(
            inputs=self._inputs(states),
            labels=y,
            weights=torch.from_numpy(weights.astype(np.float32)).to(self.device),
            batches=tuple(mixed),
            metrics={
                "classifier_trained": 1.0,
                "classifier_loss": float("nan"),
                "classifier_examples": float(m),
                "classifier_positive_fraction": float(labels.mean()),
                "classifier_mean_weight": float(weights.mean()),
                "classifier_skipped_batches": float(len(batches) - len(mixed)),
            },
        )

    def train(self, plan: RefitPlan) -> dict[str, float]:
        """Take the gradient steps of ``plan`` (from :meth:`plan_refit`); returns the refit's metrics."""
        assert self.net is not None and self._optimizer is not None
        total = torch.zeros((), device=self.device)
        for idx in plan.batches:
            yb = plan.labels[idx]
            total += self._step(plan.inputs[idx], yb, plan.weights[idx], minority_weight(yb))
        return plan.finished(float(total))

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """Predicted success probability, ``(N,)``."""
        states = self._checked(states)
        net = self.net
        if net is None:
            return np.full(len(states), 1.0 if self.positives and not self.negatives else 0.0)
        return evaluate_in_chunks(lambda s: torch.sigmoid(net(self._inputs(s))), states)

    def state_dict(self) -> dict[str, Any]:
        """Kept examples, network and optimiser (if fitted), random state and the bonus's state."""
        # Examples stay ``(states, None)`` pairs, the layout of checkpoints from when the second slot held the
        # trajectory's goal, so checkpoints written before and after goals went read alike.
        return {
            "positives": [(e.copy(), None) for e in self.positives],
            "negatives": [(e.copy(), None) for e in self.negatives],
            "net": None if self.net is None else self.net.state_dict(),
            "optimizer": None if self._optimizer is None else self._optimizer.state_dict(),
            "rng": self._rng.bit_generator.state,
            "bonus": None if self.bonus is None else self.bonus.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self._load_bonus_state(state, "classifier state and this classifier")
        self.positives.clear()
        self.negatives.clear()
        self.positives.extend(np.asarray(s) for s, _ in state["positives"])
        self.negatives.extend(np.asarray(s) for s, _ in state["negatives"])
        self._rng.bit_generator.state = state["rng"]
        if state["net"] is None:
            self.net, self._optimizer = None, None
        else:
            self._new_network()
            assert self.net is not None and self._optimizer is not None
            self.net.load_state_dict(state["net"])
            # Either implementation's layout (one tensor per parameter, or one flat tensor) loads into either.
            load_adam_state(self._optimizer, state["optimizer"])
            # Building the network drew a seed; the saved stream must continue from where it was.
            self._rng.bit_generator.state = state["rng"]


__all__ = [
    "BinaryClassifier",
    "ClassifierConfig",
    "ExampleStates",
    "RefitPlan",
    "StateView",
    "minority_weight",
]
