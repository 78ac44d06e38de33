"""TD3's update through hand-written forward and backward passes: :meth:`TD3.update`'s plain code, for CPU speed.

Both critics run as one stacked MLP through :class:`MLPPass` (its module says what autograd costs here); the
actor step takes only the first critic's input gradient for the action columns; each network's parameters sit
in one flat tensor, so its fused Adam step (:func:`adam_step`) and the Polyak update are one kernel each.

It computes the plain update (``tests/test_td3.py`` checks losses, gradients and parameters to float rounding,
with and without layer-normalised critics and clipped targets) for the MLPs :class:`TD3` builds. Its speed
against the plain update: :mod:`grasp_affordance.learning.td3`'s docstring and ``docs/bench.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import Tensor

from grasp_affordance.learning.adam import adam_step, make_adam
from grasp_affordance.learning.flat_params import flatten_parameters
from grasp_affordance.learning.mlp_pass import MLPPass
from grasp_affordance.learning.replay import Batch

if TYPE_CHECKING:
    from grasp_affordance.learning.td3 import TD3


@dataclass(frozen=True)
class _Buffers:
    """The passes one batch size needs (the targets only ever run forward).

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
    def build(cls, agent: TD3, batch: int) -> _Buffers:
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


class TD3Passes:
    """The passes of ``agent``'s networks and their fused Adam optimisers; :class:`TD3` builds this for
    ``TD3Config.implementation = "passes"`` and hands it its acting and updates."""

    def __init__(self, agent: TD3) -> None:
        self.agent = agent
        self.actor_flat = flatten_parameters(agent.actor)
        """The actor's parameters as one flat tensor, which its layers are views of."""
        critic_flat = flatten_parameters(agent.critic)
        self._online = [self.actor_flat, critic_flat]
        self._targets = [
            flatten_parameters(agent.actor_target, with_grad=False),
            flatten_parameters(agent.critic_target, with_grad=False),
        ]
        self.actor_optimizer = make_adam([self.actor_flat], agent.cfg.actor_lr)
        self.critic_optimizer = make_adam([critic_flat], agent.cfg.critic_lr)
        self._buffers: dict[int, _Buffers] = {}
        self._policies: dict[int, MLPPass] = {}

    def policy(self, obs: Tensor) -> Tensor:
        """``actor(obs)`` ``(N, act_dim)`` as a new tensor, through a pass cached per row count (the training
        loop calls this once per env step)."""
        n = obs.shape[0]
        policy = self._policies.get(n)
        if policy is None:
            policy = self._policies[n] = MLPPass(self.agent.actor.body, n)
        policy.load(obs)
        return torch.tanh(policy.forward()[0]).mul_(self.agent.cfg.max_action)

    def update(self, batch: Batch, actor_step: bool) -> dict[str, float]:
        """The critic step on ``batch`` (and with ``actor_step`` the actor step and the target update)."""
        agent, cfg = self.agent, self.agent.cfg
        m = cfg.max_action
        n = batch.observations.shape[0]
        buffers = self._buffers.get(n)
        if buffers is None:
            buffers = self._buffers[n] = _Buffers.build(agent, n)
        with torch.no_grad():
            noise = buffers.noise.normal_(0.0, cfg.policy_noise * m, generator=agent.noise_generator)
            noise.clamp_(-cfg.noise_clip * m, cfg.noise_clip * m)
            targets = buffers.critic_targets
            targets.load(batch.next_observations)
            next_actions = targets.inputs[:, -agent.act_dim :]
            torch.add(noise, buffers.actor_target.forward()[0].tanh_(), alpha=m, out=next_actions).clamp_(
                -m, m
            )
            next_q = targets.forward().amin(dim=0)  # (B, 1)
            target = torch.addcmul(
                batch.rewards.reshape(n, 1), 1.0 - batch.terminals.reshape(n, 1), next_q, value=cfg.gamma
            )
            if cfg.target_range is not None:
                target.clamp_(*cfg.target_range)
            buffers.critics.load(batch.observations, batch.actions)
            # Loss: the sum over critics of the mean squared TD error, Σ error² / B; its gradient is 2·error / B.
            error = buffers.critics.forward().sub_(target)  # (2, B, 1)
            flat_error = error.view(-1)
            metrics = {"critic_loss": float(torch.dot(flat_error, flat_error)) / n}
            buffers.critics.backward(error.mul_(2.0 / n))
            adam_step(self.critic_optimizer)
            if actor_step:
                metrics["actor_loss"] = self._actor_step(buffers, batch)
                torch._foreach_lerp_(self._targets, self._online, cfg.tau)
        return metrics

    def _actor_step(self, buffers: _Buffers, batch: Batch) -> float:
        """Ascend ``mean Q₁(s, π(s))``: only the actor's weights get gradients, the critic gives an input gradient."""
        agent = self.agent
        m = agent.cfg.max_action
        critic = buffers.first_critic
        critic.load(batch.observations)
        squashed = buffers.actor.forward()[0].tanh_()
        torch.mul(squashed, m, out=critic.inputs[:, -agent.act_dim :])
        actor_loss = -float(critic.forward().mean())
        d_action = critic.input_grad(buffers.d_actor_loss, slice(-agent.act_dim, None))
        # Through a = m·tanh(z): ∂a/∂z = m·(1 − tanh²z).
        d_pre = torch.addcmul(d_action, d_action, squashed.square(), value=-1.0).mul_(m)
        buffers.actor.backward(d_pre)
        adam_step(self.actor_optimizer)
        return actor_loss


__all__ = ["TD3Passes"]
