"""The task a run's config names: its start states (the candidate set), the check that they fit it, and its
gymnasium env."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from grasp_affordance.errors import InputError
from grasp_affordance.runs.config import TrainConfig
from grasp_affordance.vocabulary import CANDIDATES_TASK, RewardName

if TYPE_CHECKING:
    from grasp_affordance.envs import EnvConfig, TaskSpec
    from grasp_affordance.grasps.candidates import CandidateSet


def load_candidates(config: TrainConfig) -> CandidateSet:
    """The start states of ``config``: its candidate file, or the task's shipped one."""
    # Imported here, not at the top: robosuite and the grasp pipeline are slow to load, and the hrl runners
    # import this package without ever building a manipulation env.
    from grasp_affordance.envs import default_candidates_path
    from grasp_affordance.grasps.candidates import CandidateSet

    return CandidateSet.load(config.candidates or default_candidates_path(config.task))


def env_config(config: TrainConfig) -> EnvConfig:
    """The episode settings of ``config``'s task: its reward, horizon and fingertip forces; ``InputError`` when
    its ``max_episode_steps`` leaves no step after the pregrasp. A run checks it before its directory is made."""
    import grasp_affordance.envs as envs

    horizon = config.max_episode_steps if config.max_episode_steps is not None else envs.EnvConfig().horizon
    try:
        return envs.EnvConfig(reward=config.reward, horizon=horizon, tip_forces=config.tip_forces)
    except InputError as exc:
        raise InputError(f"max_episode_steps {horizon} does not fit the task: {exc}") from None


def make_env(config: TrainConfig, candidates: CandidateSet | None = None) -> gym.Env[Any, Any]:
    """The task env of ``config`` with its reward and horizon, on ``candidates`` (default: the config's)."""
    import grasp_affordance.envs as envs

    candidates = candidates if candidates is not None else load_candidates(config)
    env_settings = env_config(config)
    # gymnasium's TimeLimit at the run's horizon
    steps = envs.agent_steps(env_settings)
    env_id = envs.FROM_CANDIDATES_ENV_ID if config.task == CANDIDATES_TASK else envs.ENV_IDS[config.task]
    # A built-in task's config leaves the success settings at their defaults (TrainConfig checks it).
    return gym.make(
        env_id,
        max_episode_steps=steps,
        candidates=candidates,
        config=env_settings,
        success_threshold=config.success_threshold,
        lift_height_m=config.lift_height_m,
    )


def resolve_task(config: TrainConfig, candidates: CandidateSet) -> TrainConfig:
    """``config`` once ``candidates`` are checked to fit its task (a built-in task's set is of its object, pose
    and table; task ``candidates``'s settings fit the set's object), with task ``candidates``'s default success
    threshold filled in from the object, so that the run's ``config.json`` states the threshold it trains with.

    A run calls it before its directory is made, so a mismatch leaves nothing behind.
    """
    from grasp_affordance.envs import fitted_task

    where = f"candidate set {config.candidates!r}" if config.candidates else f"the shipped {config.task} set"
    spec = fitted_task(config.task, candidates, where, config.success_threshold, config.lift_height_m)
    if config.task == CANDIDATES_TASK and spec.measure == "joint" and config.success_threshold is None:
        config = dataclasses.replace(config, success_threshold=spec.success_threshold)
    clip = config.reward == "progress" if config.clip_targets is None else config.clip_targets
    config = dataclasses.replace(config, clip_targets=clip)
    if clip and config.td3.target_range is None:
        td3 = dataclasses.replace(config.td3, target_range=return_range(spec, config.reward))
        config = dataclasses.replace(config, td3=td3)
    return config


def return_range(spec: TaskSpec, reward: RewardName) -> tuple[float, float]:
    """``(low, high)``: bounds on every discounted return of ``spec``'s task under the ``progress`` reward.

    Its rewards are never negative, so ``low`` is 0. Before success, each step pays the gain of q over the
    episode's running max, which starts at q's rest value, so those gains add up to at most ``|threshold −
    rest|``; the success step pays 1 and ends the episode. Discounting only lowers the sum, so ``high`` is
    ``|threshold − rest| + 1`` (lever: 1.5). The dense reward has no such bound short of the horizon.
    """
    from grasp_affordance.envs import joint_rest

    if reward != "progress":
        raise InputError(
            f"clipped TD3 targets need the progress reward's return bounds; got reward {reward!r}"
        )
    if spec.measure == "lift":
        rest = 0.0
    else:
        joint_range = spec.make_object().joint_range
        assert joint_range is not None  # a joint task's object has a joint (TaskSpec's env checks it)
        rest = joint_rest(joint_range)
    return 0.0, abs(spec.success_threshold - rest) + 1.0


__all__ = ["env_config", "load_candidates", "make_env", "resolve_task", "return_range"]
