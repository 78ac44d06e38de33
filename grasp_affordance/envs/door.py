"""The DOOR task: success when the hinge q > 0.3 rad; dense goal 0.4 rad (the hinge limit)."""

from __future__ import annotations

from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, TaskSpec
from grasp_affordance.models import DoorObject

DOOR_TASK = TaskSpec(name="door", make_object=DoorObject, success_threshold=0.3, dense_goal=0.4)
"""The DOOR task's object, success threshold and dense-reward goal (task spec §3)."""


class DoorEnv(ArticulatedEnv):
    """robosuite env of the DOOR task."""

    def __init__(self, config: EnvConfig | None = None) -> None:
        super().__init__(DOOR_TASK, config)


__all__ = ["DOOR_TASK", "DoorEnv"]
