"""Surface point clouds of a scene object: points with exact face normals, sampled uniformly by area.

Each point remembers the geom it lies on, so a grasp can say which geom and body it closes on and whether that
body moves with the object joint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.se3 import FloatArray

GEOM_KINDS = ("object", "table")
"""The ``GeomMesh.kind`` values the grasp pipeline understands."""


@dataclass(frozen=True)
class SurfaceCloud:
    """Points on an object's surface with outward unit normals and the geom each point came from."""

    points: FloatArray
    """Positions in the world frame [m], shape ``(P, 3)``."""
    normals: FloatArray
    """Outward unit normals in the world frame, shape ``(P, 3)``."""
    geom_index: NDArray[np.int64]
    """Row of ``geom_names`` each point lies on, shape ``(P,)``."""
    geom_names: tuple[str, ...]
    """MuJoCo geom names, one per sampled geom."""
    body_names: tuple[str, ...]
    """MuJoCo body carrying each geom of ``geom_names``."""
    geom_moving: tuple[bool, ...]
    """Whether each geom of ``geom_names`` moves with the object joint."""

    def __post_init__(self) -> None:
        n = len(self.points)
        if self.points.shape != (n, 3) or self.normals.shape != (n, 3) or self.geom_index.shape != (n,):
            raise InputError(
                f"a surface cloud needs points (P, 3), normals (P, 3) and geom_index (P,), got "
                f"{self.points.shape}, {self.normals.shape}, {self.geom_index.shape}"
            )
        if not len(self.geom_names) == len(self.body_names) == len(self.geom_moving):
            raise InputError("geom_names, body_names and geom_moving must have one entry per geom")
        if n and (self.geom_index.min() < 0 or self.geom_index.max() >= len(self.geom_names)):
            raise InputError(
                f"geom_index must lie in [0, {len(self.geom_names)}) for {len(self.geom_names)} geoms"
            )

    def __len__(self) -> int:
        return len(self.points)

    def subset(self, rows: NDArray[np.int64]) -> SurfaceCloud:
        """The cloud restricted to ``rows`` (geom tables kept)."""
        return replace(
            self, points=self.points[rows], normals=self.normals[rows], geom_index=self.geom_index[rows]
        )


def object_meshes(meshes: Sequence[GeomMesh]) -> list[GeomMesh]:
    """The ``kind == "object"`` geoms, after checking every geom's kind and that each mesh has area."""
    for g in meshes:
        if g.kind not in GEOM_KINDS:
            raise InputError(f"geom {g.name!r} has kind {g.kind!r}; expected one of {GEOM_KINDS}")
        if len(g.mesh.faces) == 0 or not g.mesh.area > 0.0:
            raise InputError(
                f"geom {g.name!r} has an empty mesh (no triangles with area); give a real surface"
            )
    objects = [g for g in meshes if g.kind == "object"]
    if not objects:
        raise InputError("no geom of kind 'object' given: the sampler needs at least one object mesh")
    return objects


def sample_surface(
    meshes: Sequence[GeomMesh], spacing_m: float, rng: np.random.Generator, max_points: int = 200_000
) -> SurfaceCloud:
    """About one point per ``spacing_m``² of area over the object geoms, uniform by area, with face normals.

    Table geoms are skipped. The count is ``ceil(area / spacing_m²)`` capped at ``max_points``.
    """
    if not spacing_m > 0.0:
        raise InputError(f"spacing_m must be > 0 m, got {spacing_m}")
    if max_points < 1:
        raise InputError(f"max_points must be >= 1, got {max_points}")
    objects = object_meshes(meshes)
    tris = [np.asarray(g.mesh.triangles, dtype=np.float64) for g in objects]
    normals = []
    for g in objects:
        n = np.asarray(g.mesh.face_normals, dtype=np.float64)
        # An inside-out closed mesh has negative volume; flip so normals point out of the material.
        normals.append(-n if g.mesh.is_watertight and g.mesh.volume < 0 else n)
    areas = np.concatenate([np.asarray(g.mesh.area_faces, dtype=np.float64) for g in objects])
    owner = np.concatenate([np.full(len(t), i, dtype=np.int64) for i, t in enumerate(tris)])
    all_tris = np.concatenate(tris)
    all_normals = np.concatenate(normals)
    total = float(areas.sum())
    count = min(max_points, max(1, math.ceil(total / spacing_m**2)))
    face = rng.choice(len(areas), size=count, p=areas / total)
    uv = rng.random((count, 2))
    # Reflect samples of the unit square's upper triangle back into the triangle: uniform by area.
    flip = uv.sum(axis=1) > 1.0
    uv[flip] = 1.0 - uv[flip]
    t = all_tris[face]
    points = t[:, 0] + uv[:, :1] * (t[:, 1] - t[:, 0]) + uv[:, 1:] * (t[:, 2] - t[:, 0])
    return SurfaceCloud(
        points=points,
        normals=all_normals[face],
        geom_index=owner[face],
        geom_names=tuple(g.name for g in objects),
        body_names=tuple(g.body for g in objects),
        geom_moving=tuple(bool(g.moving) for g in objects),
    )


def voxel_downsample(cloud: SurfaceCloud, voxel_m: float) -> SurfaceCloud:
    """Keep the first point of each ``voxel_m`` cube (order preserved), so dense patches do not dominate."""
    if not voxel_m > 0.0:
        raise InputError(f"voxel_m must be > 0 m, got {voxel_m}")
    if len(cloud) == 0:
        return cloud
    keys = np.floor(cloud.points / voxel_m).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return cloud.subset(np.sort(first))


__all__ = ["GEOM_KINDS", "SurfaceCloud", "object_meshes", "sample_surface", "voxel_downsample"]
