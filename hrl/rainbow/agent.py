"""Rainbow (Hessel et al., 2018) for discrete actions: C51, dueling, double Q, noisy nets, n-step, PER.

The agent sees one input array per state; goal conditioning (a UVFA) is the caller stacking the goal onto the
state (extra image channels or extra features), so one agent serves every option.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray
from torch import Tensor

from grasp_affordance.errors import InputError
from grasp_affordance.learning.adam import load_adam_state, make_adam
from grasp_affordance.learning.networks import EncoderConfig, as_tensor, make_encoder, seeded_torch
from grasp_affordance.learning.prioritized import PrioritizedConfig, PrioritizedReplayBuffer
from grasp_affordance.learning.replay import Batch
from grasp_affordance.learning.schedule import UpdateSchedule
from grasp_affordance.learning.trajectory import Trajectory
from hrl.rainbow.network import DuelingDistributionalQ
from hrl.rainbow.noisy import noisy_layers, reset_all_noise
from hrl.rainbow.nstep import nstep_targets
from hrl.rainbow.passes import RainbowPasses, supports_passes
from hrl.rainbow.projection import project_distribution


def _rainbow_replay() -> PrioritizedConfig:
    # pfrl's Rainbow: α 0.5, β 0.4 → 1; priorities are cross-entropy losses, which are not bounded by 1.
    return PrioritizedConfig(alpha=0.5, beta0=0.4, beta_steps=125_000, epsilon=0.01, max_error=1e3)


@dataclass(frozen=True)
class RainbowConfig:
    """Rainbow settings: Table 4 (replay 3e5, start 1024, lr 1e-4) and the authors' pfrl set-up otherwise."""

    encoder: EncoderConfig | None = None
    """Feature extractor; ``None`` picks an MLP (256) for vector inputs and the Nature CNN for images."""
    hidden: int = 256
    """Width of the hidden noisy layer of each dueling stream."""
    n_atoms: int = 51
    """Atoms of the return distribution."""
    v_min: float = -10.0
    """Lowest support atom."""
    v_max: float = 10.0
    """Highest support atom."""
    noisy_sigma0: float = 0.5
    """Initial noise scale σ0 of the factorised noisy layers (exploration; there is no ε-greedy)."""
    n_step: int = 3
    """Steps of the multi-step return."""
    gamma: float = 0.99
    """Discount."""
    lr: float = 1e-4
    """Adam learning rate (Table 4)."""
    adam_eps: float = 1.5e-4
    """Adam's ε."""
    batch_size: int = 32
    """Transitions per gradient step."""
    buffer_size: int = 300_000
    """Replay capacity [transitions] (Table 4)."""
    frame_capacity: int | None = None
    """Image inputs only: keep each distinct frame once, in a pool of this many frames
    (:class:`~grasp_affordance.learning.frame_replay.FrameReplayBuffer`); ``None`` stores inputs whole."""
    learning_starts: int = 1024
    """No gradient steps until the replay holds this many transitions (Table 4's replay start size)."""
    update_every: int = 4
    """One gradient step per this many transitions observed."""
    max_updates: int | None = None
    """Cap on the gradient steps one ``update()`` takes (``None``: no cap). A CPU budget knob."""
    target_sync_transitions: int = 32_000
    """Copy the online network to the target each time this many more transitions have been observed (pfrl's
    ``target_update_interval`` of 32k agent steps). Counted in transitions, not gradient steps, so that a cap
    on the steps per sweep (``max_updates``) does not also freeze the target."""
    replay: PrioritizedConfig = field(default_factory=_rainbow_replay)
    """Prioritized replay settings."""
    implementation: Literal["passes", "autograd"] = "passes"
    """``passes``: the gradient step through hand-written forward and backward passes (:mod:`hrl.rainbow.passes`;
    vector inputs only, images use autograd either way); ``autograd``: the step as usually written, the
    reference. Both compute the same update, up to float rounding."""

    def __post_init__(self) -> None:
        if self.implementation not in ("passes", "autograd"):
            raise InputError(
                f"RainbowConfig.implementation must be 'passes' or 'autograd', got {self.implementation!r}"
            )
        for name in (
            "hidden",
            "n_step",
            "batch_size",
            "buffer_size",
            "update_every",
            "target_sync_transitions",
        ):
            if getattr(self, name) < 1:
                raise InputError(f"RainbowConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.n_atoms < 2 or not self.v_min < self.v_max:
            raise InputError(
                f"need n_atoms >= 2 and v_min < v_max, got {self.n_atoms}, {self.v_min}, {self.v_max}"
            )
        if not 0 <= self.gamma <= 1 or not self.lr > 0 or not self.adam_eps > 0 or self.noisy_sigma0 < 0:
            raise InputError("RainbowConfig needs gamma in [0, 1], lr > 0, adam_eps > 0, noisy_sigma0 >= 0")
        if self.frame_capacity is not None and self.frame_capacity < 1:
            raise InputError(f"RainbowConfig.frame_capacity must be >= 1 or None, got {self.frame_capacity}")
        if self.learning_starts < 0 or (self.max_updates is not None and self.max_updates < 0):
            raise InputError("RainbowConfig.learning_starts and max_updates must be >= 0")

    @property
    def schedule(self) -> UpdateSchedule:
        """One step per ``update_every`` transitions, capped at ``max_updates``; part steps are dropped."""
        return UpdateSchedule(
            Fraction(1, self.update_every), self.learning_starts, max_steps=self.max_updates
        )


def default_encoder(input_shape: tuple[int, ...]) -> EncoderConfig:
    """An MLP for vectors, the Nature CNN (FC 512) for ``(C, H, W)`` images."""
    if len(input_shape) == 3:
        return EncoderConfig(kind="cnn", cnn_features=512)
    return EncoderConfig(kind="mlp", hidden=(256,))


class Rainbow:
    """The agent: ``act`` explores with noisy weights, ``greedy`` uses the mean weights."""

    def __init__(
        self,
        input_shape: tuple[int, ...],
        n_actions: int,
        cfg: RainbowConfig | None = None,
        seed: int = 0,
        input_dtype: DTypeLike = np.float32,
        device: torch.device | str = "cpu",
    ) -> None:
        self.cfg = cfg or RainbowConfig()
        self.input_shape = tuple(input_shape)
        self.n_actions = n_actions
        self.device = torch.device(device)
        enc = self.cfg.encoder or default_encoder(self.input_shape)
        c = self.cfg

        def network() -> DuelingDistributionalQ:
            encoder = make_encoder(enc, self.input_shape)
            return DuelingDistributionalQ(encoder, n_actions, c.n_atoms, c.hidden, c.noisy_sigma0).to(device)

        with seeded_torch(seed):
            self.online, self.target = network(), network()
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self._online_noisy, self._target_noisy = noisy_layers(self.online), noisy_layers(self.target)
        self.support = torch.linspace(c.v_min, c.v_max, c.n_atoms, device=self.device)
        self._passes: RainbowPasses | None = None
        if c.implementation == "passes" and supports_passes(self.online):
            self._passes = RainbowPasses(
                self.online, self.target, c.batch_size, self.support, c.lr, c.adam_eps
            )
        self.optimizer = (
            self._passes.optimizer
            if self._passes is not None
            else make_adam(list(self.online.parameters()), c.lr, c.adam_eps)
        )
        """Adam over the online network: one tensor per parameter (``autograd``) or one flat tensor (``passes``)."""
        self.replay = PrioritizedReplayBuffer(
            c.buffer_size,
            self.input_shape,
            (),
            c.replay,
            obs_dtype=input_dtype,
            action_dtype=np.int64,
            frame_capacity=c.frame_capacity,
        )
        self._discounts = np.zeros(c.buffer_size, dtype=np.float32)
        self._rng = np.random.default_rng(seed)
        self._noise = torch.Generator(device=self.device)
        self._noise.manual_seed(seed + 1)
        self.pending = 0
        """Transitions observed since the last ``update``."""
        self.n_updates = 0
        """Gradient steps taken so far."""
        self.n_observed = 0
        """Transitions observed so far (the clock of the target sync)."""
        self.n_target_syncs = 0
        """Target copies made so far."""
        self._rows = torch.arange(c.batch_size, device=self.device)
        """``0 .. batch_size - 1``: the row index of every step's batch, made once."""

    def _q(self, net: DuelingDistributionalQ, obs: Tensor) -> Tensor:
        return (net(obs) * self.support).sum(dim=2)

    def act(self, states: NDArray[Any]) -> NDArray[np.int64]:
        """Exploring actions ``(B,)``: argmax of the expected return under freshly drawn noise."""
        reset_all_noise(self._online_noisy, self._noise)
        with torch.no_grad():
            q = self._q(self.online, as_tensor(np.asarray(states), self.device))
        return q.argmax(dim=1).cpu().numpy().astype(np.int64)

    def greedy(self, states: Tensor) -> Tensor:
        """Noise-free greedy actions ``(B,)`` on goal-stacked tensors (the policy the IVF evaluates)."""
        if self._passes is not None:
            return self._passes.greedy(states)
        self.online.eval()
        try:
            with torch.no_grad():
                return self._q(self.online, states.to(self.device)).argmax(dim=1)
        finally:
            self.online.train()

    def observe(self, trajectory: Trajectory) -> None:
        """Store the trajectory's n-step transitions (reward: ``trajectory.rewards``)."""
        if len(trajectory) == 0:
            return
        c = self.cfg
        nt = nstep_targets(trajectory.rewards, trajectory.terminals, c.n_step, c.gamma)
        slots = self.replay.add_batch(
            trajectory.observations,
            np.asarray(trajectory.actions, dtype=np.int64),
            nt.returns,
            trajectory.next_observations[nt.bootstrap],
            (nt.discounts == 0).astype(np.float32),
        )
        self._discounts[slots] = nt.discounts[len(nt.discounts) - len(slots) :]
        self.pending += len(trajectory)
        self.n_observed += len(trajectory)

    def n_updates_due(self) -> int:
        """Gradient steps the next ``update()`` takes."""
        return self.cfg.schedule.due(self.pending, len(self.replay))

    def update(self) -> dict[str, float]:
        """Take the gradient steps due (transitions seen before learning starts earn none); returns the mean loss."""
        n = self.n_updates_due()
        self.pending = 0
        total = 0.0
        for _ in range(n):
            total += self._step()
        # Updates come in batches after rollouts, so the sync runs after them, once per interval crossed.
        due_syncs = self.n_observed // self.cfg.target_sync_transitions
        if n and due_syncs > self.n_target_syncs:
            self.target.load_state_dict(self.online.state_dict())
            self.n_target_syncs = due_syncs
        if n == 0:
            return {"policy_updates": 0.0}
        return {
            "policy_updates": float(n),
            "policy_loss": total / n,
            "target_syncs": float(self.n_target_syncs),
        }

    def _step(self) -> float:
        c = self.cfg
        batch = self.replay.sample(c.batch_size, self._rng, self.device)
        discounts = torch.from_numpy(self._discounts[batch.indices]).to(self.device)
        weights = batch.weights if batch.weights is not None else torch.ones(c.batch_size, device=self.device)
        if self._passes is None:
            reset_all_noise(self._online_noisy, self._noise)
            reset_all_noise(self._target_noisy, self._noise)
            losses = self._step_autograd(batch, discounts, weights)
        else:
            losses = self._passes.step(batch, discounts, weights, self._noise)
        self.replay.update_priorities(batch.indices, losses.cpu().numpy())
        self.n_updates += 1
        return float((weights * losses).mean())

    def _step_autograd(self, batch: Batch, discounts: Tensor, weights: Tensor) -> Tensor:
        """The gradient step as usually written (the reference); returns the per-transition losses ``(B,)``."""
        b, rows = self.cfg.batch_size, self._rows
        # One online pass over s and s' (same noise): s' rows pick the double-Q action, s rows are trained.
        log_all = self.online.log_probs(torch.cat([batch.observations, batch.next_observations]))
        with torch.no_grad():
            best = (log_all[b:].exp() * self.support).sum(dim=2).argmax(dim=1)
            next_probs = self.target(batch.next_observations)[rows, best]
            target = project_distribution(next_probs, batch.rewards, discounts, self.support)
        log_p = log_all[:b][rows, batch.actions.long()]
        losses = -(target * log_p).sum(dim=1)
        loss = (weights * losses).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return losses.detach()

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimiser, replay (with per-slot discounts), random states and counters."""
        n = len(self.replay)
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            # A copy: Adam's load_state_dict keeps the given moment tensors, which would then be shared.
            "optimizer": copy.deepcopy(self.optimizer.state_dict()),
            "replay": self.replay.state_dict(),
            "discounts": self._discounts[:n].copy(),
            "rng": self._rng.bit_generator.state,
            "noise": self._noise.get_state(),
            "pending": self.pending,
            "n_updates": self.n_updates,
            "n_observed": self.n_observed,
            "n_target_syncs": self.n_target_syncs,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        try:
            self.online.load_state_dict(state["online"])
            self.target.load_state_dict(state["target"])
        except RuntimeError as exc:
            raise InputError(f"Rainbow state does not fit this network: {str(exc).splitlines()[0]}") from exc
        # Either implementation's layout (one tensor per parameter, or one flat tensor) loads into either.
        load_adam_state(self.optimizer, state["optimizer"])
        self.replay.load_state_dict(state["replay"])
        d = np.asarray(state["discounts"], dtype=np.float32)
        self._discounts[: len(d)] = d
        self._rng.bit_generator.state = state["rng"]
        self._noise.set_state(state["noise"])
        self.pending = int(state["pending"])
        self.n_updates = int(state["n_updates"])
        self.n_observed = int(state["n_observed"])
        self.n_target_syncs = int(state["n_target_syncs"])


__all__ = ["Rainbow", "RainbowConfig", "default_encoder"]
