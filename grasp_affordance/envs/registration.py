"""The built-in tasks in one table, and their gymnasium ids (registered when ``grasp_affordance.envs`` is
imported). Their names, specs, robosuite envs and ids all come from :data:`BUILTIN_TASKS`."""

from __future__ import annotations

import importlib.resources
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium

import grasp_affordance
from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, TaskSpec
from grasp_affordance.errors import InputError
from grasp_affordance.models import DoorObject, LeverObject, SlideObject
from grasp_affordance.vocabulary import CANDIDATES_TASK, TASK_NAMES


@dataclass(frozen=True)
class BuiltinTask:
    """One of the paper's tasks: its object and success test, and the gymnasium id it is made by."""

    spec: TaskSpec
    """Object, success threshold and dense-reward goal (task spec §3)."""
    env_id: str
    """gymnasium id, e.g. ``"grasp_affordance/Door-v0"``."""

    @property
    def name(self) -> str:
        """The task's name in the vocabulary (``TaskName``)."""
        return self.spec.name

    def robosuite_env(self, config: EnvConfig | None = None) -> ArticulatedEnv:
        """The task's robosuite env with episode settings ``config`` (None: the paper's)."""
        return ArticulatedEnv(self.spec, config)


BUILTIN_TASKS: dict[str, BuiltinTask] = {
    name: BuiltinTask(TaskSpec(name, make, success_threshold=threshold, dense_goal=goal), env_id)
    # Thresholds and goals in the joint's units (task spec §3): [rad] for the door's and the lever's hinges, [m]
    # for the slider; the door's dense goal is its hinge limit.
    for name, make, threshold, goal, env_id in (
        ("door", DoorObject, 0.3, 0.4, "grasp_affordance/Door-v0"),
        ("lever", LeverObject, 0.5, 0.6, "grasp_affordance/Lever-v0"),
        ("slide", SlideObject, 0.2, 0.3, "grasp_affordance/Slide-v0"),
    )
}
"""The paper's tasks by name, in the vocabulary's order."""
# The vocabulary keeps the names on their own so that the command line's choices cost no simulator import.
if tuple(BUILTIN_TASKS) != TASK_NAMES:
    raise RuntimeError(f"the task table's {tuple(BUILTIN_TASKS)} and the vocabulary's {TASK_NAMES} differ")

TaskEnvFactory = Callable[[EnvConfig | None], ArticulatedEnv]
"""Builds a task's robosuite env from its episode settings (None: the paper's)."""
TASK_ENVS: dict[str, TaskEnvFactory] = {name: task.robosuite_env for name, task in BUILTIN_TASKS.items()}
"""robosuite env of each task (a view of :data:`BUILTIN_TASKS`)."""
ENV_IDS: dict[str, str] = {name: task.env_id for name, task in BUILTIN_TASKS.items()}
"""gymnasium id of each task (a view of :data:`BUILTIN_TASKS`)."""
FROM_CANDIDATES_ENV_ID = "grasp_affordance/FromCandidates-v0"
"""gymnasium id of the task any candidate set makes of its own object (``candidates=`` is required)."""

SHIPPED_PACKAGE_DIR = "shipped_candidates"
"""Folder of the package that a wheel's build fills with the shipped sets (``setup.py`` copies them)."""

_ENTRY_POINT = "grasp_affordance.envs.gym_env:ManipulationTaskEnv"


def builtin_task(task: str) -> BuiltinTask:
    """The built-in task named ``task``; ``InputError`` listing the known tasks otherwise."""
    try:
        return BUILTIN_TASKS[task]
    except KeyError:
        raise InputError(f"unknown task {task!r}; known tasks are {', '.join(TASK_NAMES)}") from None


def default_candidates_path(task: str) -> Path:
    """Where the shipped candidate set of ``task`` lives: in the installed package
    (``grasp_affordance/shipped_candidates/<task>.npz``, which a wheel carries), else at the repository root
    (``candidates/<task>.npz``, a source checkout or an editable install)."""
    builtin_task(task)
    packaged = importlib.resources.files(grasp_affordance) / SHIPPED_PACKAGE_DIR / f"{task}.npz"
    if packaged.is_file():
        return Path(str(packaged))
    return Path(grasp_affordance.__file__).resolve().parents[1] / "candidates" / f"{task}.npz"


def agent_steps(config: EnvConfig) -> int:
    """``step`` calls in a full episode of ``config``: its horizon less the pregrasp steps ``reset`` runs."""
    return config.horizon - config.pregrasp_steps


def register_envs() -> None:
    """Register the gymnasium ids of the built-in tasks and ``FROM_CANDIDATES_ENV_ID`` (idempotent), each with
    the paper's horizon in ``max_episode_steps``."""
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
    "BUILTIN_TASKS",
    "ENV_IDS",
    "FROM_CANDIDATES_ENV_ID",
    "SHIPPED_PACKAGE_DIR",
    "TASK_ENVS",
    "TASK_NAMES",
    "BuiltinTask",
    "TaskEnvFactory",
    "agent_steps",
    "builtin_task",
    "default_candidates_path",
    "register_envs",
]
