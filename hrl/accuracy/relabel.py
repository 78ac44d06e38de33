"""From a domain's rollout to what the learners store: goal-stacked inputs, option and hindsight trajectories.

The policy and the IVF are goal-conditioned by input: the goal is stacked onto the state (as an extra image
channel, or extra features), so one network serves every option and the replay stores compact uint8 images.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.trajectory import Trajectory
from hrl.domain import OptionDomain, OptionRollout


def stack_goal(states: NDArray[Any], goal: NDArray[Any]) -> NDArray[Any]:
    """States ``(N, S0, ...)`` with one goal ``(G0, ...)`` (or one per state ``(N, G0, ...)``) stacked on axis 1."""
    states = np.asarray(states)
    goal = np.asarray(goal)
    goals = np.broadcast_to(goal, (len(states), *goal.shape)) if goal.ndim == states.ndim - 1 else goal
    if goals.shape[0] != states.shape[0] or goals.shape[2:] != states.shape[2:]:
        raise InputError(f"cannot stack goals {goal.shape} onto states {states.shape} along axis 1")
    return np.concatenate([states, goals.astype(states.dtype)], axis=1)


def _trajectory(
    rollout: OptionRollout, goal: NDArray[Any], successes: NDArray[np.bool_], ended: NDArray[np.bool_]
) -> Trajectory:
    # The policy's reward is the cumulant too, so the rollout with ``goal`` is already the IVF's view once
    # relabelled: cut after the first success, which is terminal for both (reward and cumulant 1).
    joint = stack_goal(rollout.states, goal)
    return Trajectory(
        observations=joint[:-1],
        actions=rollout.actions.copy(),
        rewards=successes.astype(np.float32),
        next_observations=joint[1:],
        terminals=ended.copy(),
        successes=successes.copy(),
        start_index=rollout.start_index,
    ).relabelled_with_cumulant()


def option_trajectory(rollout: OptionRollout, goal: NDArray[Any]) -> Trajectory:
    """The rollout as the option saw it: goal ``goal`` stacked on, reward and cumulant 1 on reaching it."""
    return _trajectory(rollout, goal, rollout.reached, rollout.ended)


def hindsight_trajectory(domain: OptionDomain, rollout: OptionRollout) -> Trajectory | None:
    """The rollout relabelled with its final state as the goal (HER "final"); ``None`` when the first step
    already satisfies that goal (nothing to learn) or the rollout is empty."""
    if len(rollout) == 0:
        return None
    successes = domain.her_successes(rollout)
    if successes[0]:
        return None
    return _trajectory(rollout, rollout.achieved[-1], successes, rollout.ended)


__all__ = ["hindsight_trajectory", "option_trajectory", "stack_goal"]
