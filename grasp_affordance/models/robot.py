"""The robosuite Panda arm with its Panda gripper on the Rethink mount, as one MJCF document.

The XML is assembled by robosuite exactly as its ``Robot.load_model`` does (arm, default mount, gripper on
``robot0_right_hand``), so Pinocchio and a standalone MuJoCo model see the same bodies and geoms as the
robot inside a task. Mesh paths in the XML are absolute, so the text can be written anywhere.

Names are those of the standalone model (``gripper0_*``); inside a robosuite env the gripper prefix is
``gripper0_right_`` instead.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from grasp_affordance.atomic import write_text_atomic
from grasp_affordance.errors import InputError
from grasp_affordance.models.se3 import FloatArray, make_pose

BASE_BODY = "robot0_base"
"""MuJoCo body of the robot base (the frame every kinematic quantity here is relative to)."""
BASE_POS_WORLD: FloatArray = np.array([-0.56, 0.0, 0.912])
"""Position [m] of ``robot0_base`` in the world frame of the Door, Lever and Slide scenes (rotation: identity)."""
T_WORLD_BASE: FloatArray = make_pose(BASE_POS_WORLD)
"""Pose (4, 4) of the robot base in the world frame."""

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"robot0_joint{i}" for i in range(1, 8))
"""The seven revolute arm joints, base to wrist."""
N_ARM_JOINTS = len(ARM_JOINT_NAMES)
"""Number of actuated arm joints; every arm configuration ``q`` has shape (7,)."""
FINGER_JOINT_NAMES: tuple[str, str] = ("gripper0_finger_joint1", "gripper0_finger_joint2")
"""The two finger slides; joint1 opens towards +, joint2 towards -."""
ARM_JOINT_LIMITS_RAD: FloatArray = np.array(
    [
        [-2.8973, 2.8973],
        [-1.7628, 1.7628],
        [-2.8973, 2.8973],
        [-3.0718, -0.0698],
        [-2.8973, 2.8973],
        [-0.0175, 3.7525],
        [-2.8973, 2.8973],
    ]
)
"""Lower and upper limits [rad] of the arm joints, shape (7, 2), as in robosuite's robot.xml."""
INIT_QPOS: FloatArray = np.array([0.0, np.pi / 16.0, 0.0, -5.0 * np.pi / 6.0, 0.0, np.pi - 0.2, np.pi / 4.0])
"""robosuite's default arm configuration [rad], shape (7,): gripper pointing down in front of the base."""
FINGER_OPEN_M = 0.04
"""Finger slide position [m] of a fully open hand (joint1 at +0.04, joint2 at -0.04)."""

GRIP_FRAME = "gripper0_eef"
"""Body whose frame equals robosuite's grip site: z = approach (palm to fingertips), x = closing axis."""
GRIP_SITE = "gripper0_grip_site"
"""MuJoCo site at the origin of ``GRIP_FRAME``; Pinocchio 4.1 misplaces it, so kinematics use the body."""


@functools.lru_cache(maxsize=8)
def _panda_mjcf_cached(base_pos: tuple[float, float, float]) -> str:
    # robosuite is imported here, not at module level, so that importing the models layer stays cheap.
    from robosuite.models.bases import robot_base_factory
    from robosuite.models.grippers import PandaGripper
    from robosuite.models.robots import Panda

    robot = Panda(idn=0)
    robot.add_base(base=robot_base_factory(robot.default_base, idn=0))
    robot.add_gripper(PandaGripper(idn=0), robot.eef_name["right"])
    # set_base_xpos places the mount's bottom (its pos minus bottom_offset is what lands on the root body),
    # so compensate to put robot0_base itself at base_pos.
    robot.set_base_xpos(np.array(base_pos) + robot.bottom_offset)
    xml: str = robot.get_xml()
    return xml


def panda_mjcf(base_pos: ArrayLike = (0.0, 0.0, 0.0)) -> str:
    """MJCF text of the Panda + gripper + mount, with ``robot0_base`` at ``base_pos`` [m] (3,), no rotation.

    The default puts the base at the XML's origin, which makes the XML's world frame the robot base frame.
    """
    pos = np.asarray(base_pos, dtype=np.float64)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise InputError(f"base_pos must be 3 finite numbers [m], got {np.asarray(base_pos)!r}")
    return _panda_mjcf_cached((float(pos[0]), float(pos[1]), float(pos[2])))


def write_panda_mjcf(path: str | os.PathLike[str], base_pos: ArrayLike = (0.0, 0.0, 0.0)) -> Path:
    """Write :func:`panda_mjcf` to ``path`` atomically (for loaders that only read files) and return the path."""
    target = Path(path)
    write_text_atomic(target, panda_mjcf(base_pos))
    return target


__all__ = [
    "ARM_JOINT_LIMITS_RAD",
    "ARM_JOINT_NAMES",
    "BASE_BODY",
    "BASE_POS_WORLD",
    "FINGER_JOINT_NAMES",
    "FINGER_OPEN_M",
    "GRIP_FRAME",
    "GRIP_SITE",
    "INIT_QPOS",
    "N_ARM_JOINTS",
    "T_WORLD_BASE",
    "panda_mjcf",
    "write_panda_mjcf",
]
