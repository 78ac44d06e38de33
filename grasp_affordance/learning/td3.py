"""TD3 (Fujimoto et al., 2018, Algorithm 1) for vector observations.

:meth:`TD3.update` is the update as the paper writes it, in plain torch: autograd and ``torch.optim.Adam``.
``TD3Config.implementation`` says who computes it:

- ``autograd``: that code, top to bottom. Change the networks here (a LayerNorm, another activation) and it keeps
  working.
- ``passes``: the same update through hand-written forward and backward passes (:mod:`grasp_affordance.learning
  .fast.td3`), tested against ``autograd`` to float rounding, for the MLPs this class builds.

``passes`` is the default while ``bench`` shows it faster on whole training steps. Measured side by side at
1 torch thread on a 2-core machine loaded by two training runs (``docs/bench.md``): 1.24-1.27× the plain
update's updates per second (``bench td3``), 1.15-1.31× its training loop's steps per second (``bench train``'s
two loops, three runs).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.adam import load_adam_state
from grasp_affordance.learning.fast.td3 import TD3Passes
from grasp_affordance.learning.networks import Actor, CriticEnsemble, FlattenEncoder, seeded_torch
from grasp_affordance.learning.replay import Batch, ReplayBuffer
from grasp_affordance.learning.schedule import UpdateSchedule

_NETWORKS = ("actor", "critic", "actor_target", "critic_target")
"""The agent's networks, by attribute name (and ``state_dict`` key)."""
_OPTIMIZERS = ("actor_optimizer", "critic_optimizer")
"""Its optimisers, likewise."""


@dataclass(frozen=True)
class TD3Config:
    """TD3 settings; defaults are Table 2 of the paper plus Fujimoto's TD3 defaults it does not list."""

    buffer_size: int = 1_000_000
    """Replay capacity [transitions]."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the twin critics."""
    tau: float = 5e-3
    """Polyak rate of the target networks: ``θ' ← (1 − τ) θ' + τ θ``."""
    batch_size: int = 256
    """Transitions per gradient step."""
    updates_per_step: int = 1
    """Gradient steps per stored transition: per environment step in the manipulation runs; DSC stores each
    step twice (pursued and hindsight goal), as the authors' code did (see :attr:`schedule`)."""
    gamma: float = 0.99
    """Discount factor."""
    policy_noise: float = 0.2
    """Std of the target-policy smoothing noise, in units of ``max_action``."""
    noise_clip: float = 0.5
    """Target smoothing noise is clipped to ``±noise_clip · max_action``."""
    policy_delay: int = 2
    """The actor and the targets are updated once every this many critic updates."""
    exploration_sigma: float = 0.05
    """Std of the Gaussian exploration noise in units of ``max_action`` (the robot runs used 0.05; the DSC
    AntMaze runs 0.1)."""
    learning_starts: int = 1024
    """The runner starts gradient steps once the replay holds this many transitions."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the actor and of each critic."""
    max_action: float = 1.0
    """Actions lie in ``[-max_action, max_action]``."""
    implementation: Literal["passes", "autograd"] = "passes"
    """Who computes the update: ``autograd``, the plain code of :meth:`TD3.update`; ``passes``, hand-written
    forward and backward passes of the same update (speeds: ``docs/bench.md``)."""
    target_range: tuple[float, float] | None = None
    """Clip the TD target ``r + γ(1 − d)·min Q'`` into ``[low, high]``, the discounted returns the task can give
    (as HER clips its targets): an overestimating critic then cannot bootstrap past a return no episode can
    earn. ``None``: no clip, as in the paper. The runner fills it from the task's reward
    (``TrainConfig.clip_targets``)."""
    critic_layer_norm: bool = False
    """Layer-normalise the critics' hidden layers (before each ReLU). Off in the paper; a known remedy for a
    critic that runs away from its returns (here: some 5000-episode LEVER seeds overestimated tenfold)."""

    def __post_init__(self) -> None:
        positive = {
            "buffer_size": self.buffer_size,
            "actor_lr": self.actor_lr,
            "critic_lr": self.critic_lr,
            "batch_size": self.batch_size,
            "updates_per_step": self.updates_per_step,
            "policy_delay": self.policy_delay,
            "max_action": self.max_action,
        }
        for name, value in positive.items():
            if not value > 0:
                raise InputError(f"TD3Config.{name} must be > 0, got {value}")
        if not 0 < self.tau <= 1:
            raise InputError(f"TD3Config.tau must be in (0, 1], got {self.tau}")
        if not 0 <= self.gamma <= 1:
            raise InputError(f"TD3Config.gamma must be in [0, 1], got {self.gamma}")
        for name in ("policy_noise", "noise_clip", "exploration_sigma", "learning_starts"):
            value = getattr(self, name)
            if value < 0:
                raise InputError(f"TD3Config.{name} must be >= 0, got {value}")
        if self.target_range is not None:
            low, high = self.target_range
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise InputError(
                    f"TD3Config.target_range must be finite (low, high) with low < high, got {self.target_range}"
                )
        if not self.hidden or min(self.hidden) < 1:
            raise InputError(f"TD3Config.hidden must be non-empty positive widths, got {self.hidden}")
        if self.implementation not in ("passes", "autograd"):
            raise InputError(
                f"TD3Config.implementation must be 'passes' or 'autograd', got {self.implementation!r}"
            )

    @property
    def schedule(self) -> UpdateSchedule:
        """``updates_per_step`` steps for each transition stored once the replay holds ``learning_starts``."""
        return UpdateSchedule(Fraction(self.updates_per_step), self.learning_starts)


class TD3:
    """Twin-delayed DDPG agent with ``obs_dim``-D observations and ``act_dim``-D actions.

    ``actor`` is usable directly as a policy for the IVF: ``actor(obs (B, obs_dim)) -> actions (B, act_dim)``.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        cfg: TD3Config | None = None,
        seed: int = 0,
        device: torch.device | str = "cpu",
    ) -> None:
        if obs_dim < 1 or act_dim < 1:
            raise InputError(f"need obs_dim >= 1 and act_dim >= 1; got {obs_dim}, {act_dim}")
        self.cfg = cfg or TD3Config()
        self.obs_dim = obs_dim
        self.act_dim = act_dim
        self.device = torch.device(device)
        with seeded_torch(seed):
            self.actor = Actor(FlattenEncoder((obs_dim,)), act_dim, self.cfg.hidden, self.cfg.max_action)
            self.critic = CriticEnsemble(
                FlattenEncoder((obs_dim,)),
                act_dim,
                self.cfg.hidden,
                n_critics=2,
                layer_norm=self.cfg.critic_layer_norm,
            )
        self.actor.to(self.device)
        self.critic.to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.noise_generator = torch.Generator(device=self.device)
        """The stream of the target-policy smoothing noise."""
        self.noise_generator.manual_seed(seed + 1)
        self.n_updates = 0
        """Critic updates done so far (the actor is updated when this is a multiple of ``policy_delay``)."""
        self._passes = TD3Passes(self) if self.cfg.implementation == "passes" else None
        if self._passes is None:
            self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=self.cfg.actor_lr)
            self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=self.cfg.critic_lr)
        else:
            self.actor_optimizer = self._passes.actor_optimizer
            self.critic_optimizer = self._passes.critic_optimizer

    def make_replay(self) -> ReplayBuffer:
        """An empty replay buffer with this agent's shapes and ``cfg.buffer_size``."""
        return ReplayBuffer(self.cfg.buffer_size, (self.obs_dim,), (self.act_dim,))

    def act(self, obs: NDArray[Any], explore: bool, rng: np.random.Generator) -> NDArray[np.float32]:
        """Action(s) for ``obs`` ``(obs_dim,)`` or ``(N, obs_dim)``; with ``explore`` Gaussian noise is added."""
        single = np.ndim(obs) == 1
        obs_t = torch.as_tensor(np.atleast_2d(obs), dtype=torch.float32, device=self.device)
        if self._passes is not None:
            action_t = self._passes.policy(obs_t)
        else:
            with torch.no_grad():
                action_t = self.actor(obs_t)
        action = action_t.cpu().numpy()
        if explore:
            m = self.cfg.max_action
            action += rng.normal(0.0, self.cfg.exploration_sigma * m, action.shape)
            np.clip(action, -m, m, out=action)
        return action[0] if single else action

    def update(self, batch: Batch) -> dict[str, float]:
        """One critic step (and, every ``policy_delay`` steps, an actor step and target update): the loop body of
        Algorithm 1 after sampling the minibatch."""
        cfg = self.cfg
        m = cfg.max_action
        self.n_updates += 1
        actor_step = self.n_updates % cfg.policy_delay == 0
        if self._passes is not None:
            return self._passes.update(batch, actor_step)
        obs, actions = batch.observations, batch.actions
        with torch.no_grad():
            # Target policy smoothing: a' = clip(π'(s') + clip(ε, −c, c), −m, m) with ε ~ N(0, σ).
            noise = torch.randn(actions.shape, generator=self.noise_generator, device=self.device) * (
                cfg.policy_noise * m
            )
            noise = noise.clamp(-cfg.noise_clip * m, cfg.noise_clip * m)
            next_actions = (self.actor_target(batch.next_observations) + noise).clamp(-m, m)
            # Clipped double Q-learning: y = r + γ (1 − d) min_i Q'_i(s', a').
            next_q = self.critic_target(batch.next_observations, next_actions).amin(dim=0)[:, 0]
            target = batch.rewards + cfg.gamma * (1.0 - batch.terminals) * next_q
            if cfg.target_range is not None:
                target = target.clamp(*cfg.target_range)
        # Both critics regress on y: the loss is the sum of their mean squared errors.
        q = self.critic(obs, actions)[:, :, 0]
        critic_loss = (q - target).square().mean(dim=1).sum()
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        metrics = {"critic_loss": critic_loss.item()}
        if actor_step:
            # Delayed policy update: ascend Q_1(s, π(s)); only the actor's gradients are needed.
            actor_loss = -self.critic(obs, self.actor(obs), members=1).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward(inputs=list(self.actor.parameters()))
            self.actor_optimizer.step()
            metrics["actor_loss"] = actor_loss.item()
            # The targets follow: θ' ← τ θ + (1 − τ) θ'.
            online = [*self.actor.parameters(), *self.critic.parameters()]
            targets = [*self.actor_target.parameters(), *self.critic_target.parameters()]
            with torch.no_grad():
                for p, p_target in zip(online, targets, strict=True):
                    p_target.lerp_(p, cfg.tau)
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """Networks, target networks, optimisers, the update counter and the smoothing-noise generator.

        The optimisers' states hold one tensor per parameter (``autograd``) or one flat tensor per network
        (``passes``); :meth:`load_state_dict` reads either into either.
        """
        parts = {name: getattr(self, name).state_dict() for name in (*_NETWORKS, *_OPTIMIZERS)}
        return {**parts, "n_updates": self.n_updates, "noise_generator": self.noise_generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned, by either implementation; training then continues with
        identical numbers (with the other implementation: equal to float rounding)."""
        try:
            for name in _NETWORKS:
                getattr(self, name).load_state_dict(state[name])
        except RuntimeError as exc:
            # torch's message is a header line, then one line per problem (missing keys, size mismatches).
            lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
            detail = (lines[1] if len(lines) > 1 else lines[0])[:160]
            raise InputError(
                f"TD3 state does not fit this agent's network sizes (hidden {self.cfg.hidden}) or was written "
                f"by an older grasp-affordance: {detail}"
            ) from exc
        for name in _OPTIMIZERS:
            load_adam_state(getattr(self, name), state[name])
        self.n_updates = int(state["n_updates"])
        self.noise_generator.set_state(state["noise_generator"])


__all__ = ["TD3", "TD3Config"]
