"""The tasks' arm controller (OSC pose, variable stiffness) and the agent's 13-D action.

Agent action, every entry in [-1, 1]: ``[6 stiffness, 6 delta pose, 1 gripper]``. Stiffness ``a`` maps to
``kp = kp_max / 2 * (a + 1)`` (the fork's ``scale_stiffness``; kp 150 at a = 0), because robosuite 1.5 takes
raw kp. Delta pose is scaled by robosuite to at most ``max_delta_pos_m`` / ``max_delta_rot_rad`` per step,
relative to the current end-effector pose, in the base frame (= world frame here: the base is not rotated).
Gripper: -1 opens, +1 closes. Difference to the paper's robosuite 1.3 fork: 1.5 has no torque rate limiter.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from robosuite.controllers import load_composite_controller_config

from grasp_affordance.errors import InputError

ACTION_DIM = 13
"""Length of the agent's action."""
STIFFNESS = slice(0, 6)
"""Action entries that set the OSC stiffness kp (position x, y, z, then orientation)."""
DELTA_POSE = slice(6, 12)
"""Action entries for the end-effector position and axis-angle deltas."""
GRIPPER = 12
"""Action entry for the gripper."""


@dataclass(frozen=True)
class ControllerConfig:
    """OSC pose controller with variable kp, as in the paper's fork."""

    kp_max: float = 300.0
    """Upper kp limit [N/m or N m/rad]; the agent's stiffness range [-1, 1] maps onto [0, kp_max]."""
    max_delta_pos_m: float = 0.025
    """Largest end-effector position change commanded per env step [m] (the fork's halved output)."""
    max_delta_rot_rad: float = 0.25
    """Largest end-effector rotation change commanded per env step [rad]."""

    def __post_init__(self) -> None:
        for name in ("kp_max", "max_delta_pos_m", "max_delta_rot_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"controller {name} must be a positive number, got {value!r}")

    def robosuite_config(self) -> dict[str, Any]:
        """robosuite 1.5 composite controller config for the Panda with this OSC setting."""
        config = copy.deepcopy(load_composite_controller_config(robot="Panda"))
        pos, rot = self.max_delta_pos_m, self.max_delta_rot_rad
        config["body_parts"]["right"].update(
            type="OSC_POSE",
            impedance_mode="variable_kp",
            kp_limits=[0.0, self.kp_max],
            damping_ratio=1.0,
            input_max=1.0,
            input_min=-1.0,
            output_max=[pos, pos, pos, rot, rot, rot],
            output_min=[-pos, -pos, -pos, -rot, -rot, -rot],
            input_type="delta",
            input_ref_frame="base",
            uncouple_pos_ori=True,
            interpolation=None,
        )
        return config

    def to_robosuite(self, action: ArrayLike) -> NDArray[np.float64]:
        """robosuite's action (raw kp first) from an agent action in [-1, 1]^13; out-of-range entries are clipped."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (ACTION_DIM,):
            raise InputError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError("action holds non-finite values")
        out = np.clip(a, -1.0, 1.0)
        out[STIFFNESS] = self.kp_max / 2.0 * (out[STIFFNESS] + 1.0)
        return out


def pregrasp_action() -> NDArray[np.float64]:
    """Agent action of the pregrasp steps: hold the pose at mid stiffness (a = 0) while closing the gripper."""
    a = np.zeros(ACTION_DIM)
    a[GRIPPER] = 1.0
    return a


__all__ = ["ACTION_DIM", "DELTA_POSE", "GRIPPER", "STIFFNESS", "ControllerConfig", "pregrasp_action"]
