"""The tasks' arm controller computed straight from MuJoCo's arrays: robosuite 1.5's OSC_POSE control law.

The law (Khatib's operational-space control as robosuite's ``OperationalSpaceController`` computes it, in
``variable_kp`` impedance mode with uncoupled position and orientation):

- the goal is set once per env step, from the grip site's pose after the step's first ``mj_step1``:
  ``x* = x + R_b δp`` and ``R* = (R_b exp(δr) R_bᵀ) R``, with ``δ`` the agent's delta pose scaled to
  ``±max_delta`` and ``R_b`` the robot base's orientation (deltas are in the base frame);
- every physics substep, with the arm's mass matrix ``M`` (7×7 block of the full one), the site Jacobian
  ``J = [J_p; J_r]`` (6×7), ``Λ = (J M⁻¹ Jᵀ)⁻¹`` and its diagonal blocks' own inverses ``Λ_p``, ``Λ_r``:
  ``τ = J_pᵀ Λ_p (k_p ∘ e_p − k_d ∘ v) + J_rᵀ Λ_r (k_p ∘ e_r − k_d ∘ ω) + b + N_τ`` with ``k_d = 2 √k_p``,
  ``b`` the bias (gravity and Coriolis) forces, and the nullspace pull toward the start configuration ``q₀``
  ``N_τ = (I − Jᵀ Λ J M⁻¹) M (10 (q₀ − q) − 2 √10 q̇) = M u − Jᵀ Λ J u``.

Then the paper's fork rate-limits the torque change per substep before the actuator clip
(:class:`~grasp_affordance.envs.controller.TorqueRateLimiter`). The arithmetic runs in one compiled kernel
(numba) on buffers allocated once; ``tests/test_osc.py`` checks it against robosuite's controller to 1e-9.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.envs.controller import DELTA_POSE, STIFFNESS, ControllerConfig, TorqueRateLimiter
from grasp_affordance.errors import InputError

NULLSPACE_KP = 10.0
"""Joint stiffness of the nullspace pull toward the start configuration (robosuite's ``joint_kp``)."""


@numba.njit(cache=True)  # type: ignore[misc]
def _osc_torques(
    mass_full: NDArray[np.float64],
    jac: NDArray[np.float64],
    qvel: NDArray[np.float64],
    qpos: NDArray[np.float64],
    bias: NDArray[np.float64],
    dof: NDArray[np.int64],
    qadr: NDArray[np.int64],
    site_pos: NDArray[np.float64],
    site_mat: NDArray[np.float64],
    goal_pos: NDArray[np.float64],
    goal_mat: NDArray[np.float64],
    kp: NDArray[np.float64],
    q0: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:  # pragma: no cover (compiled; tested through LeanOSC)
    n = dof.shape[0]
    mass = np.empty((n, n))
    jac_arm = np.empty((6, n))
    u = np.empty(n)
    null_kv = 2.0 * math.sqrt(NULLSPACE_KP)
    for i in range(n):
        for j in range(n):
            mass[i, j] = mass_full[dof[i], dof[j]]
        for r in range(6):
            jac_arm[r, i] = jac[r, dof[i]]
        u[i] = NULLSPACE_KP * (q0[i] - qpos[qadr[i]]) - null_kv * qvel[dof[i]]
    # Site velocity over every dof (as robosuite's get_site_xvelp/xvelr); the base is fixed, so its own
    # velocity, which robosuite subtracts, is zero.
    twist = jac @ qvel
    x = np.linalg.solve(mass, jac_arm.T)
    lam_inv = jac_arm @ x
    lam = np.linalg.inv(lam_inv)
    lam_pos = np.linalg.inv(np.ascontiguousarray(lam_inv[:3, :3]))
    lam_ori = np.linalg.inv(np.ascontiguousarray(lam_inv[3:, 3:]))
    # orientation error 0.5 Σ_i c_i × d_i (columns of current and desired), read off P = D Cᵀ.
    p = goal_mat @ site_mat.T
    force = np.empty(3)
    moment = np.empty(3)
    err_r = (0.5 * (p[2, 1] - p[1, 2]), 0.5 * (p[0, 2] - p[2, 0]), 0.5 * (p[1, 0] - p[0, 1]))
    for k in range(3):
        force[k] = kp[k] * (goal_pos[k] - site_pos[k]) - 2.0 * math.sqrt(kp[k]) * twist[k]
        moment[k] = kp[3 + k] * err_r[k] - 2.0 * math.sqrt(kp[3 + k]) * twist[3 + k]
    wrench = lam @ (jac_arm @ u)
    wrench[:3] = lam_pos @ force - wrench[:3]
    wrench[3:] = lam_ori @ moment - wrench[3:]
    tau = jac_arm.T @ wrench + mass @ u
    for i in range(n):
        out[i] = tau[i] + bias[dof[i]]


@numba.njit(cache=True)  # type: ignore[misc]
def _quaternion_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover (compiled)
    # robosuite's (compiled) quat2mat works on a float32 copy of the quaternion; the same arithmetic here keeps
    # the goal orientation, and so the torques, equal to robosuite's to ~1e-15 rather than ~1e-8.
    s = q.astype(np.float32)
    s *= math.sqrt(2.0 / np.dot(s, s))
    p = np.outer(s, s)
    return np.array(
        [
            [1.0 - p[2, 2] - p[3, 3], p[1, 2] - p[3, 0], p[1, 3] + p[2, 0]],
            [p[1, 2] + p[3, 0], 1.0 - p[1, 1] - p[3, 3], p[2, 3] - p[1, 0]],
            [p[1, 3] - p[2, 0], p[2, 3] + p[1, 0], 1.0 - p[1, 1] - p[2, 2]],
        ]
    )


def _rotation_from_axis_angle(rotvec: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix of an axis-angle vector [rad] (identity for the zero vector)."""
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return np.eye(3)
    q = np.empty(4)
    q[0] = np.cos(angle / 2.0)
    q[1:] = rotvec / angle * np.sin(angle / 2.0)
    return _quaternion_matrix(q)  # type: ignore[no-any-return]


class LeanOSC:
    """The arm's OSC pose controller and torque rate limiter on one compiled task model.

    ``reset`` at the start of an episode, ``set_goal`` once per env step after its first ``mj_step1``, then
    ``apply`` after every ``mj_step1`` (it writes the arm's ``data.ctrl``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site_name: str,
        base_site_name: str,
        joint_names: tuple[str, ...],
        actuator_names: tuple[str, ...],
        config: ControllerConfig,
    ) -> None:
        if len(joint_names) != len(actuator_names):
            raise InputError(f"{len(joint_names)} arm joints but {len(actuator_names)} actuators")
        self.model = model
        self.config = config
        self.site = model.site(site_name).id
        self.base_site = model.site(base_site_name).id
        self.dof = np.array([model.jnt_dofadr[model.joint(n).id] for n in joint_names], dtype=np.int64)
        self.qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in joint_names], dtype=np.int64)
        self.actuators = np.array([model.actuator(n).id for n in actuator_names], dtype=np.int64)
        self.ctrl_low, self.ctrl_high = model.actuator_ctrlrange[self.actuators].T.copy()
        n = len(joint_names)
        self.rate_limiter = (
            None
            if config.torque_rate_limit is None
            else TorqueRateLimiter(config.torque_rate_limit, self.ctrl_low, self.ctrl_high)
        )
        """The fork's torque rate limiter (``None`` when the config has none)."""
        self._mass = np.empty((model.nv, model.nv))
        self._jac = np.empty((6, model.nv))
        self._tau = np.empty(n)
        self.kp = np.full(6, config.kp_max / 2.0)
        """Current stiffness of the 3 position and 3 orientation axes."""
        self.q0 = np.zeros(n)
        """Nullspace target: the episode's start configuration [rad]."""
        self.goal_pos = np.zeros(3)
        """Goal of the grip site, world frame [m]."""
        self.goal_mat = np.eye(3)
        """Goal orientation of the grip site, world frame."""
        self._scale = np.array([config.max_delta_pos_m] * 3 + [config.max_delta_rot_rad] * 3)

    def reset(self, data: mujoco.MjData, initial_qpos: NDArray[np.float64]) -> None:
        """New episode at ``data``'s (forwarded) state: goal = current pose, nullspace target ``initial_qpos``,
        and the rate limiter's reference = the bias torques there (an arm holding itself still)."""
        self.q0 = np.asarray(initial_qpos, dtype=np.float64).copy()
        self.goal_pos = data.site_xpos[self.site].copy()
        self.goal_mat = data.site_xmat[self.site].reshape(3, 3).copy()
        self.kp = np.full(6, self.config.kp_max / 2.0)
        if self.rate_limiter is not None:
            self.rate_limiter.reset(data.qfrc_bias[self.dof])

    def set_goal(self, data: mujoco.MjData, action: NDArray[np.float64]) -> None:
        """Take robosuite's arm action (raw kp (6), then the delta pose in [-1, 1] (6)) at ``data``'s state."""
        self.kp = np.clip(action[STIFFNESS], 0.0, self.config.kp_max)
        delta = np.clip(action[DELTA_POSE], -1.0, 1.0) * self._scale
        base = data.site_xmat[self.base_site].reshape(3, 3)
        self.goal_pos = data.site_xpos[self.site] + base @ delta[:3]
        spin = base @ _rotation_from_axis_angle(delta[3:]) @ base.T
        self.goal_mat = spin @ data.site_xmat[self.site].reshape(3, 3)

    def torques(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """The control law's arm torques at ``data``'s state (after ``mj_step1``), before any limit [N m]."""
        mujoco.mj_fullM(self.model, self._mass, data.qM)
        mujoco.mj_jacSite(self.model, data, self._jac[:3], self._jac[3:], self.site)
        _osc_torques(
            self._mass,
            self._jac,
            data.qvel,
            data.qpos,
            data.qfrc_bias,
            self.dof,
            self.qadr,
            data.site_xpos[self.site],
            data.site_xmat[self.site].reshape(3, 3),
            self.goal_pos,
            self.goal_mat,
            self.kp,
            self.q0,
            self._tau,
        )
        return self._tau

    def apply(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """Compute, rate-limit and clip the torques, write them to ``data.ctrl``; returns what was written."""
        torques = self.torques(data)
        if self.rate_limiter is not None:
            ctrl = self.rate_limiter(torques)
        else:
            ctrl = np.clip(torques, self.ctrl_low, self.ctrl_high)
        data.ctrl[self.actuators] = ctrl
        return ctrl


class LeanGripper:
    """The Panda gripper's command as robosuite 1.5 runs it: each env step moves the two finger targets by
    ``±speed`` toward open (action < 0) or closed (> 0), within [-1, 1], mapped onto the actuators' ranges."""

    SPEED = 0.2
    """Change of the normalised finger command per env step (robosuite's ``PandaGripper.speed``)."""

    def __init__(self, model: mujoco.MjModel, actuator_names: tuple[str, ...]) -> None:
        if len(actuator_names) != 2:
            raise InputError(f"the Panda gripper has 2 finger actuators, got {len(actuator_names)}")
        self.actuators = np.array([model.actuator(n).id for n in actuator_names], dtype=np.int64)
        self._low, self._high = model.actuator_ctrlrange[self.actuators].T.copy()
        self._mid, self._half = 0.5 * (self._high + self._low), 0.5 * (self._high - self._low)
        self.command = np.zeros(len(actuator_names))
        """Normalised finger command in [-1, 1] (robosuite's ``current_action``)."""

    def reset(self) -> None:
        """Fingers commanded to the middle of their range, as robosuite's reset leaves them."""
        self.command = np.zeros(len(self.actuators))

    def set_goal(self, data: mujoco.MjData, action: float) -> None:
        """Move the command one step toward ``sign(action)`` and write the finger targets to ``data.ctrl``."""
        self.command = np.clip(self.command + np.array([-1.0, 1.0]) * self.SPEED * np.sign(action), -1.0, 1.0)
        data.ctrl[self.actuators] = np.clip(self._mid + self._half * self.command, self._low, self._high)


__all__ = ["NULLSPACE_KP", "LeanGripper", "LeanOSC"]
