"""SE(3) helpers on plain numpy arrays.

Conventions: a pose ``T_a_b`` is the (4, 4) homogeneous transform of frame ``b`` expressed in frame ``a``,
so ``T_a_c = T_a_b @ T_b_c``. Quaternions are ``(w, x, y, z)`` (MuJoCo's order) unless a name says
``xyzw``. Positions are in metres, angles in radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def quat_to_matrix(quat_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a unit quaternion ``(w, x, y, z)``; the quaternion is normalised first."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-12:
        raise ValueError(f"expected a non-zero quaternion (w, x, y, z) of shape (4,), got {q!r}")
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def make_pose(position: ArrayLike, rotation: ArrayLike | None = None) -> FloatArray:
    """Homogeneous transform (4, 4) from a position [m] (3,) and a rotation matrix (3, 3) or quaternion (4,)."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(position, dtype=np.float64)
    if rotation is not None:
        r = np.asarray(rotation, dtype=np.float64)
        T[:3, :3] = quat_to_matrix(r) if r.shape == (4,) else r
    return T


def invert(T: ArrayLike) -> FloatArray:
    """Inverse of a homogeneous transform (..., 4, 4), using the rotation's transpose."""
    M = np.asarray(T, dtype=np.float64)
    out = np.zeros_like(M)
    Rt = np.swapaxes(M[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, M[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def rotation_about(axis: ArrayLike, angle_rad: float) -> FloatArray:
    """Rotation matrix (3, 3) of ``angle_rad`` about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1 - np.cos(angle_rad)) * (K @ K)


def rotation_angle(R: ArrayLike) -> FloatArray:
    """Angle [rad] of rotation matrices (..., 3, 3), in [0, pi]."""
    m = np.asarray(R, dtype=np.float64)
    # atan2 of sine and cosine rather than arccos of the cosine alone: exact to rounding at small angles too
    # (arccos cannot resolve angles below about 1e-8 rad, the scale of IK residuals).
    c = (np.trace(m, axis1=-2, axis2=-1) - 1.0) / 2.0
    axis = np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1
    )
    return np.arctan2(np.linalg.norm(axis, axis=-1) / 2.0, c)


def pose_error(T_a: ArrayLike, T_b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position error [m] and rotation error [rad] between poses (..., 4, 4)."""
    A = np.asarray(T_a, dtype=np.float64)
    B = np.asarray(T_b, dtype=np.float64)
    pos = np.linalg.norm(A[..., :3, 3] - B[..., :3, 3], axis=-1)
    rot = rotation_angle(np.swapaxes(A[..., :3, :3], -1, -2) @ B[..., :3, :3])
    return pos, rot


__all__ = [
    "FloatArray",
    "invert",
    "make_pose",
    "pose_error",
    "quat_to_matrix",
    "rotation_about",
    "rotation_angle",
]
