"""The task a run's config names: its start states (the candidate set) and its gymnasium env."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from grasp_affordance.errors import InputError
from grasp_affordance.runs.config import TrainConfig

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet


def load_candidates(config: TrainConfig) -> CandidateSet:
    """The start states of ``config``: its candidate file, or the task's shipped one."""
    # Imported here, not at the top: robosuite and the grasp pipeline are slow to load, and the hrl runners
    # import this package without ever building a manipulation env.
    from grasp_affordance.envs import default_candidates_path
    from grasp_affordance.grasps.candidates import CandidateSet

    path = Path(config.candidates) if config.candidates else default_candidates_path(config.task)
    return CandidateSet.load(path)


def make_env(config: TrainConfig, candidates: CandidateSet | None = None) -> gym.Env[Any, Any]:
    """The task env of ``config`` with its reward and horizon, on ``candidates`` (default: the config's)."""
    import grasp_affordance.envs as envs

    candidates = candidates if candidates is not None else load_candidates(config)
    horizon = config.max_episode_steps if config.max_episode_steps is not None else envs.EnvConfig().horizon
    try:
        env_config = envs.EnvConfig(reward=config.reward, horizon=horizon)
    except InputError as exc:
        raise InputError(f"max_episode_steps {horizon} does not fit the task: {exc}") from None
    return gym.make(
        envs.ENV_IDS[config.task],
        max_episode_steps=envs.agent_steps(env_config),  # gymnasium's TimeLimit at the run's horizon
        candidates=candidates,
        config=env_config,
    )


__all__ = ["load_candidates", "make_env"]
