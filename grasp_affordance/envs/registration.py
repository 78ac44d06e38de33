"""The tasks by name and their gymnasium ids (registered when ``grasp_affordance.envs`` is imported)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium

import grasp_affordance
from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig
from grasp_affordance.envs.door import DoorEnv
from grasp_affordance.envs.lever import LeverEnv
from grasp_affordance.envs.slide import SlideEnv
from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import TASK_NAMES

TaskEnvFactory = Callable[[EnvConfig | None], ArticulatedEnv]
"""Builds a task's robosuite env from its episode settings (None: the paper's)."""

TASK_ENVS: dict[str, TaskEnvFactory] = {"door": DoorEnv, "lever": LeverEnv, "slide": SlideEnv}
"""robosuite env class of each task."""
if tuple(TASK_ENVS) != TASK_NAMES:
    raise RuntimeError(f"the task envs {tuple(TASK_ENVS)} and the vocabulary's {TASK_NAMES} differ")
ENV_IDS = {task: f"grasp_affordance/{task.capitalize()}-v0" for task in TASK_NAMES}
"""gymnasium id of each task, e.g. ``"grasp_affordance/Door-v0"``."""

_ENTRY_POINT = "grasp_affordance.envs.gym_env:ManipulationTaskEnv"


def task_env_class(task: str) -> TaskEnvFactory:
    """robosuite env class of ``task``; ``InputError`` listing the known tasks otherwise."""
    try:
        return TASK_ENVS[task]
    except KeyError:
        raise InputError(f"unknown task {task!r}; known tasks are {', '.join(TASK_NAMES)}") from None


def default_candidates_path(task: str) -> Path:
    """Where the shipped candidate set of ``task`` lives: ``candidates/<task>.npz`` at the repository root."""
    task_env_class(task)
    return Path(grasp_affordance.__file__).resolve().parents[1] / "candidates" / f"{task}.npz"


def agent_steps(config: EnvConfig) -> int:
    """``step`` calls in a full episode of ``config``: its horizon less the pregrasp steps ``reset`` runs."""
    return config.horizon - config.pregrasp_steps


def register_envs() -> None:
    """Register the three gymnasium ids (idempotent), each with the paper's horizon in ``max_episode_steps``."""
    for task, env_id in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            # The env truncates at its own horizon; the spec says the same for the tools that read it (SB3,
            # gymnasium's TimeLimit, which gym.make adds and which then truncates on the same step). No passive
            # env checker by default: after a refused first reset (a bad start index) it fails every later step
            # with a TypeError of its own; the tests run gymnasium's full check_env instead.
            gymnasium.register(
                id=env_id,
                entry_point=_ENTRY_POINT,
                kwargs={"task": task},
                max_episode_steps=agent_steps(EnvConfig()),
                disable_env_checker=True,
            )


__all__ = [
    "ENV_IDS",
    "TASK_ENVS",
    "TASK_NAMES",
    "TaskEnvFactory",
    "agent_steps",
    "default_candidates_path",
    "register_envs",
    "task_env_class",
]
