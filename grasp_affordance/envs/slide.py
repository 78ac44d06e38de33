"""The SLIDE task: success when the slider q > 0.2 m; dense goal 0.3 m."""

from __future__ import annotations

from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, TaskSpec
from grasp_affordance.models import SlideObject

SLIDE_TASK = TaskSpec(name="slide", make_object=SlideObject, success_threshold=0.2, dense_goal=0.3)
"""The SLIDE task's object, success threshold and dense-reward goal (task spec §3)."""


class SlideEnv(ArticulatedEnv):
    """robosuite env of the SLIDE task."""

    def __init__(self, config: EnvConfig | None = None) -> None:
        super().__init__(SLIDE_TASK, config)


__all__ = ["SLIDE_TASK", "SlideEnv"]
