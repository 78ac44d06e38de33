"""The Initiation Value Function (Section 3.1): Fitted Q-Evaluation of the option's current policy.

``Q_φ(s, a[, g])`` ends in a sigmoid and is trained with TD(0) on trajectories relabelled with the 0/1 success
cumulant: ``y = c + γ (1 − terminal) Q_target(s', π(s'))``, so that ``V(s) = Q(s, π(s))`` is the probability that
the option succeeds from ``s``. The policy is passed in as a callable and always evaluated as it is now.

Time-outs: the IVF does not see how much of the option's horizon is left. With the paper's timescale γ = 1 a
failed execution that merely ran out of time would bootstrap its last state from the next one, and nothing
would ever pull V toward 0 (measured in FourRooms: predicted size 1.0 against a true size of 0.1). By default
(``timeout_terminal``) the option's end is terminal whatever ended it, so ``V(s₀)`` is the probability of
succeeding within the horizon; the authors' code instead bootstrapped through time-outs with γ = 0.99.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray
from torch import Tensor

from grasp_affordance.errors import InputError
from grasp_affordance.initiation.base import ThresholdedLearner
from grasp_affordance.initiation.bonus import Bonus
from grasp_affordance.initiation.td_head import td_head
from grasp_affordance.learning.adam import adam_step, load_adam_state, make_adam
from grasp_affordance.learning.fast.dense import DensePass, dense_layers
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.networks import (
    CriticEnsemble,
    EncoderConfig,
    as_tensor,
    make_encoder,
    seeded_torch,
)
from grasp_affordance.learning.prioritized import PrioritizedConfig, PrioritizedReplayBuffer
from grasp_affordance.learning.replay import Batch
from grasp_affordance.learning.schedule import UpdateSchedule
from grasp_affordance.learning.trajectory import Trajectory

EVAL_CHUNK = 4096
"""States evaluated per forward pass by :func:`evaluate_in_chunks`."""

Policy = Callable[[Tensor], Tensor]
"""``policy(observations (B, *obs_shape)) -> actions``: ``(B, A)`` floats for
continuous skills (e.g. a TD3 actor), ``(B,)`` integer actions for discrete ones."""


def evaluate_in_chunks(f: Callable[[NDArray[Any]], Tensor], states: NDArray[Any]) -> NDArray[np.float64]:
    """``f`` (states to values ``(n,)``) over ``states`` ``(N, ...)`` in chunks of :data:`EVAL_CHUNK`, without
    gradients: memory stays bounded when weighting tens of thousands of (image) examples."""
    out = np.empty(len(states))
    with torch.no_grad():
        for lo in range(0, len(states), EVAL_CHUNK):
            out[lo : lo + EVAL_CHUNK] = f(states[lo : lo + EVAL_CHUNK]).cpu().numpy()
    return out


@dataclass(frozen=True)
class ActionSpec:
    """The option's action space as the IVF sees it."""

    dim: int
    """Action size for continuous actions; number of actions for discrete ones."""
    discrete: bool = False
    """True for integer actions (Q has one output per action)."""

    def __post_init__(self) -> None:
        if self.dim < 1:
            raise InputError(f"ActionSpec.dim must be >= 1, got {self.dim}")


@dataclass(frozen=True)
class IVFConfig:
    """IVF settings; defaults are Table 5 of the paper (and pfrl's replay defaults the authors used)."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of each Q head (the same shape as the TD3 critic)."""
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    """How observations become features."""
    n_critics: int = 1
    """Number of Q heads; with 2 the value is their minimum (as the authors' AntMaze IVF)."""
    lr: float = 1e-4
    """Adam learning rate."""
    batch_size: int = 32
    """Transitions per gradient step."""
    tau: float = 5e-3
    """Polyak rate of the target network, applied after every gradient step."""
    gamma: float = 1.0
    """Timescale of the cumulant (the paper's 1; the authors' code used 0.99)."""
    timeout_terminal: bool = True
    """Treat an execution's last transition as terminal when it timed out (cumulant 0), so ``V`` is the
    probability of success within the horizon; False bootstraps through time-outs (the authors' code, which
    then needs ``gamma < 1``)."""
    buffer_size: int = 100_000
    """Prioritized replay capacity [transitions]."""
    frame_capacity: int | None = None
    """Image observations only: keep each distinct frame once, in a pool of this many frames
    (:class:`~grasp_affordance.learning.frame_replay.FrameReplayBuffer`); ``None`` stores observations whole."""
    replay: PrioritizedConfig = field(default_factory=lambda: PrioritizedConfig(beta0=1.0))
    """Prioritization settings. β = 1 from the start: when outcomes are stochastic given ``(s, a)``, replaying
    high-error transitions more often pulls ``V`` toward the rarer outcome unless fully corrected (the authors used
    pfrl's β0 = 0.4 annealed over 2e5 samples, and no weights at all)."""
    importance_weights: bool = True
    """Weight the TD loss by the PER importance weights (needed for calibrated probabilities; the authors' code
    did not)."""
    threshold: float = 0.5
    """``decide`` is ``V(s) + bonus > threshold``."""
    learning_starts: int = 64
    """No gradient steps until the replay holds more than this many transitions."""
    updates_per_transition: float = 1.0
    """``update()`` takes this many gradient steps per transition observed since the last update..."""
    min_updates: int = 0
    """...but at least this many (once learning has started)..."""
    max_updates: int = 1000
    """...and at most this many."""
    discrete_readout: Literal["policy", "max"] = "policy"
    """Discrete actions: ``V(s) = Q(s, π(s))`` (``policy``) or ``max_a Q(s, a)`` (``max``, the authors' code)."""

    def __post_init__(self) -> None:
        if self.frame_capacity is not None and self.frame_capacity < 1:
            raise InputError(f"IVFConfig.frame_capacity must be >= 1 or None, got {self.frame_capacity}")
        for name in ("lr", "batch_size", "buffer_size", "n_critics", "max_updates"):
            if not getattr(self, name) > 0:
                raise InputError(f"IVFConfig.{name} must be > 0, got {getattr(self, name)}")
        if not self.hidden or min(self.hidden) < 1:
            raise InputError(f"IVFConfig.hidden must be non-empty positive widths, got {self.hidden}")
        if not 0 < self.tau <= 1:
            raise InputError(f"IVFConfig.tau must be in (0, 1], got {self.tau}")
        if not 0 <= self.gamma <= 1:
            raise InputError(f"IVFConfig.gamma must be in [0, 1], got {self.gamma}")
        if not 0 <= self.threshold <= 1:
            raise InputError(f"IVFConfig.threshold must be in [0, 1], got {self.threshold}")
        if self.learning_starts < 0 or self.updates_per_transition < 0:
            raise InputError("IVFConfig.learning_starts and updates_per_transition must be >= 0")
        if not 0 <= self.min_updates <= self.max_updates:
            raise InputError(
                f"need 0 <= min_updates <= max_updates, got {self.min_updates}, {self.max_updates}"
            )
        if self.discrete_readout not in ("policy", "max"):
            raise InputError(f"discrete_readout must be 'policy' or 'max', got {self.discrete_readout!r}")

    @property
    def schedule(self) -> UpdateSchedule:
        """``updates_per_transition`` with its floor and cap; part steps round up. The IVF waits for *more*
        than ``learning_starts`` transitions, hence the ``+ 1``."""
        return UpdateSchedule.per_transition(
            self.updates_per_transition,
            self.learning_starts + 1,
            min_steps=self.min_updates,
            max_steps=self.max_updates,
            round_up=True,
        )


class InitiationValueFunction(ThresholdedLearner):
    """FQE of ``policy`` on the success cumulant, with prioritized replay and a Polyak target network.

    ``scores`` is ``V(s)`` plus the optional ``bonus`` (which may be set after construction, e.g. a
    :class:`~grasp_affordance.initiation.bonus.CompetenceProgressBonus` on this IVF).
    """

    def __init__(
        self,
        obs_shape: tuple[int, ...],
        action: ActionSpec,
        policy: Policy,
        cfg: IVFConfig | None = None,
        seed: int = 0,
        bonus: Bonus | None = None,
        obs_dtype: DTypeLike = np.float32,
        device: torch.device | str = "cpu",
        implementation: Literal["passes", "autograd"] = "passes",
    ) -> None:
        """``implementation``: ``passes`` takes the gradient steps through hand-written passes
        (:mod:`grasp_affordance.learning.fast.dense`, with :mod:`~grasp_affordance.initiation.td_head` between
        them) where they apply (discrete actions, one critic, vector inputs, the CPU), ``autograd`` as usually
        written (the reference); both compute the same step to float rounding."""
        self.cfg = cfg or IVFConfig()
        self.obs_shape = tuple(obs_shape)
        self.action = action
        self.policy = policy
        """The option policy being evaluated (called on tensors, never trained here)."""
        self.bonus = bonus
        """Optimism added to ``V`` in ``scores`` and ``decide``."""
        self.device = torch.device(device)
        self._rng = np.random.default_rng(seed)
        act_in = 0 if action.discrete else action.dim
        n_out = action.dim if action.discrete else 1

        def critic() -> CriticEnsemble:
            encoder = make_encoder(self.cfg.encoder, self.obs_shape)
            return CriticEnsemble(encoder, act_in, self.cfg.hidden, self.cfg.n_critics, n_out).to(self.device)

        with seeded_torch(seed):
            self.q, self.q_target = critic(), critic()
        self.q_target.load_state_dict(self.q.state_dict())
        self.q_target.requires_grad_(False)
        online, target = (dense_layers(net.encoder, net.heads) for net in (self.q, self.q_target))
        self._passes: tuple[DensePass, DensePass] | None = None
        cpu = self.device.type == "cpu"  # the TD head is a compiled loop over CPU memory
        if (
            implementation == "passes"
            and action.discrete
            and cpu
            and online is not None
            and target is not None
        ):
            # One flat tensor per network: Adam and the Polyak update are one kernel each.
            self._online: list[Tensor] = [flatten_parameters(self.q)]
            self._targets: list[Tensor] = [flatten_parameters(self.q_target, with_grad=False)]
            b = self.cfg.batch_size
            self._passes = (DensePass(online, b), DensePass(target, b))
            self._head_buffers = (torch.empty(b), torch.empty(b), torch.empty(b, action.dim))
            """Errors ``(B,)``, TD errors ``(B,)`` and ∂L/∂logits ``(B, A)`` of :func:`td_head`."""
            self._unit_weights, self._no_actions = torch.ones(b), torch.empty(0, dtype=torch.int64)
        else:
            self._online, self._targets = list(self.q.parameters()), list(self.q_target.parameters())
        self.optimizer = make_adam(self._online, self.cfg.lr)
        self.replay = PrioritizedReplayBuffer(
            self.cfg.buffer_size,
            self.obs_shape,
            () if action.discrete else (action.dim,),
            self.cfg.replay,
            obs_dtype=obs_dtype,
            action_dtype=np.int64 if action.discrete else np.float32,
            frame_capacity=self.cfg.frame_capacity,
        )
        self.pending = 0
        """Transitions observed since the last ``update``."""
        self.n_updates = 0
        """Gradient steps taken so far."""

    @property
    def threshold(self) -> float:
        """``decide`` is ``V(s) + bonus > cfg.threshold``."""
        return self.cfg.threshold

    def observe(self, trajectory: Trajectory) -> None:
        """Store the trajectory relabelled with the success cumulant (cut after its first success)."""
        relabelled = trajectory.relabelled_with_cumulant(self.cfg.timeout_terminal)
        if len(relabelled):
            self.replay.add_trajectory(relabelled)
            self.pending += len(relabelled)
        if self.bonus is not None:
            self.bonus.observe(trajectory)

    def n_updates_due(self) -> int:
        """Gradient steps the next ``update()`` will take."""
        return self.cfg.schedule.due(self.pending, len(self.replay))

    def update(self) -> dict[str, float]:
        """Take the gradient steps due (see :meth:`n_updates_due`); returns the mean TD loss."""
        n = self.n_updates_due()
        self.pending = 0
        if n == 0:
            return {"ivf_updates": 0.0}
        total = torch.zeros((), device=self.device)
        for _ in range(n):
            total += self._step()
        return {"ivf_updates": float(n), "ivf_loss": float(total) / n}

    def _values(self, net: CriticEnsemble, obs: Tensor) -> Tensor:
        """``min_k Q_k(s, π(s))`` ``(B,)`` from ``net``."""
        if self.action.discrete:
            q = torch.sigmoid(net(obs, None))
            if self.cfg.discrete_readout == "max":
                return q.amax(dim=2).amin(dim=0)
            a = self.policy(obs).long().view(1, -1, 1).expand(q.shape[0], -1, 1)
            return q.gather(2, a)[:, :, 0].amin(dim=0)
        return torch.sigmoid(net(obs, self.policy(obs)))[:, :, 0].amin(dim=0)

    def _step(self) -> Tensor:
        batch = self.replay.sample(self.cfg.batch_size, self._rng, self.device)
        step = self._step_autograd if self._passes is None else self._step_passes
        loss, td = step(batch)
        self.replay.update_priorities(batch.indices, td.cpu().numpy())
        self.n_updates += 1
        return loss

    def _step_autograd(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """The gradient step as usually written (the reference): the loss and the TD errors ``(B,)``."""
        cfg = self.cfg
        with torch.no_grad():
            next_v = self._values(self.q_target, batch.next_observations)
            target = batch.rewards + cfg.gamma * (1.0 - batch.terminals) * next_v
        if self.action.discrete:
            logits = self.q(batch.observations, None)
            index = batch.actions.long().view(1, -1, 1).expand(logits.shape[0], -1, 1)
            q = torch.sigmoid(logits.gather(2, index)[:, :, 0])
        else:
            q = torch.sigmoid(self.q(batch.observations, batch.actions)[:, :, 0])
        errors = (q - target).square()
        if cfg.importance_weights and batch.weights is not None:
            errors = errors * batch.weights
        loss = errors.mean(dim=1).sum()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        adam_step(self.optimizer)
        with torch.no_grad():
            torch._foreach_lerp_(self._targets, self._online, cfg.tau)
            td = (target - q.detach().amin(dim=0)).abs()
        return loss.detach(), td

    def _step_passes(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """The same step through the hand-written passes (discrete actions, one critic)."""
        assert self._passes is not None
        cfg, (online, target_net) = self.cfg, self._passes
        b = cfg.batch_size
        errors, td, d_logits = self._head_buffers
        with torch.no_grad():
            target_net.inputs.copy_(batch.next_observations.reshape(b, -1))
            next_logits = target_net.forward()
            next_actions = (
                self._no_actions
                if cfg.discrete_readout == "max"
                else self.policy(batch.next_observations).long()
            )
            online.inputs.copy_(batch.observations.reshape(b, -1))
            logits = online.forward()
            weights = (
                batch.weights if cfg.importance_weights and batch.weights is not None else self._unit_weights
            )
            td_head(
                next_logits.numpy(),
                next_actions.numpy(),
                batch.rewards.numpy(),
                batch.terminals.numpy(),
                np.float32(cfg.gamma),
                logits.numpy(),
                batch.actions.long().numpy(),
                weights.numpy(),
                errors.numpy(),
                td.numpy(),
                d_logits.numpy(),
            )
            online.backward(d_logits)
            adam_step(self.optimizer)
            torch._foreach_lerp_(self._targets, self._online, cfg.tau)
        return errors.mean(), td.clone()

    def _evaluate(self, net: CriticEnsemble, states: NDArray[Any]) -> NDArray[np.float64]:
        states = self._checked(states)
        return evaluate_in_chunks(lambda s: self._values(net, as_tensor(s, self.device)), states)

    def value(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """``V(s) = Q(s, π(s))`` from the online network, ``(N,)`` in ``[0, 1]``.

        The policy is called once per state: for a stochastic policy this is a one-sample readout.
        """
        return self._evaluate(self.q, states)

    def target_value(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """``V(s)`` from the target network (the slow average used by the competence bonus), ``(N,)``."""
        return self._evaluate(self.q_target, states)

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        """The initiation probability without bonus: :meth:`value`, ``(N,)``."""
        return self.value(states)

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimiser, replay, random state, counters and the bonus's state."""
        return {
            "q": self.q.state_dict(),
            "q_target": self.q_target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "replay": self.replay.state_dict(),
            "rng": self._rng.bit_generator.state,
            "pending": self.pending,
            "n_updates": self.n_updates,
            "bonus": None if self.bonus is None else self.bonus.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self._load_bonus_state(state, "IVF state and this IVF")
        try:
            self.q.load_state_dict(state["q"])
            self.q_target.load_state_dict(state["q_target"])
        except RuntimeError as exc:
            raise InputError(f"IVF state does not fit this network: {str(exc).splitlines()[0]}") from exc
        # Either implementation's layout (one tensor per parameter, or one flat tensor) loads into either.
        load_adam_state(self.optimizer, state["optimizer"])
        self.replay.load_state_dict(state["replay"])
        self._rng.bit_generator.state = state["rng"]
        self.pending = int(state["pending"])
        self.n_updates = int(state["n_updates"])


class SharedIVF:
    """One option's initiation set read from an IVF that several options share (the ``ivf`` learner of hrl):
    ``V(s) (+ bonus) > T``. Feeding, training and saving the IVF belong to its owner (one goal-conditioned IVF
    for all options, like their policy), so this view does none of it."""

    def __init__(self, ivf: InitiationValueFunction) -> None:
        self.ivf = ivf

    def observe(self, trajectory: Trajectory) -> None:
        """Nothing: the owner gives every trajectory to the shared IVF once."""

    def update(self) -> dict[str, float]:
        """Nothing: the owner updates the shared IVF."""
        return {}

    def probability(self, states: NDArray[Any]) -> NDArray[np.float64]:
        return self.ivf.probability(states)

    def scores(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        return self.ivf.scores(states, starts)

    def decide(self, states: NDArray[Any], starts: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        return self.ivf.decide(states, starts)

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore: the owner saves the shared IVF once."""


__all__ = ["ActionSpec", "IVFConfig", "InitiationValueFunction", "Policy", "SharedIVF"]
