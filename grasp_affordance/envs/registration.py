"""The tasks by name and their gymnasium ids (registered when ``grasp_affordance.envs`` is imported)."""

from __future__ import annotations

import importlib.resources
from collections.abc import Callable
from pathlib import Path

import gymnasium

import grasp_affordance
from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, TaskSpec
from grasp_affordance.envs.door import DOOR_TASK, DoorEnv
from grasp_affordance.envs.lever import LEVER_TASK, LeverEnv
from grasp_affordance.envs.slide import SLIDE_TASK, SlideEnv
from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import CANDIDATES_TASK, TASK_NAMES

TaskEnvFactory = Callable[[EnvConfig | None], ArticulatedEnv]
"""Builds a task's robosuite env from its episode settings (None: the paper's)."""

TASK_ENVS: dict[str, TaskEnvFactory] = {"door": DoorEnv, "lever": LeverEnv, "slide": SlideEnv}
"""robosuite env class of each task."""
TASK_SPECS: dict[str, TaskSpec] = {"door": DOOR_TASK, "lever": LEVER_TASK, "slide": SLIDE_TASK}
"""Object, success test and dense goal of each built-in task."""
if tuple(TASK_ENVS) != TASK_NAMES:
    raise RuntimeError(f"the task envs {tuple(TASK_ENVS)} and the vocabulary's {TASK_NAMES} differ")
ENV_IDS = {task: f"grasp_affordance/{task.capitalize()}-v0" for task in TASK_NAMES}
"""gymnasium id of each task, e.g. ``"grasp_affordance/Door-v0"``."""
FROM_CANDIDATES_ENV_ID = "grasp_affordance/FromCandidates-v0"
"""gymnasium id of the task any candidate set makes of its own object (``candidates=`` is required)."""

SHIPPED_PACKAGE_DIR = "shipped_candidates"
"""Folder of the package that a wheel's build fills with the shipped sets (``setup.py`` copies them)."""

_ENTRY_POINT = "grasp_affordance.envs.gym_env:ManipulationTaskEnv"


def task_env_class(task: str) -> TaskEnvFactory:
    """robosuite env class of ``task``; ``InputError`` listing the known tasks otherwise."""
    try:
        return TASK_ENVS[task]
    except KeyError:
        raise InputError(f"unknown task {task!r}; known tasks are {', '.join(TASK_NAMES)}") from None


def default_candidates_path(task: str) -> Path:
    """Where the shipped candidate set of ``task`` lives: in the installed package
    (``grasp_affordance/shipped_candidates/<task>.npz``, which a wheel carries), else at the repository root
    (``candidates/<task>.npz``, a source checkout or an editable install)."""
    task_env_class(task)
    packaged = importlib.resources.files(grasp_affordance) / SHIPPED_PACKAGE_DIR / f"{task}.npz"
    if packaged.is_file():
        return Path(str(packaged))
    return Path(grasp_affordance.__file__).resolve().parents[1] / "candidates" / f"{task}.npz"


def agent_steps(config: EnvConfig) -> int:
    """``step`` calls in a full episode of ``config``: its horizon less the pregrasp steps ``reset`` runs."""
    return config.horizon - config.pregrasp_steps


def register_envs() -> None:
    """Register the gymnasium ids of the three tasks and ``FROM_CANDIDATES_ENV_ID`` (idempotent), each with the
    paper's horizon in ``max_episode_steps``."""
    for task, env_id in (*ENV_IDS.items(), (CANDIDATES_TASK, FROM_CANDIDATES_ENV_ID)):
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
    "FROM_CANDIDATES_ENV_ID",
    "SHIPPED_PACKAGE_DIR",
    "TASK_ENVS",
    "TASK_NAMES",
    "TASK_SPECS",
    "TaskEnvFactory",
    "agent_steps",
    "default_candidates_path",
    "register_envs",
    "task_env_class",
]
