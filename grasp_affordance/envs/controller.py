"""The tasks' arm controller (OSC pose, variable stiffness) and the agent's 13-D action.

Agent action, every entry in [-1, 1]: ``[6 stiffness, 6 delta pose, 1 gripper]``. Stiffness ``a`` maps to
``kp = kp_max / 2 * (a + 1)`` (the fork's ``scale_stiffness``; kp 150 at a = 0), because robosuite 1.5 takes
raw kp. Delta pose is scaled by robosuite to at most ``max_delta_pos_m`` / ``max_delta_rot_rad`` per step,
relative to the current end-effector pose, in the base frame (= world frame here: the base is not rotated).
Gripper: -1 opens, +1 closes.

Two implementations of the same control law: ``lean`` (the default, :mod:`grasp_affordance.envs.osc`, computed
from MuJoCo's arrays in a compiled kernel) and ``robosuite`` (robosuite 1.5's own composite controller, the
reference, about three times slower). Both apply the paper's fork's torque rate limiter, which robosuite 1.5
lacks: the torque may change by at most 10 N m per 2 ms substep on joints 1-5 and 5 N m on joints 6-7, then
it is clipped to the actuator limits.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from robosuite.controllers import load_composite_controller_config

from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import check_one_of

ACTION_DIM = 13
"""Length of the agent's action."""
STIFFNESS = slice(0, 6)
"""Action entries that set the OSC stiffness kp (position x, y, z, then orientation)."""
DELTA_POSE = slice(6, 12)
"""Action entries for the end-effector position and axis-angle deltas."""
GRIPPER = 12
"""Action entry for the gripper."""
BACKENDS = ("lean", "robosuite")
"""Implementations of the arm controller."""
FORK_TORQUE_RATE_LIMIT = (10.0, 10.0, 10.0, 10.0, 10.0, 5.0, 5.0)
"""The paper's fork: largest torque change per physics substep of each arm joint [N m]."""


@dataclass(frozen=True)
class ControllerConfig:
    """OSC pose controller with variable kp, as in the paper's fork."""

    kp_max: float = 300.0
    """Upper kp limit [N/m or N m/rad]; the agent's stiffness range [-1, 1] maps onto [0, kp_max]."""
    max_delta_pos_m: float = 0.025
    """Largest end-effector position change commanded per env step [m] (the fork's halved output)."""
    max_delta_rot_rad: float = 0.25
    """Largest end-effector rotation change commanded per env step [rad]."""
    torque_rate_limit: tuple[float, ...] | None = FORK_TORQUE_RATE_LIMIT
    """Largest change of each arm joint's torque from one 2 ms substep to the next [N m], applied before the
    actuator clip (the paper's fork); ``None`` runs robosuite 1.5's controller without it."""
    backend: Literal["lean", "robosuite"] = "lean"
    """``lean``: the control law computed from MuJoCo's arrays (fast); ``robosuite``: robosuite's own
    controller (the reference it is tested against)."""

    def __post_init__(self) -> None:
        for name in ("kp_max", "max_delta_pos_m", "max_delta_rot_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"controller {name} must be a positive number, got {value!r}")
        check_one_of("controller backend", self.backend, BACKENDS)
        limit = self.torque_rate_limit
        if limit is not None and (len(limit) != 7 or not all(np.isfinite(v) and v > 0 for v in limit)):
            raise InputError(
                f"torque_rate_limit must be None or 7 positive numbers [N m per substep], got {limit!r}"
            )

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


class TorqueRateLimiter:
    """The paper's fork's torque rate limiter: each substep's arm torques [N m] move at most ``max_delta`` away
    from the previous substep's, then are clipped to the actuator range ``[low, high]``."""

    def __init__(self, max_delta: ArrayLike, low: ArrayLike, high: ArrayLike) -> None:
        self.max_delta = np.asarray(max_delta, dtype=np.float64)
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        if not self.max_delta.shape == self.low.shape == self.high.shape:
            raise InputError(
                f"rate limits {self.max_delta.shape} and actuator ranges {self.low.shape} must match"
            )
        self.last = np.zeros_like(self.max_delta)
        """The torques applied at the previous substep [N m]."""

    def reset(self, torques: ArrayLike) -> None:
        """Start a new episode as if ``torques`` (clipped to the actuator range) had just been applied."""
        self.last = np.clip(np.asarray(torques, dtype=np.float64), self.low, self.high)

    def __call__(self, torques: NDArray[np.float64]) -> NDArray[np.float64]:
        """The torques to apply now instead of ``torques``; they become the next substep's reference (the
        returned array is that reference, updated in place at the next call)."""
        _limit_in_place(np.asarray(torques, dtype=np.float64), self.last, self.max_delta, self.low, self.high)
        return self.last


@numba.njit(cache=True)  # type: ignore[misc]
def _limit_in_place(
    torques: NDArray[np.float64],
    last: NDArray[np.float64],
    max_delta: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
) -> None:  # pragma: no cover (compiled; tested through TorqueRateLimiter)
    # Runs every physics substep: two np.clip calls on 7 values cost more than the rest of the limiter.
    for i in range(torques.shape[0]):
        limited = min(max(torques[i], last[i] - max_delta[i]), last[i] + max_delta[i])
        last[i] = min(max(limited, low[i]), high[i])


def pregrasp_action() -> NDArray[np.float64]:
    """Agent action of the pregrasp steps: hold the pose at mid stiffness (a = 0) while closing the gripper."""
    a = np.zeros(ACTION_DIM)
    a[GRIPPER] = 1.0
    return a


__all__ = [
    "ACTION_DIM",
    "BACKENDS",
    "DELTA_POSE",
    "FORK_TORQUE_RATE_LIMIT",
    "GRIPPER",
    "STIFFNESS",
    "ControllerConfig",
    "TorqueRateLimiter",
    "pregrasp_action",
]
