"""A bare point cloud as a grasp target, and the check that keeps the arm's links out of it.

With no object model there is nothing for coal or MuJoCo to collide the arm with, so the arm is tested
against the points themselves: a configuration is rejected when any cloud point lies inside one of the arm's
convex collision parts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, cKDTree

from grasp_affordance.errors import InputError
from grasp_affordance.kinematics import PandaKinematics
from grasp_affordance.models import Table, make_pose, recorded_pose, recorded_source, recorded_table
from grasp_affordance.models.se3 import FloatArray


@dataclass(frozen=True)
class PointCloudObject:
    """A bare point cloud of an object placed in the world; its grasps record no geom or body."""

    name: str
    """Name for the output (e.g. the file stem)."""
    points_world: FloatArray
    """Cloud points in the world frame [m], shape ``(P, 3)``."""
    normals_world: FloatArray
    """Outward unit normals in the world frame, shape ``(P, 3)``."""
    position: tuple[float, float, float]
    """World position [m] the cloud's own frame was placed at (provenance)."""
    quat_wxyz: tuple[float, float, float, float]
    """World orientation the cloud's own frame was placed at (provenance)."""
    table: Table | None
    """The slab under the object, or None."""
    source: Path | None = None
    """The file the cloud was read from."""

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, Any]) -> PointCloudObject:
        """The cloud a point-cloud candidate set was made from: its recorded file (checked against the recorded
        sha256) read again and placed at the recorded pose, over the recorded table."""
        from grasp_affordance.grasps.pointcloud import load_point_cloud

        source = recorded_source(metadata)
        position, quat = recorded_pose(metadata)
        cloud = load_point_cloud(source)
        T = make_pose(position, quat)
        return cls(
            name=str(metadata["object"].get("name", source.stem)),
            points_world=cloud.points @ T[:3, :3].T + T[:3, 3],
            normals_world=cloud.normals @ T[:3, :3].T,
            position=position,
            quat_wxyz=quat,
            table=recorded_table(metadata),
            source=source,
        )

    def __post_init__(self) -> None:
        pts, nrm = np.asarray(self.points_world), np.asarray(self.normals_world)
        if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape or len(pts) == 0:
            raise InputError(
                f"a point cloud needs points and normals of one shape (P, 3), got {pts.shape}, {nrm.shape}"
            )


class ArmPointCheck:
    """Cloud points inside the arm's convex collision parts (moving links only), for point-cloud objects."""

    def __init__(self, kin: PandaKinematics, points_world: FloatArray) -> None:
        self.kin, self.data = kin, kin.model.createData()
        self.geom_data = kin.collision_model.createData()
        pts = points_world @ kin.T_base_world[:3, :3].T + kin.T_base_world[:3, 3]
        self.points, self.tree = pts, cKDTree(pts)
        self.parts: list[tuple[int, FloatArray, FloatArray, float]] = []
        for i, obj in enumerate(kin.collision_model.geometryObjects):
            if obj.parentJoint == 0:
                continue  # base and mount cannot move into the cloud
            g = obj.geometry
            if hasattr(g, "halfSide"):
                v = np.array(np.meshgrid(*[[-1, 1]] * 3, indexing="ij")).reshape(3, -1).T * g.halfSide
            else:
                v = np.asarray(g.vertices(), dtype=np.float64)
            centre = v.mean(axis=0)
            self.parts.append(
                (i, ConvexHull(v).equations, centre, float(np.linalg.norm(v - centre, axis=1).max()))
            )

    def hits(self, q: FloatArray) -> bool:
        """Whether any cloud point lies inside an arm part at joint configuration ``q`` [rad]."""
        model, cm = self.kin.model, self.kin.collision_model
        pin.updateGeometryPlacements(model, self.data, cm, self.geom_data, q)
        for i, planes, centre, radius in self.parts:
            M = self.geom_data.oMg[i]
            near = self.tree.query_ball_point(M.act(centre), r=radius)
            if near:
                local = (self.points[near] - M.translation) @ M.rotation
                if np.any(np.all(local @ planes[:, :3].T + planes[:, 3] < 0, axis=1)):
                    return True
        return False


__all__ = ["ArmPointCheck", "PointCloudObject"]
