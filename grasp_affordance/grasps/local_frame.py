"""GPG's local reference frame at a surface point, and the hand orientations built on it.

From the normals n_i within ``radius_m`` of a point, M = Σ n_i n_iᵀ. Its eigenvector of the smallest
eigenvalue is the curvature axis (the direction along which normals do not change, e.g. a handle's axis), the
one of the largest is the averaged surface normal, and binormal = axis × normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from grasp_affordance.errors import InputError
from grasp_affordance.models.se3 import FloatArray


@dataclass(frozen=True)
class LocalFrames:
    """Local reference frames at S surface points, in the world frame."""

    origin: FloatArray
    """Surface points the frames sit at [m], shape ``(S, 3)``."""
    normal: FloatArray
    """Averaged outward surface normal (unit), shape ``(S, 3)``."""
    binormal: FloatArray
    """``axis × normal`` (unit), shape ``(S, 3)``."""
    axis: FloatArray
    """Curvature axis (unit), shape ``(S, 3)``."""
    n_neighbours: NDArray[np.int64]
    """Number of normals that went into each frame, shape ``(S,)``."""

    @property
    def rotation(self) -> FloatArray:
        """Frames as rotations with columns ``[normal, binormal, axis]``, shape ``(S, 3, 3)``."""
        return np.stack([self.normal, self.binormal, self.axis], axis=-1)


def estimate_local_frames(
    points: FloatArray,
    normals: FloatArray,
    centres: NDArray[np.int64],
    radius_m: float,
    tree: cKDTree | None = None,
) -> LocalFrames:
    """Local frames at the cloud points ``centres`` (S,) from the normals of ``points`` (P, 3) within ``radius_m``.

    ``tree`` is a cKDTree over ``points`` (built here when not given).
    """
    if not radius_m > 0.0:
        raise InputError(f"radius_m must be > 0 m, got {radius_m}")
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise InputError(f"points and normals must both be (P, 3), got {points.shape} and {normals.shape}")
    centres = np.asarray(centres, dtype=np.int64).reshape(-1)
    if centres.size == 0 or centres.min() < 0 or centres.max() >= len(points):
        raise InputError(f"centres must be at least one index into the {len(points)} cloud points")
    tree = cKDTree(points) if tree is None else tree
    neighbours = tree.query_ball_point(points[centres], r=radius_m)
    counts = np.array([len(nb) for nb in neighbours], dtype=np.int64)
    n = normals[np.concatenate([np.asarray(nb, dtype=np.int64) for nb in neighbours])]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    # Each centre is its own neighbour, so no segment is empty and reduceat sums exactly one segment per centre.
    M = np.add.reduceat((n[:, :, None] * n[:, None, :]).reshape(-1, 9), starts, axis=0).reshape(-1, 3, 3)
    summed = np.add.reduceat(n, starts, axis=0)
    _, vecs = np.linalg.eigh(M)
    axis, normal = vecs[:, :, 0], vecs[:, :, 2]
    normal = np.where((np.einsum("si,si->s", normal, summed) < 0)[:, None], -normal, normal)
    binormal = np.cross(axis, normal)
    return LocalFrames(
        origin=points[centres], normal=normal, binormal=binormal, axis=axis, n_neighbours=counts
    )


def hand_orientations(frames: LocalFrames, num_orientations: int) -> FloatArray:
    """GPG hand frames with columns ``[approach, closing, hand axis]``, shape ``(S, K, 3, 3)``.

    The local frame is turned 180° about the binormal (approach = −normal, into the surface), then rotated
    about the hand axis by θ ∈ linspace(−π/2, π/2, K + 1)[:-1].
    """
    if num_orientations < 1:
        raise InputError(f"num_orientations must be >= 1, got {num_orientations}")
    theta = np.linspace(-np.pi / 2, np.pi / 2, num_orientations + 1)[:-1]
    c, s = np.cos(theta), np.sin(theta)
    Rz = np.zeros((num_orientations, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    turned = frames.rotation * np.array([-1.0, 1.0, -1.0])  # right-multiplied by diag(-1, 1, -1)
    return np.einsum("sij,kjl->skil", turned, Rz)


__all__ = ["LocalFrames", "estimate_local_frames", "hand_orientations"]
