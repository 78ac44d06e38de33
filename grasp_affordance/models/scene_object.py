"""``SceneObject``: an object welded to the world at a fixed pose, with at most one joint, and its collision geometry.

Subclasses only say how to build the robosuite model (``_new_mujoco_object``); the collision geometry is read
back generically from the compiled MuJoCo model, so it is exactly what the simulator collides with.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from robosuite.models.objects import MujocoObject
from robosuite.utils.mjcf_utils import array_to_string

from grasp_affordance.errors import InputError
from grasp_affordance.models.arena import TaskArena, compose_task
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.se3 import FloatArray, make_pose
from grasp_affordance.models.table import TABLE_GEOM_NAME, Table

OBJECT_QUAT_WXYZ = (0.7071067811865476, 0.0, 0.0, -0.7071067811865476)
"""Root orientation of the three tasks' objects: -90 deg about world z (object +y along world +x)."""

JOINT_KINDS = ("hinge", "slide")
"""Joint types an object may have: a hinge (position in [rad]) or a slide (position in [m])."""

_CIRCLE_SECTIONS = 64
"""Facets around round primitives: keeps the tessellation error of a 3 cm cylinder below 0.1 mm."""


@dataclass(frozen=True)
class SceneObject(abc.ABC):
    """A task object: fixed pose in the world, optional table, optional single joint with a handle site."""

    name: str
    """Object name; robosuite prefixes every MuJoCo name of the object with ``f"{name}_"``."""
    position: tuple[float, float, float]
    """World position [m] of the object's root body."""
    quat_wxyz: tuple[float, float, float, float]
    """World orientation of the object's root body (unit quaternion, w first)."""
    table: Table | None
    """The slab under the object, or None for an object without a table."""
    joint_name: str | None
    """Full MuJoCo name of the object's joint in the compiled scene (e.g. ``"Lever_hinge"``), None if rigid."""
    joint_kind: str | None
    """``"hinge"`` or ``"slide"`` (see ``JOINT_KINDS``), None if rigid."""
    moving_body_name: str | None
    """Full MuJoCo name of the body that carries the joint (the part that moves), None if rigid."""
    handle_site_name: str | None
    """Full MuJoCo name of the site marking the handle, None if the object has none."""
    joint_range: tuple[float, float] | None
    """Limits (lo, hi) of the joint, [rad] for a hinge and [m] for a slide; None if rigid."""

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise InputError(f"object name must be a non-empty alphanumeric identifier, got {self.name!r}")
        pos = np.asarray(self.position, dtype=np.float64)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise InputError(f"object position must be 3 finite numbers [m], got {self.position!r}")
        quat = np.asarray(self.quat_wxyz, dtype=np.float64)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-9:
            raise InputError(
                f"object quat_wxyz must be 4 finite numbers, not all zero, got {self.quat_wxyz!r}"
            )
        quat = quat / np.linalg.norm(quat)
        object.__setattr__(self, "position", tuple(float(v) for v in pos))
        object.__setattr__(self, "quat_wxyz", tuple(float(v) for v in quat))
        jointed = (self.joint_name, self.joint_kind, self.moving_body_name, self.joint_range)
        if any(v is None for v in jointed) and any(v is not None for v in jointed):
            raise InputError(
                "joint_name, joint_kind, moving_body_name and joint_range must be all set or all None"
            )
        if self.joint_kind is not None and self.joint_kind not in JOINT_KINDS:
            raise InputError(f"joint_kind must be one of {JOINT_KINDS}, got {self.joint_kind!r}")
        if self.joint_range is not None:
            lo, hi = (float(v) for v in self.joint_range)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise InputError(
                    f"joint_range must be finite (lo, hi) with lo < hi, got {self.joint_range!r}"
                )
            object.__setattr__(self, "joint_range", (lo, hi))

    @property
    def root_body_name(self) -> str:
        """MuJoCo name of the object's root body (robosuite renames the file's ``object`` body to ``main``)."""
        return f"{self.name}_main"

    @property
    def T_world_root(self) -> FloatArray:
        """Pose (4, 4) of the root body in the world frame."""
        return make_pose(self.position, np.asarray(self.quat_wxyz))

    @abc.abstractmethod
    def _new_mujoco_object(self, free: bool) -> MujocoObject:
        """A fresh robosuite object, not yet placed, with a free joint on its root body when ``free``."""

    def mujoco_object(self, free: bool = False) -> MujocoObject:
        """A fresh robosuite object at (``position``, ``quat_wxyz``): welded to the world, or with ``free`` loose
        (a free joint on its root body, starting there), as the lift task moves a rigid object."""
        if free and self.joint_name is not None:
            raise InputError(
                f"object {self.name!r} has joint {self.joint_name!r}; only a rigid object (no joint) can be loose"
            )
        mj_obj = self._new_mujoco_object(free)
        root = mj_obj.get_obj()
        root.set("pos", array_to_string(self.position))
        root.set("quat", array_to_string(self.quat_wxyz))
        return mj_obj

    def compile(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The object (and its table) alone in the task arena, compiled, at joint position 0."""
        task = compose_task(TaskArena(self.table), None, self)
        model = mujoco.MjModel.from_xml_string(task.get_xml())
        data = mujoco.MjData(model)
        if self.joint_name is not None:
            data.qpos[model.jnt_qposadr[model.joint(self.joint_name).id]] = 0.0
        mujoco.mj_kinematics(model, data)
        return model, data

    def collision_meshes(self) -> list[GeomMesh]:
        """Every colliding geom of the object and of its table, as exact world-frame meshes at joint position 0.

        A geom is ``moving`` when its body is the joint's body or one of its descendants.
        """
        model, data = self.compile()
        return object_geom_meshes(model, data, self)


def object_geom_meshes(model: mujoco.MjModel, data: mujoco.MjData, obj: SceneObject) -> list[GeomMesh]:
    """World-frame meshes of ``obj``'s colliding geoms (and its table's) at ``data``'s current kinematics."""
    root_id = model.body(obj.root_body_name).id
    joint_body = model.jnt_bodyid[model.joint(obj.joint_name).id] if obj.joint_name is not None else -1
    out = []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if model.body_rootid[body] != root_id or (
            model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
        ):
            continue
        out.append(
            GeomMesh(
                name=model.geom(g).name,
                body=model.body(body).name,
                moving=_descends_from(model, body, joint_body),
                mesh=geom_trimesh(model, data, g),
            )
        )
    if obj.table is not None:
        g = model.geom(TABLE_GEOM_NAME).id
        body_name = model.body(model.geom_bodyid[g]).name
        out.append(GeomMesh(TABLE_GEOM_NAME, body_name, False, geom_trimesh(model, data, g), kind="table"))
    return out


def _descends_from(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    if ancestor < 0:
        return False
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False


def geom_trimesh(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int) -> trimesh.Trimesh:
    """The surface of geom ``geom_id`` as a triangle mesh in the world frame, at ``data``'s kinematics."""
    kind = int(model.geom_type[geom_id])
    size = np.asarray(model.geom_size[geom_id], dtype=np.float64)
    gt = mujoco.mjtGeom
    if kind == gt.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2.0 * size)
    elif kind == gt.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=_CIRCLE_SECTIONS)
    elif kind == gt.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[_CIRCLE_SECTIONS] * 2)
    elif kind == gt.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    elif kind == gt.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        mesh.apply_scale(size)
    elif kind == gt.mjGEOM_MESH:
        mid = int(model.geom_dataid[geom_id])
        v0, nv = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        f0, nf = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        verts = np.array(model.mesh_vert[v0 : v0 + nv], dtype=np.float64)
        mesh = trimesh.Trimesh(verts, np.array(model.mesh_face[f0 : f0 + nf]), process=False)
    else:
        name = model.geom(geom_id).name
        raise InputError(
            f"geom {name!r} has type {mujoco.mjtGeom(kind).name}; collision export supports "
            "box, cylinder, capsule, sphere, ellipsoid and mesh"
        )
    mesh.apply_transform(make_pose(data.geom_xpos[geom_id], data.geom_xmat[geom_id].reshape(3, 3)))
    return mesh


__all__ = ["JOINT_KINDS", "OBJECT_QUAT_WXYZ", "SceneObject", "geom_trimesh", "object_geom_meshes"]
