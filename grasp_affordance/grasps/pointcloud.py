"""Point-cloud input: ``.ply`` / ``.pcd`` files with normals estimated by open3d, and grasps on bare points.

open3d is the optional ``pointcloud`` extra and is imported only inside ``load_point_cloud``: its wheel also
needs Debian's ``libusb-1.0-0`` at import time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.hand import HandCollisionChecker, load_panda_hand
from grasp_affordance.grasps.sampler import Grasps, GraspSamplerConfig, search_grasps
from grasp_affordance.grasps.surface import SurfaceCloud
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.se3 import FloatArray
from grasp_affordance.paths import existing_file

POINT_CLOUD_SUFFIXES = (".ply", ".pcd")
"""File types ``load_point_cloud`` reads."""

MISSING_OPEN3D = (
    "point-cloud input needs the 'pointcloud' extra: pip install 'grasp-affordance[pointcloud]' "
    "(and apt-get install libusb-1.0-0)"
)


@dataclass(frozen=True)
class PointCloud:
    """Points with outward unit normals, in the frame the file was written in."""

    points: FloatArray
    """Positions [m], shape ``(P, 3)``."""
    normals: FloatArray
    """Unit normals oriented outward, shape ``(P, 3)``."""


def _open3d() -> Any:
    try:
        import open3d
    except (ImportError, OSError):
        # OSError: the wheel is present but a system library (libusb-1.0) it links against is not.
        raise InputError(MISSING_OPEN3D) from None
    return open3d


def orient_outward(points: FloatArray, normals: FloatArray, viewpoint: ArrayLike | None = None) -> FloatArray:
    """Normals (P, 3) flipped to point toward ``viewpoint`` (3,) [m], or away from the centroid when None."""
    if viewpoint is None:
        away = points - points.mean(axis=0)
    else:
        away = np.asarray(viewpoint, dtype=np.float64).reshape(3) - points
    flip = np.einsum("pi,pi->p", normals, away) < 0
    return np.where(flip[:, None], -normals, normals)


def load_point_cloud(
    path: str | Path, normal_radius_m: float = 0.01, viewpoint: ArrayLike | None = None, max_nn: int = 30
) -> PointCloud:
    """Read a ``.ply``/``.pcd`` cloud and estimate its normals by open3d within ``normal_radius_m`` [m].

    Normals point toward ``viewpoint`` (a camera position, (3,) [m]) when given, else away from the
    cloud's centroid. ``max_nn`` caps the neighbours per normal.
    """
    p = Path(path)
    if p.suffix.lower() not in POINT_CLOUD_SUFFIXES:
        raise InputError(f"point-cloud files end in {' or '.join(POINT_CLOUD_SUFFIXES)}, got {str(p)!r}")
    existing_file(p, "point-cloud file")
    if not normal_radius_m > 0.0 or max_nn < 3:
        raise InputError(f"normal_radius_m must be > 0 m and max_nn >= 3, got {normal_radius_m}, {max_nn}")
    o3d = _open3d()
    cloud = o3d.io.read_point_cloud(str(p))
    points = np.asarray(cloud.points, dtype=np.float64)
    if len(points) < 3:
        raise InputError(
            f"{str(p)!r} holds {len(points)} points; a cloud needs at least 3 (or is unreadable)"
        )
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius_m, max_nn=max_nn))
    normals = np.asarray(cloud.normals, dtype=np.float64)
    return PointCloud(points=points, normals=orient_outward(points, normals, viewpoint))


def sample_grasps_from_points(
    points: FloatArray,
    normals: FloatArray,
    cfg: GraspSamplerConfig,
    rng: np.random.Generator,
    table: GeomMesh | None = None,
) -> Grasps:
    """Grasps on a bare point cloud (P, 3) with outward unit normals (P, 3), both in the world frame [m].

    The collision check counts cloud points inside the open hand's convex parts (so hand parts thinner than
    the point spacing can slip through), and runs python-fcl against ``table`` when given. Grasps record geom
    and body as "" and ``on_moving_part`` False.
    """
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape:
        raise InputError(f"points and normals must both be (P, 3), got {pts.shape} and {nrm.shape}")
    if len(pts) == 0 or not np.all(np.isfinite(pts)) or not np.all(np.isfinite(nrm)):
        raise InputError("the point cloud must hold at least one point, with finite points and normals")
    lengths = np.linalg.norm(nrm, axis=1)
    if np.any(lengths < 1e-9):
        raise InputError("every normal must be non-zero (estimate normals before sampling grasps)")
    if table is not None and (len(table.mesh.faces) == 0 or not table.mesh.area > 0.0):
        raise InputError(f"table geom {table.name!r} has an empty mesh; give a real surface")
    cloud = SurfaceCloud(
        pts, nrm / lengths[:, None], np.zeros(len(pts), dtype=np.int64), ("",), ("",), (False,)
    )
    return search_grasps(cloud, cfg, rng, hand_cloud_check(pts, table) if cfg.check_collisions else None)


def hand_cloud_check(points: FloatArray, table: GeomMesh | None) -> Callable[[FloatArray], NDArray[np.bool_]]:
    """The open-hand check against a bare cloud: which grip-site poses (Q, 4, 4) put a world point of
    ``points`` (P, 3) inside a hand part or, when given, the hand into ``table`` (python-fcl), shape ``(Q,)``."""
    hand = load_panda_hand()
    checker = HandCollisionChecker(hand, [table.mesh]) if table is not None else None
    tree = cKDTree(points)

    def collides(T: FloatArray) -> NDArray[np.bool_]:
        hit = hand.touches_points(T, points, tree)
        if checker is not None and np.any(~hit):
            hit[~hit] = checker.collides(T[~hit])
        return hit

    return collides


__all__ = [
    "MISSING_OPEN3D",
    "POINT_CLOUD_SUFFIXES",
    "PointCloud",
    "hand_cloud_check",
    "load_point_cloud",
    "orient_outward",
    "sample_grasps_from_points",
]
