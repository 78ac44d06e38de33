"""The task a candidate set's own object makes, the check that a built-in task's set is of its object, and
:func:`fitted_task`, which picks between them for a task name.

An articulated object (one hinge or slide joint) makes a ``joint`` task: success when the joint passes
``success_threshold`` in the joint's units, by default halfway from where it rests (0, clipped into its range)
to the farther limit; the paper's progress reward counts the opening toward it, and the dense reward's goal is
that limit. A rigid object (a mesh, or an MJCF file without a joint) makes a ``lift`` task: it rests loose on the
table and succeeds when raised ``lift_height_m`` above where it starts.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from grasp_affordance.envs.articulated import TaskSpec, default_success_threshold, opening_direction
from grasp_affordance.envs.registration import builtin_task
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.models import object_from_metadata, record_kind, same_object
from grasp_affordance.vocabulary import CANDIDATES_TASK, DEFAULT_LIFT_HEIGHT_M, TASK_NAMES


def candidates_task(
    metadata: Mapping[str, Any],
    success_threshold: float | None = None,
    lift_height_m: float = DEFAULT_LIFT_HEIGHT_M,
) -> TaskSpec:
    """The task of the object a candidate set records (rebuilt by ``models.object_from_metadata``).

    ``success_threshold`` is for an articulated object (None: the default above); ``lift_height_m`` [m] for a
    rigid one. ``InputError`` names the valid values when a setting does not fit the object.
    """
    obj = object_from_metadata(metadata)
    if obj.joint_range is None:
        if success_threshold is not None:
            raise InputError(
                f"object {obj.name!r} is rigid, so its task is a lift: give a lift height, not a success threshold"
            )
        if not lift_height_m > 0:
            raise InputError(f"lift height must be > 0 m, got {lift_height_m!r}")
        height = float(lift_height_m)
        return TaskSpec(
            CANDIDATES_TASK, lambda: obj, success_threshold=height, dense_goal=height, measure="lift"
        )
    lo, hi = obj.joint_range
    threshold = (
        default_success_threshold(obj.joint_range) if success_threshold is None else float(success_threshold)
    )
    goal = hi if opening_direction(obj, threshold) > 0 else lo
    return TaskSpec(CANDIDATES_TASK, lambda: obj, success_threshold=threshold, dense_goal=goal)


def task_of_candidates(metadata: Mapping[str, Any]) -> str:
    """The task a set trains without naming one: the built-in task whose object it records at that task's pose
    and table, else ``candidates``."""
    kind = record_kind(metadata)
    record = metadata["object"]
    return kind if kind in TASK_NAMES and record.get("builtin") == kind else CANDIDATES_TASK


def check_builtin_candidates(spec: TaskSpec, candidates: CandidateSet, where: str) -> None:
    """``InputError`` unless ``candidates`` were made for ``spec``'s own object, pose and table."""
    obj = object_from_metadata(candidates.metadata)
    difference = same_object(obj, spec.make_object())
    if difference is not None:
        raise InputError(
            f"{where} is not of task {spec.name!r}'s object ({difference}, the set's against the task's); train "
            f"it as task {CANDIDATES_TASK!r} (grasp_affordance/FromCandidates-v0) or use a set made with "
            f"--object {spec.name}"
        )


def fitted_task(
    task: str,
    candidates: CandidateSet,
    where: str,
    success_threshold: float | None = None,
    lift_height_m: float = DEFAULT_LIFT_HEIGHT_M,
) -> TaskSpec:
    """The spec ``task`` runs on ``candidates``: a built-in task's own once the set is checked to be of its
    object (``where`` names the set in the error), or task ``candidates``'s made from the set's object with
    ``success_threshold`` and ``lift_height_m``; ``InputError`` when they do not fit."""
    if task == CANDIDATES_TASK:
        return candidates_task(candidates.metadata, success_threshold, lift_height_m)
    spec = builtin_task(task).spec
    if success_threshold is not None or lift_height_m != DEFAULT_LIFT_HEIGHT_M:
        raise InputError(
            f"task {task!r} has its own success test; success_threshold and lift_height_m belong to task "
            f"{CANDIDATES_TASK!r}"
        )
    check_builtin_candidates(spec, candidates, where)
    return spec


__all__ = [
    "DEFAULT_LIFT_HEIGHT_M",
    "candidates_task",
    "check_builtin_candidates",
    "default_success_threshold",
    "fitted_task",
    "task_of_candidates",
]
