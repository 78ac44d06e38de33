"""Rerun logging of a candidate set's object: its meshes (or point cloud) and table, and its joint moving.

Each geom is one entity under ``world/scene`` holding its world-frame mesh at joint position 0. The geoms that
move with the joint also get, on a timeline, the rigid motion the joint makes: a rotation about the hinge's
world axis through its anchor [rad], or a shift along the slide's world axis [m]. So the door swings, the
lever turns and the slider slides when the recording is scrubbed.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.cloud_object import PointCloudObject
from grasp_affordance.models import GeomMesh, SceneObject, object_geom_meshes, rotation_about
from grasp_affordance.models.se3 import FloatArray
from grasp_affordance.viz.recording import WORLD
from grasp_affordance.viz.scene_log import log_meshes, log_points

SCENE = f"{WORLD}/scene"
"""Entity under which the object's geoms and the table are logged."""


class ObjectLogger:
    """An object and its table as static rerun entities, and its joint's motion on a timeline."""

    def __init__(self, rec: rr.RecordingStream, obj: SceneObject | PointCloudObject) -> None:
        self.rec = rec
        self.moving_paths: list[str] = []
        self.joint_kind: str | None = None
        if isinstance(obj, PointCloudObject):
            log_points(rec, obj.points_world, f"{SCENE}/cloud")
            if obj.table is not None:
                table = GeomMesh("table_collision", "table", False, obj.table.mesh(), kind="table")
                log_meshes(rec, [table], SCENE)
            return
        model, data = obj.compile()
        meshes = object_geom_meshes(model, data, obj)
        log_meshes(rec, meshes, SCENE)
        if obj.joint_name is not None:
            j = model.joint(obj.joint_name).id
            self.joint_kind = obj.joint_kind
            self.anchor_world = np.array(data.xanchor[j], dtype=np.float64)
            self.axis_world = np.array(data.xaxis[j], dtype=np.float64)
            self.moving_paths = [f"{SCENE}/{m.name}" for m in meshes if m.moving]

    def motion(self, joint_pos: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Translations (N, 3) [m] and rotations (N, 3, 3) taking the moving geoms from joint position 0 to
        each of ``joint_pos`` (N,) ([rad] hinge, [m] slide), in the world frame."""
        q = np.asarray(joint_pos, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(q)):
            raise InputError("object joint positions must be finite")
        if self.joint_kind is None:
            raise InputError("the object has no joint to move")
        if self.joint_kind == "slide":
            return q[:, None] * self.axis_world, np.tile(np.eye(3), (len(q), 1, 1))
        rot = np.stack([rotation_about(self.axis_world, float(a)) for a in q])
        # About the anchor: x -> R (x - p) + p.
        return self.anchor_world - rot @ self.anchor_world, rot

    def log_joint_timeline(self, joint_pos: ArrayLike, timeline: str, first_step: int = 0) -> None:
        """The moving geoms at joint positions (N,) on steps ``first_step`` .. of the sequence ``timeline``
        (nothing for a rigid object)."""
        if not self.moving_paths:
            return
        translation, rotation = self.motion(joint_pos)
        steps = rr.TimeColumn(timeline, sequence=first_step + np.arange(len(translation)))
        for path in self.moving_paths:
            self.rec.send_columns(
                path, [steps], rr.Transform3D.columns(translation=translation, mat3x3=rotation)
            )


__all__ = ["SCENE", "ObjectLogger"]
