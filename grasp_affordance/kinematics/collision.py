"""Collision checks of the Panda (fingers locked open) against itself, its mount and scene obstacles.

Every mesh is replaced by its convex hull because that is how MuJoCo collides mesh geoms, so a verdict here
matches the contacts MuJoCo would report for the same configuration. Self-collision pairs follow MuJoCo's
own filter on the unreduced joint tree (whose joints are MuJoCo's weld bodies): geoms on the same joint or
on a parent/child pair of joints are never tested. Geoms fixed to the base (link0, the mount) are not
tested against obstacles: such a pair cannot depend on ``q``.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin
import trimesh
from numpy.typing import ArrayLike

from grasp_affordance.errors import InputError
from grasp_affordance.kinematics.model import PandaKinematics, as_config
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.se3 import FloatArray

UNIVERSE_JOINT = 0
"""Pinocchio's index of the fixed world joint (here: the robot base)."""


def _hull(points: FloatArray) -> coal.CollisionGeometry:
    """Coal convex geometry of the convex hull of ``points`` (n, 3) [m].

    The hull is computed by trimesh rather than coal's ``buildConvexRepresentation``: on meshes with
    duplicated vertices (the Panda's link1 STL) coal keeps every vertex, and its support-point search then
    misses contacts MuJoCo finds.
    """
    hull = trimesh.convex.convex_hull(points)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(hull.faces), len(hull.vertices))
    bvh.addVertices(np.ascontiguousarray(hull.vertices, dtype=np.float64))
    bvh.addTriangles(np.ascontiguousarray(hull.faces, dtype=np.int64))
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    convex: coal.CollisionGeometry = bvh.convex
    return convex


class CollisionChecker:
    """Self, mount and obstacle collisions of the arm at a configuration ``q`` [rad] (7,).

    ``obstacles`` are world-frame meshes (object geoms, the table slab); each is checked as its convex hull,
    so a non-convex object must come split into convex parts, as MuJoCo needs it anyway. ``margin_m`` [m]
    makes pairs closer than that count as colliding (0: touching or penetrating only). With
    ``self_collision=False`` only robot-vs-obstacle pairs are tested.
    """

    def __init__(
        self,
        kin: PandaKinematics,
        obstacles: Sequence[GeomMesh] = (),
        margin_m: float = 0.0,
        self_collision: bool = True,
    ) -> None:
        if not margin_m >= 0.0:
            raise InputError(f"margin_m must be >= 0 m, got {margin_m}")
        self.kin = kin
        self.margin_m = float(margin_m)
        self.geom_model = pin.GeometryModel()
        robot_names = [obj.name for obj in kin.collision_model.geometryObjects]
        names = [o.name for o in obstacles]
        if len(set(names)) != len(names) or set(names) & set(robot_names):
            raise InputError(f"obstacle names must be unique and differ from the robot's geoms, got {names}")
        for obj in kin.collision_model.geometryObjects:
            # As MuJoCo collides them: a mesh by its hull, a primitive (box, cylinder) as it is.
            g = obj.geometry
            geometry = _hull(np.asarray(g.vertices())) if isinstance(g, coal.BVHModelBase) else g
            self.geom_model.addGeometryObject(
                pin.GeometryObject(obj.name, obj.parentJoint, obj.parentFrame, obj.placement, geometry)
            )
        R, t = kin.T_base_world[:3, :3], kin.T_base_world[:3, 3]
        for o in obstacles:
            # The hull of a world-frame obstacle, in the base frame.
            hull = _hull(np.asarray(o.mesh.vertices, dtype=np.float64) @ R.T + t)
            self.geom_model.addGeometryObject(
                pin.GeometryObject(o.name, UNIVERSE_JOINT, 0, pin.SE3.Identity(), hull)
            )
        self._add_pairs(len(robot_names), len(obstacles), self_collision)
        self.data = kin.model.createData()
        self.geom_data = self.geom_model.createData()
        for request in self.geom_data.collisionRequests:
            request.security_margin = self.margin_m
        self.pair_names: list[tuple[str, str]] = [
            (self.geom_model.geometryObjects[p.first].name, self.geom_model.geometryObjects[p.second].name)
            for p in self.geom_model.collisionPairs
        ]

    def _add_pairs(self, n_robot: int, n_obstacles: int, self_collision: bool) -> None:
        parents = list(self.kin.full_model.parents)
        full_joint = {obj.name: obj.parentJoint for obj in self.kin.full_collision_model.geometryObjects}
        objs = self.geom_model.geometryObjects
        for i in range(n_robot if self_collision else 0):
            for j in range(i + 1, n_robot):
                a, b = full_joint[objs[i].name], full_joint[objs[j].name]
                # MuJoCo's filter: no pair on one weld body, nor on a parent/child pair of bodies.
                if a != b and parents[a] != b and parents[b] != a:
                    self.geom_model.addCollisionPair(pin.CollisionPair(i, j))
        for i in range(n_robot):
            if objs[i].parentJoint == UNIVERSE_JOINT:
                continue
            for j in range(n_robot, n_robot + n_obstacles):
                self.geom_model.addCollisionPair(pin.CollisionPair(i, j))

    @property
    def n_pairs(self) -> int:
        """Number of geom pairs tested per configuration (self + obstacle)."""
        return len(self.pair_names)

    def _update(self, q: ArrayLike) -> None:
        pin.updateGeometryPlacements(self.kin.model, self.data, self.geom_model, self.geom_data, as_config(q))

    def in_collision(self, q: ArrayLike) -> bool:
        """True when any tested pair touches (or comes within ``margin_m``) at ``q`` [rad] (7,)."""
        self._update(q)
        return bool(pin.computeCollisions(self.geom_model, self.geom_data, True))

    def colliding_pairs(self, q: ArrayLike) -> list[tuple[str, str]]:
        """Names (geom_a, geom_b) of every tested pair that touches at ``q`` [rad] (7,)."""
        self._update(q)
        return [
            self.pair_names[k]
            for k in range(self.n_pairs)
            if pin.computeCollision(self.geom_model, self.geom_data, k)
        ]

    def distances_m(self, q: ArrayLike) -> dict[tuple[str, str], float]:
        """Signed distance [m] of every tested pair at ``q`` [rad] (7,); negative when the hulls overlap."""
        self._update(q)
        pin.computeDistances(self.geom_model, self.geom_data)
        return {
            self.pair_names[k]: float(self.geom_data.distanceResults[k].min_distance)
            for k in range(self.n_pairs)
        }


__all__ = ["CollisionChecker"]
