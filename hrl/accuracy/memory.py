"""``MemoryPlan``: what a run's stored experience takes at most, and replay capacities sized to a budget.

Measured on pixel Montezuma (goal-stacked input ``(5, 84, 84)`` uint8): a replay row holds ``s`` and ``s'``,
70.6 kB, in both the policy's and the IVF's buffer, and every executed rollout is stored twice (option and
hindsight trajectory), so two sweeps of 10 starts × 5 options fill 30k rows (2 × 2.1 GB). Classifier example
deques hold full goal-stacked next states (20 trajectories × ``H`` rows per option). A checkpoint copies the
filled rows once (``state_dict``); ``runs.checkpoint.save_checkpoint`` keeps ``torch.save`` from copying them
again. The paper's 3e5-row pixel replay (Table 4) would need about 40 GiB for the two buffers, 79 GiB with the copy.

So image replay stores frames once (:class:`~grasp_affordance.learning.frame_replay.FrameReplayBuffer`, the
default): a row is then the ids of its 2C frames (80 B), the paper's row capacities are kept, and what the
budget leaves is split into the two frame pools in proportion to their rows. An execution of ``T`` steps
brings ``T + C`` new frames for its ``2T`` rows (option and hindsight copies share all of them), so a pool
fills at about half a frame per row; when one is full, its oldest rows are evicted.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from math import prod
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from grasp_affordance.errors import InputError
from hrl.accuracy.config import DEFAULT_ROLLOUT_BATCH, AccuracyConfig

GIB = float(1 << 30)
"""Bytes per GiB."""
_SCALARS = 8 + 4 + 4
"""Per replay row besides ``s`` and ``s'`` [bytes]: int64 action, float32 reward and terminal flag."""
_TREE_MAX = 4 * 8
"""Upper bound on a row's share of the sum tree [bytes]: ``2 · n_leaves`` float64 nodes, ``n_leaves < 2 · capacity``."""


def _tree_bytes(capacity: int) -> int:
    return 0 if capacity == 0 else 2 * (1 << max(0, (capacity - 1).bit_length())) * 8


@dataclass(frozen=True)
class MemoryPlan:
    """Bytes of a run's stored experience at its largest (buffers full, while a checkpoint is written)."""

    policy_capacity: int
    """Rows of the policy's replay buffer (0 when the policy is not the run's Rainbow agent)."""
    ivf_capacity: int
    """Rows of the shared IVF's replay buffer (0 for the binary method)."""
    row_bytes: int
    """``s`` plus ``s'`` of one replay row [bytes]."""
    policy_replay_bytes: int
    """The full policy replay: rows, scalars, per-row discounts and sum tree [bytes]."""
    ivf_replay_bytes: int
    """The full IVF replay [bytes]."""
    classifier_bytes: int
    """Every option's classifier example deque at its capacity [bytes]."""
    rollout_bytes: int
    """One rollout batch (states and achieved goals) plus one pair's goal-stacked trajectories [bytes]."""
    budget_bytes: int
    """The configured budget [bytes]."""
    policy_frames: int = 0
    """Frames of the policy replay's frame pool (0: rows stored whole)."""
    ivf_frames: int = 0
    """Frames of the IVF replay's frame pool (0: rows stored whole)."""

    @property
    def checkpoint_bytes(self) -> int:
        """The copy ``state_dict`` makes of the replays and example deques while a checkpoint is written."""
        return self.policy_replay_bytes + self.ivf_replay_bytes + self.classifier_bytes

    @property
    def total_bytes(self) -> int:
        """Everything counted above; networks and the interpreter (a few hundred MiB) are not."""
        return self.checkpoint_bytes * 2 + self.rollout_bytes

    def describe(self) -> str:
        """One line: capacities and GiB per part."""
        pools = (
            f", frame pools {self.policy_frames} / {self.ivf_frames}"
            if self.policy_frames or self.ivf_frames
            else ""
        )
        return (
            f"replay capacity policy {self.policy_capacity} / ivf {self.ivf_capacity} rows "
            f"({self.row_bytes / 1e3:.1f} kB each{pools}): policy {self.policy_replay_bytes / GIB:.2f} GiB, "
            f"ivf {self.ivf_replay_bytes / GIB:.2f} GiB, classifiers {self.classifier_bytes / GIB:.2f} GiB, "
            f"rollouts {self.rollout_bytes / GIB:.2f} GiB, checkpoint copy {self.checkpoint_bytes / GIB:.2f} GiB; "
            f"total {self.total_bytes / GIB:.2f} of {self.budget_bytes / GIB:.2f} GiB"
        )

    def as_dict(self) -> dict[str, Any]:
        """The plan as plain numbers (GiB) for the summary."""
        return {
            "policy_capacity": self.policy_capacity,
            "ivf_capacity": self.ivf_capacity,
            "row_kb": self.row_bytes / 1e3,
            "policy_frames": self.policy_frames,
            "ivf_frames": self.ivf_frames,
            "policy_replay_gib": self.policy_replay_bytes / GIB,
            "ivf_replay_gib": self.ivf_replay_bytes / GIB,
            "classifier_gib": self.classifier_bytes / GIB,
            "rollout_gib": self.rollout_bytes / GIB,
            "checkpoint_copy_gib": self.checkpoint_bytes / GIB,
            "total_gib": self.total_bytes / GIB,
            "budget_gib": self.budget_bytes / GIB,
        }


def plan_memory(
    cfg: AccuracyConfig,
    state_shape: tuple[int, ...],
    goal_shape: tuple[int, ...],
    state_dtype: DTypeLike,
    n_options: int,
    horizon: int,
    own_policy: bool = True,
) -> MemoryPlan:
    """The memory plan of ``cfg`` on a domain with these observations; raises InputError when it exceeds the
    budget. Image observations get frame pools sized to fit (``cfg.frame_replay``), or else, with
    ``cfg.size_replay_to_budget``, row capacities sized to fit.

    ``own_policy`` is False when the run's policy is supplied from outside (its memory is not counted).
    """
    item = np.dtype(state_dtype).itemsize
    state_b, goal_b = prod(state_shape) * item, prod(goal_shape) * item
    channels = state_shape[0] + goal_shape[0]
    input_b = channels * prod(state_shape[1:]) * item
    has_ivf = cfg.method != "binary"
    c = cfg.initiation.classifier
    per_traj = horizon if c.examples == "next_states" else 1
    n_traj = c.max_positive_trajectories + c.max_negative_trajectories
    classifier = 0 if cfg.method == "ivf" else n_options * n_traj * per_traj * input_b
    batch = cfg.rollout_batch or DEFAULT_ROLLOUT_BATCH[cfg.env]
    rollout = batch * (horizon + 1) * (state_b + goal_b) + 2 * (horizon + 1) * input_b
    budget = int(cfg.memory_budget_gib * GIB)
    policy_cap = cfg.rainbow.buffer_size if own_policy else 0
    ivf_cap = cfg.initiation.ivf.buffer_size if has_ivf else 0
    images = len(state_shape) == 3
    frames = images and cfg.frame_replay
    # A row holds s and s' whole, or the ids of their 2C frames.
    row = 2 * channels * 8 if frames else 2 * input_b
    frame_b = prod(state_shape[1:]) * item if frames else 0
    need = max(
        cfg.rainbow.learning_starts if own_policy else 0,
        cfg.initiation.ivf.learning_starts if has_ivf else 0,
    )
    policy_frames = ivf_frames = 0
    if frames:
        rows = policy_cap * (row + _SCALARS + _TREE_MAX + 4) + ivf_cap * (row + _SCALARS + _TREE_MAX)
        room = max(0, (budget - rollout - 2 * classifier - 2 * rows) // (2 * frame_b))
        # Shares in proportion to the rows, but never more than rows without a shared frame could use.
        total_rows = policy_cap + ivf_cap
        policy_frames = min(2 * channels * policy_cap, room * policy_cap // total_rows) if total_rows else 0
        ivf_frames = min(2 * channels * ivf_cap, room * ivf_cap // total_rows) if total_rows else 0
        # One execution (s_0's stack, a frame per step, the goal) must fit, and enough rows to start learning.
        smallest = max(need, horizon) + 2 * channels + 1
        if any(cap and pool < smallest for cap, pool in ((policy_cap, policy_frames), (ivf_cap, ivf_frames))):
            raise InputError(
                f"memory_budget_gib {cfg.memory_budget_gib:g} leaves frame pools of {policy_frames} and "
                f"{ivf_frames} frames, fewer than the {smallest} learning needs; raise memory_budget_gib"
            )
    elif cfg.size_replay_to_budget and images:
        # Both buffers take the same transitions, so equal shares keep the same history in each.
        per_row = (row + _SCALARS + _TREE_MAX) * (int(own_policy) + int(has_ivf)) + 4 * int(own_policy)
        fit = max(0, (budget - rollout - 2 * classifier) // (2 * per_row)) if per_row else 0
        policy_cap, ivf_cap = min(policy_cap, fit), min(ivf_cap, fit)
        configured = (cfg.rainbow.buffer_size, own_policy), (cfg.initiation.ivf.buffer_size, has_ivf)
        if any(used and fit < cap for cap, used in configured) and fit < max(need, 1):
            raise InputError(
                f"memory_budget_gib {cfg.memory_budget_gib:g} leaves room for {fit} replay rows per buffer "
                f"({row / 1e3:.1f} kB each), fewer than the {need} learning needs; raise memory_budget_gib"
            )
    plan = MemoryPlan(
        policy_capacity=policy_cap,
        ivf_capacity=ivf_cap,
        row_bytes=row,
        policy_replay_bytes=policy_cap * (row + _SCALARS + 4)
        + _tree_bytes(policy_cap)
        + policy_frames * frame_b,
        ivf_replay_bytes=ivf_cap * (row + _SCALARS) + _tree_bytes(ivf_cap) + ivf_frames * frame_b,
        classifier_bytes=classifier,
        rollout_bytes=rollout,
        budget_bytes=budget,
        policy_frames=policy_frames,
        ivf_frames=ivf_frames,
    )
    if plan.total_bytes > budget:
        raise InputError(
            f"the configured buffers need {plan.total_bytes / GIB:.2f} GiB, over memory_budget_gib "
            f"{cfg.memory_budget_gib:g} ({plan.describe()}); lower rainbow.buffer_size, initiation.ivf.buffer_size "
            "or the classifiers' max_*_trajectories, or raise memory_budget_gib"
        )
    return plan


def budgeted(cfg: AccuracyConfig, plan: MemoryPlan) -> AccuracyConfig:
    """``cfg`` with the replay capacities and frame pools of ``plan`` (unchanged where a buffer is not in
    use)."""
    rainbow = replace(
        cfg.rainbow,
        buffer_size=plan.policy_capacity or cfg.rainbow.buffer_size,
        frame_capacity=plan.policy_frames or None,
    )
    ivf = replace(
        cfg.initiation.ivf,
        buffer_size=plan.ivf_capacity or cfg.initiation.ivf.buffer_size,
        frame_capacity=plan.ivf_frames or None,
    )
    return replace(cfg, rainbow=rainbow, initiation=replace(cfg.initiation, ivf=ivf))


__all__ = ["GIB", "MemoryPlan", "budgeted", "plan_memory"]
