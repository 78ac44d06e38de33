"""The full task scene (arena, table, Panda with tactile gripper, object) as a bare MuJoCo model for offline checks.

It is assembled by the same ``compose_task`` the environments use, with the robot model built by robosuite's
own robot loader, so names, poses and geoms are those of the environments.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from robosuite.robots import ROBOT_CLASS_MAPPING

from grasp_affordance.errors import InputError
from grasp_affordance.models.arena import TaskArena, compose_task
from grasp_affordance.models.gripper import TACTILE_GRIPPER_NAME
from grasp_affordance.models.robot import ARM_JOINT_NAMES, FINGER_OPEN_M
from grasp_affordance.models.scene_object import SceneObject
from grasp_affordance.models.se3 import make_pose
from grasp_affordance.models.table import TABLE_BODY_NAME

ROBOT_NAME = "Panda"
"""robosuite robot used by every task."""
GRIP_SITE_NAME = "gripper0_right_grip_site"
"""MuJoCo name of the grip site (the frame grasps are expressed in) in task scenes (``robot.GRIP_SITE`` is the
standalone robot model's)."""
HAND_BODY_NAME = "robot0_right_hand"
"""MuJoCo name of the hand body."""
SCENE_FINGER_JOINT_NAMES = ("gripper0_right_finger_joint1", "gripper0_right_finger_joint2")
"""MuJoCo names of the (left, right) finger slide joints in task scenes (``robot.FINGER_JOINT_NAMES`` are the
standalone robot model's)."""
FINGER_OPEN_QPOS = (FINGER_OPEN_M, -FINGER_OPEN_M)
"""Finger joint positions [m] with the gripper fully open (the joint limits)."""


@dataclass(frozen=True)
class Scene:
    """A compiled task scene and the addresses of the parts that offline checks touch."""

    obj: SceneObject
    """The object in the scene."""
    model: mujoco.MjModel
    """Compiled MuJoCo model."""
    data: mujoco.MjData
    """Its state; ``build_scene`` leaves it forwarded."""
    arm_qpos_adr: NDArray[np.int64]
    """``qpos`` addresses of the 7 arm joints, shape (7,)."""
    arm_dof_adr: NDArray[np.int64]
    """``qvel`` addresses of the 7 arm joints, shape (7,)."""
    arm_limits_rad: NDArray[np.float64]
    """Arm joint limits [rad], shape (7, 2)."""
    finger_qpos_adr: NDArray[np.int64]
    """``qpos`` addresses of the (left, right) finger joints, shape (2,)."""
    object_qpos_adr: int | None
    """``qpos`` address of the object's joint, None if the object is rigid."""
    grip_site_id: int
    """Site id of ``GRIP_SITE_NAME``."""
    robot_geom_ids: NDArray[np.int64]
    """Colliding geoms of the arm, gripper and mount."""
    object_geom_ids: NDArray[np.int64]
    """Colliding geoms of the object."""
    table_geom_ids: NDArray[np.int64]
    """Colliding geoms of the table (empty without a table)."""

    def T_world_grip(self) -> NDArray[np.float64]:
        """Pose (4, 4) of the grip site in the world frame at the current kinematics."""
        site = self.grip_site_id
        return make_pose(self.data.site_xpos[site], self.data.site_xmat[site].reshape(3, 3))


@dataclass(frozen=True)
class Contact:
    """A robot geom touching an object or table geom."""

    robot_geom: str
    """MuJoCo name of the robot's geom."""
    other_geom: str
    """MuJoCo name of the object's or table's geom."""
    other_kind: str
    """``"object"`` or ``"table"``."""
    depth_m: float
    """Penetration depth [m] (positive when the geoms overlap)."""
    position_world: NDArray[np.float64]
    """Contact point [m] in the world frame, shape (3,)."""


def build_scene(obj: SceneObject, arm_qpos: ArrayLike | None = None, finger_open: bool = True) -> Scene:
    """Compile arena + table + Panda (mount at the task base) + ``TactilePandaGripper`` + ``obj``.

    The arm is put at ``arm_qpos`` [rad] (robosuite's Panda home pose when None), the fingers open at
    ``FINGER_OPEN_QPOS`` (or closed at 0) and the object joint at 0; the state is forwarded.
    """
    robot = ROBOT_CLASS_MAPPING[ROBOT_NAME](robot_type=ROBOT_NAME, idn=0, gripper_type=TACTILE_GRIPPER_NAME)
    robot.load_model()
    task = compose_task(TaskArena(obj.table), robot.robot_model, obj)
    model = mujoco.MjModel.from_xml_string(task.get_xml())
    data = mujoco.MjData(model)
    joints = [model.joint(n) for n in ARM_JOINT_NAMES]
    roots = {
        model.body_rootid[model.body(b).id]
        for b in (robot.robot_model.root_body, robot.robot_model.base.root_body)
    }
    colliding = np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    root_of = model.body_rootid[model.geom_bodyid[colliding]]
    obj_root = model.body_rootid[model.body(obj.root_body_name).id]
    table_ids = colliding[model.geom_bodyid[colliding] == model.body(TABLE_BODY_NAME).id] if obj.table else []
    scene = Scene(
        obj=obj,
        model=model,
        data=data,
        arm_qpos_adr=np.array([model.jnt_qposadr[j.id] for j in joints], dtype=np.int64),
        arm_dof_adr=np.array([model.jnt_dofadr[j.id] for j in joints], dtype=np.int64),
        arm_limits_rad=np.array([model.jnt_range[j.id] for j in joints], dtype=np.float64),
        finger_qpos_adr=np.array(
            [model.jnt_qposadr[model.joint(n).id] for n in SCENE_FINGER_JOINT_NAMES], dtype=np.int64
        ),
        object_qpos_adr=int(model.jnt_qposadr[model.joint(obj.joint_name).id]) if obj.joint_name else None,
        grip_site_id=int(model.site(GRIP_SITE_NAME).id),
        robot_geom_ids=colliding[np.isin(root_of, list(roots))].astype(np.int64),
        object_geom_ids=colliding[root_of == obj_root].astype(np.int64),
        table_geom_ids=np.asarray(table_ids, dtype=np.int64),
    )
    set_configuration(scene, robot.robot_model.init_qpos if arm_qpos is None else arm_qpos, finger_open)
    return scene


def set_configuration(scene: Scene, arm_qpos: ArrayLike, finger_open: bool = True) -> None:
    """Write the arm joints [rad] and the fingers (open or closed), zero all velocities and forward."""
    q = np.asarray(arm_qpos, dtype=np.float64)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise InputError(f"arm_qpos must be 7 finite joint angles [rad], got shape {q.shape}")
    scene.data.qpos[scene.arm_qpos_adr] = q
    scene.data.qpos[scene.finger_qpos_adr] = FINGER_OPEN_QPOS if finger_open else (0.0, 0.0)
    scene.data.qvel[:] = 0.0
    mujoco.mj_forward(scene.model, scene.data)


def robot_contacts(scene: Scene, arm_qpos: ArrayLike, max_depth_m: float = 1e-3) -> list[Contact]:
    """Contacts between the robot (fingers open) at ``arm_qpos`` and the object or table deeper than ``max_depth_m``."""
    set_configuration(scene, arm_qpos, finger_open=True)
    model, data = scene.model, scene.data
    robot = set(scene.robot_geom_ids.tolist())
    others = {int(g): "object" for g in scene.object_geom_ids} | {
        int(g): "table" for g in scene.table_geom_ids
    }
    contacts = data.contact
    out = []
    for k in range(data.ncon):
        g1, g2 = int(contacts.geom1[k]), int(contacts.geom2[k])
        if g2 in robot:
            g1, g2 = g2, g1
        depth = -float(contacts.dist[k])
        if g1 not in robot or g2 not in others or depth <= max_depth_m:
            continue
        out.append(
            Contact(
                robot_geom=model.geom(g1).name,
                other_geom=model.geom(g2).name,
                other_kind=others[g2],
                depth_m=depth,
                position_world=np.array(contacts.pos[k], dtype=np.float64),
            )
        )
    return out


__all__ = [
    "FINGER_OPEN_QPOS",
    "GRIP_SITE_NAME",
    "HAND_BODY_NAME",
    "ROBOT_NAME",
    "SCENE_FINGER_JOINT_NAMES",
    "Contact",
    "Scene",
    "build_scene",
    "robot_contacts",
    "set_configuration",
]
