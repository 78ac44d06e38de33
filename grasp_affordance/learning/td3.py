"""TD3 (Fujimoto et al., 2018) for vector observations.

Two implementations of the same update, chosen by ``TD3Config.implementation``:

- ``autograd``, the reference: the update as it is usually written (read :meth:`TD3._update_autograd` first). Change
  the networks here (a LayerNorm, another activation) and it keeps working.
- ``passes``, the default, written for CPU speed: both critics run as one stacked MLP; every gradient step goes
  through hand-written forward and backward passes into buffers allocated once per batch size (:class:`MLPPass`:
  no autograd graph, no fresh tensors per step); the actor step takes only the first critic's input gradient.
  It computes exactly the reference's update (tested to float rounding) for the MLPs this class builds.

In both, each network's parameters sit in one flat tensor, so its fused Adam step (:func:`adam_step`) and the
Polyak ``_foreach_lerp_`` are one kernel each.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from grasp_affordance.errors import InputError
from grasp_affordance.learning.adam import adam_step, make_adam
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.mlp_pass import MLPPass
from grasp_affordance.learning.networks import Actor, CriticEnsemble, FlattenEncoder, seeded_torch
from grasp_affordance.learning.replay import Batch, ReplayBuffer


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
    """Gradient steps per environment step (the runner reads this)."""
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
    """``passes``: hand-written forward and backward passes (fast); ``autograd``: the plain reference update
    (about 1.7× slower at 2 threads; use it to change the networks)."""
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
        for name, value in (
            ("policy_noise", self.policy_noise),
            ("noise_clip", self.noise_clip),
            ("exploration_sigma", self.exploration_sigma),
            ("learning_starts", self.learning_starts),
        ):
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


@dataclass(frozen=True)
class _Passes:
    """The hand-written passes one batch size needs (the targets only ever run forward).

    Each actor reads its state columns from the input of the critic that scores its action, so ``s'`` (and
    ``s``) is copied once per step and the actions are written straight after it.
    """

    critic_targets: MLPPass
    actor_target: MLPPass
    critics: MLPPass
    first_critic: MLPPass
    actor: MLPPass
    d_actor_loss: Tensor
    """``∂(−mean Q₁)/∂Q₁ = −1/B`` for every row, ``(1, B, 1)``."""
    noise: Tensor
    """Buffer for the target-policy smoothing noise, ``(B, act_dim)``."""

    @classmethod
    def build(cls, agent: TD3, batch: int) -> _Passes:
        critic_targets = MLPPass(agent.critic_target.heads, batch)
        first_critic = MLPPass(agent.critic.heads, batch, members=1)
        return cls(
            critic_targets=critic_targets,
            actor_target=MLPPass(
                agent.actor_target.body, batch, inputs=critic_targets.inputs[:, : agent.obs_dim]
            ),
            critics=MLPPass(agent.critic.heads, batch),
            first_critic=first_critic,
            actor=MLPPass(agent.actor.body, batch, inputs=first_critic.inputs[:, : agent.obs_dim]),
            d_actor_loss=torch.full((1, batch, 1), -1.0 / batch, device=agent.device),
            noise=torch.empty(batch, agent.act_dim, device=agent.device),
        )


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
        # One flat tensor per network: each Adam step and the Polyak update are then one fused kernel per network.
        actor_flat = flatten_parameters(self.actor)
        critic_flat = flatten_parameters(self.critic)
        self._online = [actor_flat, critic_flat]
        self._targets = [
            flatten_parameters(self.actor_target, with_grad=False),
            flatten_parameters(self.critic_target, with_grad=False),
        ]
        self.actor_optimizer = make_adam([actor_flat], self.cfg.actor_lr)
        self.critic_optimizer = make_adam([critic_flat], self.cfg.critic_lr)
        self._noise = torch.Generator(device=self.device)
        self._noise.manual_seed(seed + 1)
        self.n_updates = 0
        """Critic updates done so far (the actor is updated when this is a multiple of ``policy_delay``)."""
        self._passes: dict[int, _Passes] = {}
        self._act_passes: dict[int, MLPPass] = {}

    @property
    def actor_parameters(self) -> Tensor:
        """All of the actor's parameters as one flat tensor, which the actor's layers are views of: writing it
        changes the policy (e.g. to act with parameters published by another process)."""
        return self._online[0]

    def make_replay(self) -> ReplayBuffer:
        """An empty replay buffer with this agent's shapes and ``cfg.buffer_size``."""
        return ReplayBuffer(self.cfg.buffer_size, (self.obs_dim,), (self.act_dim,))

    def act(self, obs: NDArray[Any], explore: bool, rng: np.random.Generator) -> NDArray[np.float32]:
        """Action(s) for ``obs`` ``(obs_dim,)`` or ``(N, obs_dim)``; with ``explore`` Gaussian noise is added."""
        single = np.ndim(obs) == 1
        obs_t = torch.as_tensor(np.atleast_2d(obs), dtype=torch.float32, device=self.device)
        n = obs_t.shape[0]
        # The training loop calls this once per env step; a cached pass skips the module's per-call allocations.
        policy = self._act_passes.get(n)
        if policy is None:
            policy = self._act_passes[n] = MLPPass(self.actor.body, n)
        policy.load(obs_t)
        m = self.cfg.max_action
        action = torch.tanh(policy.forward()[0]).mul_(m).cpu().numpy()
        if explore:
            action += rng.normal(0.0, self.cfg.exploration_sigma * m, action.shape)
            np.clip(action, -m, m, out=action)
        return action[0] if single else action

    def update(self, batch: Batch) -> dict[str, float]:
        """One critic step (and, every ``policy_delay`` steps, an actor step and target update)."""
        if self.cfg.implementation == "autograd":
            return self._update_autograd(batch)
        return self._update_passes(batch)

    def _update_autograd(self, batch: Batch) -> dict[str, float]:
        """The update as usually written, with autograd: the reference the hand-written passes are checked against."""
        cfg = self.cfg
        m = cfg.max_action
        self.n_updates += 1
        obs, actions = batch.observations, batch.actions
        with torch.no_grad():
            noise = torch.randn(actions.shape, generator=self._noise, device=self.device) * (
                cfg.policy_noise * m
            )
            noise = noise.clamp(-cfg.noise_clip * m, cfg.noise_clip * m)
            next_actions = (self.actor_target(batch.next_observations) + noise).clamp(-m, m)
            next_q = self.critic_target(batch.next_observations, next_actions).amin(dim=0)[:, 0]
            target = batch.rewards + cfg.gamma * (1.0 - batch.terminals) * next_q
            if cfg.target_range is not None:
                target = target.clamp(*cfg.target_range)
        # Both critics regress on the same target: the loss is the sum of their mean squared errors.
        q = self.critic(obs, actions)[:, :, 0]
        critic_loss = (q - target).square().mean(dim=1).sum()
        self._step(critic_loss, self.critic, self.critic_optimizer)
        metrics = {"critic_loss": float(critic_loss.detach())}
        if self.n_updates % cfg.policy_delay == 0:
            actor_loss = -self.critic(obs, self.actor(obs))[0].mean()
            self._step(actor_loss, self.actor, self.actor_optimizer)
            metrics["actor_loss"] = float(actor_loss.detach())
            with torch.no_grad():
                torch._foreach_lerp_(self._targets, self._online, cfg.tau)
        return metrics

    @staticmethod
    def _step(loss: Tensor, network: torch.nn.Module, optimizer: torch.optim.Adam) -> None:
        # The gradients of the network's parameters (views into its flat gradient) only.
        flat = optimizer.param_groups[0]["params"][0]
        flat.grad.zero_()
        loss.backward(inputs=list(network.parameters()))
        adam_step(optimizer)

    def _update_passes(self, batch: Batch) -> dict[str, float]:
        cfg = self.cfg
        m = cfg.max_action
        n = batch.observations.shape[0]
        passes = self._passes.get(n)
        if passes is None:
            passes = self._passes[n] = _Passes.build(self, n)
        self.n_updates += 1
        with torch.no_grad():
            noise = passes.noise.normal_(0.0, cfg.policy_noise * m, generator=self._noise)
            noise.clamp_(-cfg.noise_clip * m, cfg.noise_clip * m)
            targets = passes.critic_targets
            targets.load(batch.next_observations)
            next_actions = targets.inputs[:, -self.act_dim :]
            torch.add(noise, passes.actor_target.forward()[0].tanh_(), alpha=m, out=next_actions).clamp_(
                -m, m
            )
            next_q = targets.forward().amin(dim=0)  # (B, 1)
            target = torch.addcmul(
                batch.rewards.reshape(n, 1), 1.0 - batch.terminals.reshape(n, 1), next_q, value=cfg.gamma
            )
            if cfg.target_range is not None:
                target.clamp_(*cfg.target_range)
            passes.critics.load(batch.observations, batch.actions)
            # Loss: the sum over critics of the mean squared TD error, Σ error² / B; its gradient is 2·error / B.
            error = passes.critics.forward().sub_(target)  # (2, B, 1)
            flat_error = error.view(-1)
            metrics = {"critic_loss": float(torch.dot(flat_error, flat_error)) / n}
            passes.critics.backward(error.mul_(2.0 / n))
            adam_step(self.critic_optimizer)
            if self.n_updates % cfg.policy_delay == 0:
                metrics["actor_loss"] = self._actor_step(passes, batch)
                torch._foreach_lerp_(self._targets, self._online, cfg.tau)
        return metrics

    def _actor_step(self, passes: _Passes, batch: Batch) -> float:
        """Ascend ``mean Q₁(s, π(s))``: only the actor's weights get gradients, the critic gives an input gradient."""
        m = self.cfg.max_action
        critic = passes.first_critic
        critic.load(batch.observations)
        squashed = passes.actor.forward()[0].tanh_()
        torch.mul(squashed, m, out=critic.inputs[:, -self.act_dim :])
        actor_loss = -float(critic.forward().mean())
        d_action = critic.input_grad(passes.d_actor_loss, slice(-self.act_dim, None))
        # Through a = m·tanh(z): ∂a/∂z = m·(1 − tanh²z).
        d_pre = torch.addcmul(d_action, d_action, squashed.square(), value=-1.0).mul_(m)
        passes.actor.backward(d_pre)
        adam_step(self.actor_optimizer)
        return actor_loss

    def state_dict(self) -> dict[str, Any]:
        """Networks, target networks, optimisers, the update counter and the smoothing-noise generator."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "n_updates": self.n_updates,
            "noise_generator": self._noise.get_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned; training then continues with identical numbers."""
        try:
            self.actor.load_state_dict(state["actor"])
            self.critic.load_state_dict(state["critic"])
            self.actor_target.load_state_dict(state["actor_target"])
            self.critic_target.load_state_dict(state["critic_target"])
        except RuntimeError as exc:
            # torch's message is a header line, then one line per problem (missing keys, size mismatches).
            lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
            detail = (lines[1] if len(lines) > 1 else lines[0])[:160]
            raise InputError(
                f"TD3 state does not fit this agent's network sizes (hidden {self.cfg.hidden}) or was written "
                f"by an older grasp-affordance: {detail}"
            ) from exc
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.n_updates = int(state["n_updates"])
        self._noise.set_state(state["noise_generator"])


__all__ = ["TD3", "TD3Config"]
