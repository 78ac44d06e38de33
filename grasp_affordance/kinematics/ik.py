"""Inverse kinematics of the Panda grip frame: Levenberg–Marquardt damped least squares with random restarts.

Each iteration works in the LOCAL frame of the grip frame: ``err = log6(oMf⁻¹ · oMdes)``, Jacobian
``J = -Jlog6((oMf⁻¹ · oMdes)⁻¹) · J_local``, step ``v = -Jᵀ (J Jᵀ + λ I)⁻¹ err`` with ``λ = λ₀ + c‖err‖²``.
The loop is plain Python over Pinocchio's C++ primitives, so it is kept to a handful of calls per iteration;
short iteration caps with more restarts converge faster overall than long runs from bad seeds.

Joints are clipped into the limits shrunk by ``margin_rad`` at every step, so every converged solution is at
least ``margin_rad`` inside its limits (the tasks terminate within 0.1 rad of a limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dposv

from grasp_affordance.errors import InputError
from grasp_affordance.kinematics.model import PandaKinematics, as_config, as_pose
from grasp_affordance.models.se3 import FloatArray


@dataclass(frozen=True)
class IKConfig:
    """Settings of :func:`solve_ik` and :func:`diverse_solutions`."""

    damping: float = 1e-6
    """Base LM damping λ₀; the damping used is λ₀ + ``err_damping`` · ‖err‖²."""
    err_damping: float = 0.03
    """Weight of the squared log6 error in the damping: damps long steps far from the target."""
    max_iters: int = 12
    """Iterations per attempt before giving up on its seed."""
    max_restarts: int = 300
    """Extra attempts from uniform random seeds after the first one fails."""
    pos_tol_m: float = 1e-4
    """Position tolerance [m] of a solution."""
    rot_tol_rad: float = 1e-3
    """Rotation tolerance [rad] of a solution (angle of the residual rotation)."""
    max_step_rad: float = 1.5
    """Cap on the joint-space step norm ‖v‖ [rad] of one iteration."""
    margin_rad: float = 0.1
    """Every joint of an accepted solution stays at least this far [rad] inside its limits."""
    polish_iters: int = 2
    """Extra iterations once within tolerance: near a solution LM converges quadratically, so two more
    steps cut the residual from ~1e-4 to ~1e-9 for the cost of two iterations."""

    def __post_init__(self) -> None:
        if not self.damping > 0:
            raise InputError(f"IKConfig.damping must be > 0, got {self.damping}")
        if not self.err_damping >= 0:
            raise InputError(f"IKConfig.err_damping must be >= 0, got {self.err_damping}")
        if self.max_iters < 1:
            raise InputError(f"IKConfig.max_iters must be >= 1, got {self.max_iters}")
        if self.max_restarts < 0:
            raise InputError(f"IKConfig.max_restarts must be >= 0, got {self.max_restarts}")
        if not (self.pos_tol_m > 0 and self.rot_tol_rad > 0):
            raise InputError(
                f"IKConfig tolerances must be > 0, got {self.pos_tol_m} m, {self.rot_tol_rad} rad"
            )
        if not self.max_step_rad > 0:
            raise InputError(f"IKConfig.max_step_rad must be > 0, got {self.max_step_rad}")
        if self.polish_iters < 0:
            raise InputError(f"IKConfig.polish_iters must be >= 0, got {self.polish_iters}")
        if not 0 <= self.margin_rad < 0.5:
            raise InputError(f"IKConfig.margin_rad must be in [0, 0.5) rad, got {self.margin_rad}")


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK solve. When ``success`` is False, ``q`` is the closest configuration found."""

    q: FloatArray
    """Arm configuration [rad], shape (7,), within the limits shrunk by ``IKConfig.margin_rad``."""
    success: bool
    """True when both errors are within the configured tolerances."""
    pos_err_m: float
    """Distance [m] between the reached and the target grip-frame positions."""
    rot_err_rad: float
    """Angle [rad] of the rotation between the reached and the target grip-frame orientations."""
    iters: int
    """LM iterations spent, summed over all attempts."""
    attempts: int
    """Seeds tried: 1 + restarts used (for :func:`diverse_solutions`, seeds tried until this one was kept)."""


class _Attempt:
    """One LM run from one seed toward one target; holds the per-target state so iterations allocate little."""

    def __init__(self, kin: PandaKinematics, T_world_target: FloatArray, cfg: IKConfig) -> None:
        self.model, self.data, self.fid = kin.model, kin.data, kin.grip_frame_id
        self.oMdes = pin.SE3(kin.T_base_world @ T_world_target)
        self.lo = kin.lower_rad + cfg.margin_rad
        self.hi = kin.upper_rad - cfg.margin_rad
        self.cfg = cfg
        self.eye6 = np.eye(6)

    def run(self, q0: FloatArray) -> tuple[FloatArray, bool, float, float, int]:
        """(q, converged, position error [m], rotation error [rad], iterations) from seed ``q0`` (7,)."""
        model, data, fid, oMdes = self.model, self.data, self.fid, self.oMdes
        cfg, lo, hi, eye6 = self.cfg, self.lo, self.hi, self.eye6
        pos_tol, rot_tol, cap = cfg.pos_tol_m, cfg.rot_tol_rad, cfg.max_step_rad
        lam0, lam_err = cfg.damping, cfg.err_damping
        q = q0.clip(lo, hi)
        best = (q, np.inf, np.inf)
        converged = False
        polish_left = cfg.polish_iters
        it = 0
        while True:
            pin.computeJointJacobians(model, data, q)
            iMd = pin.updateFramePlacement(model, data, fid).actInv(oMdes)
            err = pin.log6(iMd).vector
            p = iMd.translation
            pos_err = math.sqrt(p.dot(p))
            rot_err = math.sqrt(err[3:].dot(err[3:]))
            ok = pos_err < pos_tol and rot_err < rot_tol
            # Once converged, only converged iterates may replace the best one.
            if (ok and not converged) or ((ok or not converged) and pos_err + rot_err < best[1] + best[2]):
                best = (q, pos_err, rot_err)
            if ok:
                converged = True
                if polish_left == 0:
                    break
                polish_left -= 1
            elif converged or it >= cfg.max_iters:
                break
            J = pin.Jlog6(iMd.inverse()).dot(pin.getFrameJacobian(model, data, fid, pin.LOCAL))
            # J here is the negated task Jacobian, so the LM step is +Jᵀ(JJᵀ + λI)⁻¹ err; dposv (Cholesky)
            # is used directly because np.linalg.solve costs 5x more per call on a 6x6 system.
            v = J.T.dot(dposv(J.dot(J.T) + (lam0 + lam_err * err.dot(err)) * eye6, err)[1])
            vn = math.sqrt(v.dot(v))
            if vn > cap:
                v *= cap / vn
            q = (q + v).clip(lo, hi)
            it += 1
        return best[0], converged, best[1], best[2], it


def solve_ik(
    kin: PandaKinematics,
    T_world_target: ArrayLike,
    rng: np.random.Generator,
    cfg: IKConfig = IKConfig(),
    q_init: ArrayLike | None = None,
) -> IKResult:
    """Arm configuration putting the grip frame at ``T_world_target`` (4, 4, world frame).

    The first attempt starts from ``q_init`` (7,) when given, else from a uniform random seed inside the
    shrunk limits; each failure restarts from a new random seed, up to ``cfg.max_restarts`` times. Not
    converging is a result (``success=False``), not an exception.
    """
    attempt = _Attempt(kin, as_pose(T_world_target, "T_world_target"), cfg)
    seed = as_config(q_init, "q_init") if q_init is not None else rng.uniform(attempt.lo, attempt.hi)
    best_q, best_pos, best_rot = seed, np.inf, np.inf
    total_iters = 0
    for n in range(1, cfg.max_restarts + 2):
        q, ok, pos_err, rot_err, iters = attempt.run(seed)
        total_iters += iters
        if ok:
            return IKResult(q.copy(), True, pos_err, rot_err, total_iters, n)
        if pos_err + rot_err < best_pos + best_rot:
            best_q, best_pos, best_rot = q, pos_err, rot_err
        seed = rng.uniform(attempt.lo, attempt.hi)
    return IKResult(best_q.copy(), False, best_pos, best_rot, total_iters, cfg.max_restarts + 1)


def joint_distance_rad(q_a: FloatArray, q_b: FloatArray) -> float:
    """Max-abs (L∞) joint-space distance [rad] between two configurations (7,)."""
    return float(np.max(np.abs(q_a - q_b)))


def diverse_solutions(
    kin: PandaKinematics,
    T_world_target: ArrayLike,
    k: int,
    rng: np.random.Generator,
    cfg: IKConfig = IKConfig(),
    min_separation_rad: float = 0.3,
    accept: Callable[[FloatArray], bool] | None = None,
    max_attempts: int = 200,
) -> list[IKResult]:
    """Up to ``k`` successful solutions for one target, pairwise at least ``min_separation_rad`` apart.

    Separation is the max-abs (L∞) joint distance: two solutions differ by at least ``min_separation_rad``
    in some joint. Every single-seed attempt starts from a fresh uniform random seed; a converged solution
    is kept if it is far enough from those already kept and ``accept(q)`` is true (e.g. collision-free).
    Stops after ``k`` solutions or ``max_attempts`` seeds; fewer than ``k`` (possibly none) is a result.
    """
    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    if min_separation_rad < 0:
        raise InputError(f"min_separation_rad must be >= 0, got {min_separation_rad}")
    if max_attempts < 1:
        raise InputError(f"max_attempts must be >= 1, got {max_attempts}")
    attempt = _Attempt(kin, as_pose(T_world_target, "T_world_target"), cfg)
    kept: list[IKResult] = []
    for n in range(1, max_attempts + 1):
        q, ok, pos_err, rot_err, iters = attempt.run(rng.uniform(attempt.lo, attempt.hi))
        if not ok or any(joint_distance_rad(q, r.q) < min_separation_rad for r in kept):
            continue
        if accept is not None and not accept(q):
            continue
        kept.append(IKResult(q.copy(), True, pos_err, rot_err, iters, n))
        if len(kept) == k:
            break
    return kept


__all__ = ["IKConfig", "IKResult", "diverse_solutions", "joint_distance_rad", "solve_ik"]
