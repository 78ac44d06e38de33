"""The LEVER task: success when the hinge q > 0.5 rad; dense goal 0.6 rad."""

from __future__ import annotations

from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, TaskSpec
from grasp_affordance.models import LeverObject

LEVER_TASK = TaskSpec(name="lever", make_object=LeverObject, success_threshold=0.5, dense_goal=0.6)
"""The LEVER task's object, success threshold and dense-reward goal (task spec §3)."""


class LeverEnv(ArticulatedEnv):
    """robosuite env of the LEVER task."""

    def __init__(self, config: EnvConfig | None = None) -> None:
        super().__init__(LEVER_TASK, config)


__all__ = ["LEVER_TASK", "LeverEnv"]
