"""Pinocchio model of the Panda arm with the fingers locked open: forward kinematics in the world frame."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from grasp_affordance.errors import GraspAffordanceError, InputError
from grasp_affordance.models.robot import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_OPEN_M,
    GRIP_FRAME,
    N_ARM_JOINTS,
    T_WORLD_BASE,
    write_panda_mjcf,
)
from grasp_affordance.models.se3 import FloatArray, invert

MAX_FINGER_OPEN_M = 0.05
"""Largest finger opening [m] accepted: the paper checks collisions with the fingers at 0.05, past the 0.04 limit."""


def as_config(q: ArrayLike, name: str = "q") -> FloatArray:
    """``q`` as a float array (7,) of finite joint angles [rad]; InputError otherwise."""
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (N_ARM_JOINTS,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be {N_ARM_JOINTS} finite joint angles [rad], got shape {arr.shape}")
    return arr


def as_pose(T: ArrayLike, name: str = "T") -> FloatArray:
    """``T`` as a (4, 4) rigid transform (orthonormal rotation, last row 0 0 0 1); InputError otherwise."""
    arr = np.asarray(T, dtype=np.float64)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite (4, 4) homogeneous transform, got shape {arr.shape}")
    R = arr[:3, :3]
    if (
        not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0])
        or not np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        or np.linalg.det(R) < 0
    ):
        raise InputError(
            f"{name} must be a rigid transform: rotation orthonormal with det +1, last row 0 0 0 1"
        )
    return arr


class PandaKinematics:
    """The 7-DoF arm of robosuite's Panda with both fingers locked at ``±finger_open_m``.

    Built from :func:`grasp_affordance.models.robot.panda_mjcf` (base at the XML origin), so Pinocchio's
    world frame is the robot base frame; :meth:`fk` maps results into the task world with ``T_world_base``.
    The end-effector frame is the BODY frame ``gripper0_eef`` (equal to robosuite's grip site).

    Attributes: ``model`` / ``data`` (reduced, nq = 7), ``collision_model`` (reduced, the MJCF's collision
    geoms as Pinocchio reads them: meshes as BVH), ``full_model`` / ``full_collision_model`` (nq = 9, with the
    finger slides, whose joint tree is MuJoCo's weld-body tree), ``grip_frame_id``, ``lower_rad`` /
    ``upper_rad`` (7,), ``T_world_base`` / ``T_base_world`` (4, 4).
    """

    def __init__(self, finger_open_m: float = FINGER_OPEN_M, T_world_base: ArrayLike = T_WORLD_BASE) -> None:
        if not 0.0 <= finger_open_m <= MAX_FINGER_OPEN_M:
            raise InputError(f"finger_open_m must be in [0, {MAX_FINGER_OPEN_M}] m, got {finger_open_m}")
        self.finger_open_m = float(finger_open_m)
        self.T_world_base = as_pose(T_world_base, "T_world_base").copy()
        self.T_base_world = invert(self.T_world_base)
        with tempfile.TemporaryDirectory(prefix="grasp_affordance_panda_") as tmp:
            # Pinocchio's MJCF parser reads files only; the XML's mesh paths are absolute.
            xml_path = str(write_panda_mjcf(Path(tmp) / "panda.xml"))
            self.full_model = pin.buildModelFromMJCF(xml_path)
            self.full_collision_model = pin.buildGeomFromMJCF(
                self.full_model, xml_path, pin.GeometryType.COLLISION
            )
        q_ref = pin.neutral(self.full_model)
        finger_ids = [self.full_model.getJointId(name) for name in FINGER_JOINT_NAMES]
        q_ref[self.full_model.joints[finger_ids[0]].idx_q] = self.finger_open_m
        q_ref[self.full_model.joints[finger_ids[1]].idx_q] = -self.finger_open_m
        self.model, self.collision_model = pin.buildReducedModel(
            self.full_model, self.full_collision_model, finger_ids, q_ref
        )
        if list(self.model.names)[1:] != list(ARM_JOINT_NAMES):
            raise GraspAffordanceError(f"expected the reduced Panda model to hold exactly {ARM_JOINT_NAMES}")
        self.data = self.model.createData()
        self.grip_frame_id = self.model.getFrameId(GRIP_FRAME, pin.FrameType.BODY)
        self.lower_rad = np.array(self.model.lowerPositionLimit, dtype=np.float64)
        self.upper_rad = np.array(self.model.upperPositionLimit, dtype=np.float64)

    @property
    def limits_rad(self) -> FloatArray:
        """Joint limits [rad], shape (7, 2): column 0 lower, column 1 upper."""
        return np.stack([self.lower_rad, self.upper_rad], axis=1)

    def fk_base(self, q: ArrayLike) -> FloatArray:
        """Pose (4, 4) of the grip frame in the robot BASE frame at arm configuration ``q`` [rad] (7,)."""
        pin.framesForwardKinematics(self.model, self.data, as_config(q))
        return np.array(self.data.oMf[self.grip_frame_id].homogeneous)

    def fk(self, q: ArrayLike) -> FloatArray:
        """``T_world_grip`` (4, 4): pose of the grip frame in the WORLD frame at ``q`` [rad] (7,)."""
        return self.T_world_base @ self.fk_base(q)

    def fk_batch(self, Q: ArrayLike) -> FloatArray:
        """``T_world_grip`` for each row of ``Q`` [rad] (N, 7); returns (N, 4, 4)."""
        Qa = np.asarray(Q, dtype=np.float64)
        if Qa.ndim != 2 or Qa.shape[1] != N_ARM_JOINTS or not np.all(np.isfinite(Qa)):
            raise InputError(
                f"Q must be finite joint angles [rad] of shape (N, {N_ARM_JOINTS}), got {Qa.shape}"
            )
        out = np.empty((Qa.shape[0], 4, 4))
        model, data, fid = self.model, self.data, self.grip_frame_id
        for i, q in enumerate(Qa):
            pin.forwardKinematics(model, data, q)
            out[i] = pin.updateFramePlacement(model, data, fid).homogeneous
        return self.T_world_base @ out

    def within_limits(self, q: ArrayLike, margin_rad: float = 0.0) -> bool:
        """True when every joint of ``q`` (7,) is at least ``margin_rad`` inside its limits."""
        qa = as_config(q)
        return bool(np.all(qa >= self.lower_rad + margin_rad) and np.all(qa <= self.upper_rad - margin_rad))

    def random_q(self, rng: np.random.Generator, n: int, margin_rad: float = 0.0) -> FloatArray:
        """``n`` configurations (n, 7) drawn uniformly at least ``margin_rad`` [rad] inside the joint limits."""
        if n < 0:
            raise InputError(f"n must be >= 0, got {n}")
        lo, hi = self.lower_rad + margin_rad, self.upper_rad - margin_rad
        if margin_rad < 0 or np.any(lo >= hi):
            raise InputError(f"margin_rad must be >= 0 and leave every joint a range, got {margin_rad}")
        return rng.uniform(lo, hi, size=(n, N_ARM_JOINTS))


__all__ = ["MAX_FINGER_OPEN_M", "PandaKinematics", "as_config", "as_pose"]
