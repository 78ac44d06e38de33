"""The tasks' 51-D observation, read straight from MuJoCo's arrays.

Order (the paper's fork: proprio-state then object-state):

===========================  =====  ============================================================
entry                        size   meaning
===========================  =====  ============================================================
``joint_pos_cos``            7      cos of the arm joint angles
``joint_pos_sin``            7      sin of the arm joint angles
``joint_vel``                7      arm joint velocities [rad/s]
``eef_pos``                  3      grip site position, world frame [m]
``eef_quat_xyzw``            4      hand body orientation (x, y, z, w), world frame
``gripper_qpos``             2      finger joint positions [m]
``gripper_qvel``             2      finger joint velocities [m/s]
``left_tip_force``           3      left fingertip force sensor, site frame (symlog of [N], see below)
``right_tip_force``          3      right fingertip force sensor, site frame (symlog of [N])
``object_pos``               3      origin of the object's moving body, world frame [m]
``handle_pos``               3      handle site position (see ``ObservationReader``), world frame [m]
``object_minus_eef_pos``     3      ``object_pos - eef_pos`` [m]
``handle_minus_eef_pos``     3      ``handle_pos - eef_pos`` [m]
``object_joint_pos``         1      object joint position ([rad] hinge, [m] slide; a lift: height [m])
===========================  =====  ============================================================

38 + 13 = 51 entries. The paper states 52 dimensions, but its code builds exactly these 51 for all three
tasks; no 52nd component exists, so this vector is the code's, not the text's. Raw arm joint angles are not
included (``arm_qpos_from_obs`` recovers them from the cos/sin entries).

The fingertip forces enter as ``symlog(f) = sign(f) ln(1 + |f|)`` of each component in newtons (``TipForces``
``"symlog"``, the default; ``tip_forces_newton`` inverts it), not raw as the authors fed them. Pressing on a
fixed part reads hundreds to thousands of newtons: with the fork's torque rate limiter restored, random
pushing in LEVER still reached 234 N at the 99th percentile and 1051 N at the maximum over 2921 steps (4721 N
without it), while every other entry stays within about 10. Fed raw, such readings dominated the networks'
first layers and the TD3 critic diverged after about 1000 LEVER episodes. symlog keeps the sign, is the
identity near 0 (the tip's own weight, 0.1 N, reads 0.09) and maps 1 N to 0.69, 100 N to 4.6 and the
largest finite float32 to 88.7, so the inputs stay bounded without clipping away how hard the grip is.
``"raw"`` gives the authors' newtons.
"""

from __future__ import annotations

import itertools
from types import MappingProxyType

import mujoco
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.models import ARM_JOINT_NAMES, GRIP_SITE_NAME, HAND_BODY_NAME, SCENE_FINGER_JOINT_NAMES
from grasp_affordance.models.scene_object import SceneObject
from grasp_affordance.vocabulary import TIP_FORCE_MODES, TipForces, check_one_of

_SIZES = (
    ("joint_pos_cos", 7),
    ("joint_pos_sin", 7),
    ("joint_vel", 7),
    ("eef_pos", 3),
    ("eef_quat_xyzw", 4),
    ("gripper_qpos", 2),
    ("gripper_qvel", 2),
    ("left_tip_force", 3),
    ("right_tip_force", 3),
    ("object_pos", 3),
    ("handle_pos", 3),
    ("object_minus_eef_pos", 3),
    ("handle_minus_eef_pos", 3),
    ("object_joint_pos", 1),
)


_ENDS = tuple(itertools.accumulate(size for _, size in _SIZES))
OBSERVATION_LAYOUT = MappingProxyType(
    {name: slice(end - size, end) for (name, size), end in zip(_SIZES, _ENDS, strict=True)}
)
"""Entry name -> slice of the observation vector, in order (read-only)."""
OBS_DIM = _ENDS[-1]
"""Length of the observation: 51."""
PROPRIO_DIM = 38
"""Length of the proprio-state part (the first entries)."""
TIP_FORCE_SENSORS = ("gripper0_right_left_tip_force", "gripper0_right_right_tip_force")
"""MuJoCo names of the (left, right) fingertip force sensors of ``TactilePandaGripper``."""
TIP_FORCES = slice(32, 38)
"""Entries of both fingertip forces (left then right)."""


def symlog(x: NDArray[np.floating]) -> NDArray[np.float64]:
    """``sign(x) ln(1 + |x|)``: the identity near 0, logarithmic for large magnitudes."""
    x = np.asarray(x, dtype=np.float64)
    return np.sign(x) * np.log1p(np.abs(x))


def tip_forces_newton(obs: NDArray[np.floating], tip_forces: TipForces = "symlog") -> NDArray[np.float64]:
    """The (left, right) fingertip forces [N], shape ``(..., 2, 3)``, from observations ``(..., 51)`` read with
    ``tip_forces``."""
    o = np.asarray(obs, dtype=np.float64)
    f = o[..., TIP_FORCES].reshape(*o.shape[:-1], 2, 3)
    return np.sign(f) * np.expm1(np.abs(f)) if tip_forces == "symlog" else f


def arm_qpos_from_obs(obs: NDArray[np.floating]) -> NDArray[np.float64]:
    """Arm joint angles [rad] in (-pi, pi], shape (..., 7), from observations of shape (..., 51)."""
    o = np.asarray(obs, dtype=np.float64)
    return np.arctan2(
        o[..., OBSERVATION_LAYOUT["joint_pos_sin"]], o[..., OBSERVATION_LAYOUT["joint_pos_cos"]]
    )


class ObservationReader:
    """Addresses of everything the observation reads in one compiled task model, and the read itself.

    For a ``lift`` task (a rigid object loose on a free joint) the object entries are its root body's origin
    (``object_pos``), its centre of mass (``handle_pos``) and its height above where it starts
    (``object_joint_pos``). An articulated object without a handle site gives its moving body's origin as
    ``handle_pos``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        obj: SceneObject,
        tip_forces: TipForces = "symlog",
        measure: str = "joint",
    ) -> None:
        check_one_of("tip_forces", tip_forces, TIP_FORCE_MODES)
        self.tip_forces = tip_forces
        """How the fingertip forces enter the observation."""
        self._arm_q = np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINT_NAMES])
        self._arm_v = np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINT_NAMES])
        self._finger_q = np.array([model.jnt_qposadr[model.joint(n).id] for n in SCENE_FINGER_JOINT_NAMES])
        self._finger_v = np.array([model.jnt_dofadr[model.joint(n).id] for n in SCENE_FINGER_JOINT_NAMES])
        self._tips = np.concatenate(
            [np.arange(3) + model.sensor_adr[model.sensor(n).id] for n in TIP_FORCE_SENSORS]
        )
        self.grip_site_id = int(model.site(GRIP_SITE_NAME).id)
        """Site id of the grip site (``eef_pos``)."""
        self._hand = model.body(HAND_BODY_NAME).id
        if measure == "lift":
            root = model.body(obj.root_body_name).id
            if (
                model.body_jntnum[root] != 1
                or model.jnt_type[model.body_jntadr[root]] != mujoco.mjtJoint.mjJNT_FREE
            ):
                raise InputError(f"object {obj.name!r} is not loose on one free joint, as a lift task needs")
            self.object_body_id = int(root)
            """Body whose origin is ``object_pos``: the object's moving body, or a loose object's root."""
            self._handle: tuple[str, int] = ("xipos", root)
            """The ``MjData`` array and row ``handle_pos`` is read from."""
            # The free joint's z coordinate; the object starts (qpos0) at its recorded pose.
            self.object_qpos_adr = int(model.jnt_qposadr[model.body_jntadr[root]]) + 2
            """``qpos`` address of the object coordinate (the joint, or the free joint's z)."""
            self.object_qpos_rest = float(model.qpos0[self.object_qpos_adr])
            """Value of ``qpos[object_qpos_adr]`` the coordinate counts from (0 for a joint)."""
        elif measure == "joint":
            if obj.joint_name is None or obj.moving_body_name is None:
                raise InputError(
                    f"object {obj.name!r} needs a joint and a moving body for a joint task; a rigid object lifts"
                )
            self.object_body_id = int(model.body(obj.moving_body_name).id)
            self._handle = (
                ("site_xpos", model.site(obj.handle_site_name).id)
                if obj.handle_site_name is not None
                else ("xpos", self.object_body_id)
            )
            self.object_qpos_adr = int(model.jnt_qposadr[model.joint(obj.joint_name).id])
            self.object_qpos_rest = 0.0
        else:
            raise InputError(f"measure must be 'joint' or 'lift', got {measure!r}")

    def object_coordinate(self, data: mujoco.MjData) -> float:
        """The task's object coordinate q at ``data``: joint position, or height above the start [m]."""
        return float(data.qpos[self.object_qpos_adr] - self.object_qpos_rest)

    def read(self, data: mujoco.MjData) -> NDArray[np.float32]:
        """The observation (51,) at ``data``'s current state."""
        out = np.empty(OBS_DIM, dtype=np.float64)
        q = data.qpos[self._arm_q]
        out[0:7] = np.cos(q)
        out[7:14] = np.sin(q)
        out[14:21] = data.qvel[self._arm_v]
        eef = data.site_xpos[self.grip_site_id]
        out[21:24] = eef
        quat = data.xquat[self._hand]
        out[24:27] = quat[1:]
        out[27] = quat[0]
        out[28:30] = data.qpos[self._finger_q]
        out[30:32] = data.qvel[self._finger_v]
        forces = data.sensordata[self._tips]
        out[32:38] = symlog(forces) if self.tip_forces == "symlog" else forces
        out[38:41] = data.xpos[self.object_body_id]
        array, row = self._handle
        out[41:44] = getattr(data, array)[row]
        out[44:47] = out[38:41] - eef
        out[47:50] = out[41:44] - eef
        out[50] = data.qpos[self.object_qpos_adr] - self.object_qpos_rest
        return out.astype(np.float32)


__all__ = [
    "OBSERVATION_LAYOUT",
    "OBS_DIM",
    "PROPRIO_DIM",
    "TIP_FORCES",
    "TIP_FORCE_MODES",
    "TIP_FORCE_SENSORS",
    "ObservationReader",
    "TipForces",
    "arm_qpos_from_obs",
    "symlog",
    "tip_forces_newton",
]
