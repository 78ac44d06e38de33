"""The task arena (floor, lights, table slab) and the one function that assembles a task scene.

``compose_task`` is shared by the offline MuJoCo scene (``build_scene``), the collision-geometry export
(``SceneObject.collision_meshes``) and the robosuite environments, so that all three see the same model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from robosuite.models.arenas import Arena
from robosuite.models.robots import RobotModel
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.mjcf_utils import array_to_string, new_body, new_geom, new_site, xml_path_completion

from grasp_affordance.models.table import TABLE_BODY_NAME, TABLE_GEOM_NAME, Table

if TYPE_CHECKING:
    from grasp_affordance.models.scene_object import SceneObject

ROBOT_MOUNT_XPOS_WORLD = (-0.56, 0.0, 0.0)
"""Where robosuite's ``set_base_xpos`` puts the Panda's mount [m]: the tasks' table-type offset
``-0.16 - L/2`` for a table of length L = 0.8. The mount lifts link0 to (-0.56, 0, 0.912)."""


class TaskArena(Arena):
    """robosuite's empty arena (floor, walls, light, cameras) plus an optional colliding table slab."""

    def __init__(self, table: Table | None) -> None:
        super().__init__(xml_path_completion("arenas/empty_arena.xml"))
        self.table = table
        if table is None:
            return
        body = new_body(name=TABLE_BODY_NAME, pos=table.center_world)
        half = array_to_string(table.half_size_m)
        body.append(new_geom(name=TABLE_GEOM_NAME, type="box", size=half, group=0, rgba="0.5 0.5 0.5 0"))
        body.append(
            new_geom(
                name="table_visual",
                type="box",
                size=half,
                group=1,
                contype=0,
                conaffinity=0,
                rgba="0.85 0.85 0.8 1",
            )
        )
        body.append(
            new_site(name="table_top", pos=(0, 0, table.half_size_m[2]), size=(0.001,), rgba=(0, 0, 0, 0))
        )
        self.worldbody.append(body)


def compose_task(
    arena: TaskArena, robot_model: RobotModel | None, obj: SceneObject, free_object: bool = False
) -> ManipulationTask:
    """The MJCF task: ``arena`` + the robot (its mount placed at ``ROBOT_MOUNT_XPOS_WORLD``) + ``obj``.

    The object is placed at its pose (``obj.position``, ``obj.quat_wxyz``), welded there or, with
    ``free_object`` (a rigid object only), loose on a free joint that starts there; nothing is randomised.
    ``robot_model`` may be None for an object-only scene (used to read the object's collision geometry);
    it is modified in place (its base position is set).
    """
    robots = []
    if robot_model is not None:
        robot_model.set_base_xpos(np.asarray(ROBOT_MOUNT_XPOS_WORLD))
        robots.append(robot_model)
    return ManipulationTask(
        mujoco_arena=arena, mujoco_robots=robots, mujoco_objects=[obj.mujoco_object(free_object)]
    )


__all__ = ["ROBOT_MOUNT_XPOS_WORLD", "TaskArena", "compose_task"]
