"""The robosuite Panda hand with open fingers, as convex collision parts in the grip-site frame.

The parts are taken from robosuite's own ``PandaGripper`` model compiled standalone in MuJoCo, so they are
the geometry the simulator collides: the hand body, both finger meshes (MuJoCo collides a mesh by its convex
hull, so each part is the hull of its geom's vertices) and the two pad boxes. Grip-site frame: z = approach
(palm → fingertips), x = closing axis (fingers slide along ±x), y = finger-width axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import fcl
import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, cKDTree

from grasp_affordance.errors import InputError
from grasp_affordance.models.robot import FINGER_OPEN_M
from grasp_affordance.models.se3 import FloatArray, invert, make_pose

JAW_FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])
"""Right-multiply a grip-site pose by this to turn it 180° about its approach axis (the other jaw order)."""

_PLANE_TOL_M = 1e-9


def _bvh(vertices: FloatArray, faces: NDArray[np.int64]) -> fcl.BVHModel:
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, np.int32))
    model.endModel()
    return model


@dataclass(frozen=True)
class HandPart:
    """One convex collision part of the hand, fixed in the grip-site frame."""

    name: str
    """MuJoCo geom name in robosuite's standalone gripper model (e.g. ``"gripper0_finger1_collision"``)."""
    vertices: FloatArray
    """Hull vertices in the grip-site frame [m], shape ``(V, 3)``."""
    faces: NDArray[np.int64]
    """Hull triangles (outward winding), shape ``(F, 3)``."""
    planes: FloatArray
    """Outward face planes ``(n, d)`` with ``n·p + d <= 0`` inside, shape ``(H, 4)``."""
    fcl_model: fcl.BVHModel = field(compare=False, repr=False)
    """python-fcl BVH of the hull, built once and shared by every collision object of this part."""

    @property
    def bounds(self) -> FloatArray:
        """Axis-aligned box ``[[min], [max]]`` of the part in the grip-site frame [m], shape ``(2, 3)``."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def contains(self, points_site: FloatArray) -> NDArray[np.bool_]:
        """Which points (N, 3) in the grip-site frame [m] lie strictly inside the part, shape ``(N,)``."""
        lo, hi = self.bounds
        inside = np.all((points_site > lo) & (points_site < hi), axis=1)
        if np.any(inside):
            cand = points_site[inside]
            inside[inside] = np.all(cand @ self.planes[:, :3].T + self.planes[:, 3] < -_PLANE_TOL_M, axis=1)
        return inside


def _convex_part(name: str, vertices_site: FloatArray) -> HandPart:
    hull = trimesh.convex.convex_hull(vertices_site)
    eq = ConvexHull(vertices_site).equations
    # Coplanar hull triangles repeat the same plane; one copy is enough for the half-space test.
    planes = np.unique(np.round(eq, 12), axis=0)
    verts = np.asarray(hull.vertices, dtype=np.float64)
    faces = np.asarray(hull.faces, dtype=np.int64)
    return HandPart(name=name, vertices=verts, faces=faces, planes=planes, fcl_model=_bvh(verts, faces))


@dataclass(frozen=True)
class PandaHand:
    """Collision geometry of the open robosuite Panda hand in the grip-site frame."""

    parts: tuple[HandPart, ...]
    """Hand body, finger meshes and pad boxes, in the model's geom order."""
    finger_q_m: float
    """Finger joint opening [m] the parts were extracted at."""

    def part(self, name_contains: str) -> tuple[HandPart, ...]:
        """The parts whose geom name contains ``name_contains``."""
        return tuple(p for p in self.parts if name_contains in p.name)

    @property
    def palm_z_m(self) -> float:
        """Palm face height along the approach axis [m] (the hand body's front face; about -0.031)."""
        return float(max(p.vertices[:, 2].max() for p in self.part("hand_collision")))

    @property
    def tip_z_m(self) -> float:
        """Fingertip height along the approach axis [m] (about +0.0092)."""
        return float(max(p.vertices[:, 2].max() for p in self.part("finger")))

    @property
    def max_aperture_m(self) -> float:
        """Gap between the inner faces of the finger meshes [m] when fully open (about 0.0798)."""
        fingers = [p for p in self.part("finger") if "pad" not in p.name]
        right = min(p.vertices[:, 0].min() for p in fingers if p.vertices[:, 0].mean() > 0)
        left = max(p.vertices[:, 0].max() for p in fingers if p.vertices[:, 0].mean() < 0)
        return float(right - left)

    @property
    def finger_half_width_m(self) -> float:
        """Half extent of the finger meshes along the finger-width axis y [m] (about 0.0105)."""
        return float(max(np.abs(p.vertices[:, 1]).max() for p in self.part("finger")))

    @property
    def bounding_radius_m(self) -> float:
        """Radius [m] of the ball about the grip site that holds every part."""
        return float(max(np.linalg.norm(p.vertices, axis=1).max() for p in self.parts))

    def contains(self, points_site: FloatArray) -> NDArray[np.bool_]:
        """Which points (N, 3) in the grip-site frame [m] lie inside any part, shape ``(N,)``."""
        inside = np.zeros(len(points_site), dtype=bool)
        for p in self.parts:
            inside |= p.contains(points_site)
        return inside

    def touches_points(
        self, T_world_site: FloatArray, points: FloatArray, tree: cKDTree
    ) -> NDArray[np.bool_]:
        """Which grip-site poses (Q, 4, 4) put a world point of ``points`` (N, 3) inside a part, shape ``(Q,)``.

        ``tree`` is a cKDTree over ``points``; only points within ``bounding_radius_m`` of the site are tested.
        """
        hit = np.zeros(len(T_world_site), dtype=bool)
        for q, nb in enumerate(tree.query_ball_point(T_world_site[:, :3, 3], r=self.bounding_radius_m)):
            if nb:
                local = (points[np.asarray(nb)] - T_world_site[q, :3, 3]) @ T_world_site[q, :3, :3]
                hit[q] = bool(self.contains(local).any())
        return hit


@lru_cache(maxsize=4)
def load_panda_hand(finger_q_m: float = FINGER_OPEN_M) -> PandaHand:
    """The Panda hand's collision parts at finger opening ``finger_q_m`` [m] (cached: built once per value)."""
    if not 0.0 <= finger_q_m <= FINGER_OPEN_M:
        raise InputError(f"finger_q_m must be within [0, {FINGER_OPEN_M}] m, got {finger_q_m}")
    import mujoco

    from grasp_affordance.quiet import quiet_robosuite

    quiet_robosuite()
    from robosuite.models.grippers import PandaGripper

    model = mujoco.MjModel.from_xml_string(PandaGripper(idn=0).get_xml())
    data = mujoco.MjData(model)
    for j in range(model.njnt):
        hi = model.jnt_range[j, 1]
        # finger_joint1 opens toward +q, finger_joint2 toward -q: open each to the end of its range.
        data.qpos[model.jnt_qposadr[j]] = finger_q_m if hi > 0 else -finger_q_m
    mujoco.mj_forward(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "gripper0_grip_site")
    T_site_world = invert(make_pose(data.site_xpos[site], data.site_xmat[site].reshape(3, 3)))
    parts = []
    for g in range(model.ngeom):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual-only geom
        T_site_geom = T_site_world @ make_pose(data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3))
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mesh_id = model.geom_dataid[g]
            start = model.mesh_vertadr[mesh_id]
            local = np.asarray(model.mesh_vert[start : start + model.mesh_vertnum[mesh_id]], dtype=np.float64)
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
            local = signs * model.geom_size[g]
        else:
            raise InputError(
                f"unexpected collision geom type {model.geom_type[g]} in the Panda gripper model"
            )
        vertices_site = local @ T_site_geom[:3, :3].T + T_site_geom[:3, 3]
        parts.append(_convex_part(model.geom(g).name, vertices_site))
    return PandaHand(parts=tuple(parts), finger_q_m=finger_q_m)


def gpg_to_site(palm_world: FloatArray, frame_world: FloatArray, hand: PandaHand) -> FloatArray:
    """Grip-site poses (H, 4, 4) of GPG hands given by palm-face centre (H, 3) and frame (H, 3, 3) in the world.

    GPG frame columns are [approach a, closing b, hand axis c]; the site rotation is [b | c | a], and the
    site sits ``-palm_z_m`` (0.031 m) in front of the palm face along a.
    """
    T = np.tile(np.eye(4), (len(palm_world), 1, 1))
    T[:, :3, :3] = frame_world[:, :, [1, 2, 0]]
    T[:, :3, 3] = palm_world - hand.palm_z_m * frame_world[:, :, 0]
    return T


class HandCollisionChecker:
    """Exact hand-vs-obstacle test for many grip-site poses; every BVH is built once, only poses move.

    A pose collides when a hand part's surface intersects an obstacle's surface (python-fcl on the BVHs), when
    a whole obstacle component sits inside a part, or when a whole part sits inside a watertight obstacle.
    """

    def __init__(self, hand: PandaHand, obstacles: Sequence[trimesh.Trimesh]) -> None:
        if not obstacles:
            raise InputError("a collision checker needs at least one obstacle mesh")
        for i, mesh in enumerate(obstacles):
            if len(mesh.faces) == 0:
                raise InputError(f"obstacle {i} has no triangles; give a non-empty mesh")
        self.hand = hand
        self._request = fcl.CollisionRequest()
        self._parts = [fcl.CollisionObject(p.fcl_model) for p in hand.parts]
        self._obstacles = [
            fcl.CollisionObject(_bvh(np.asarray(m.vertices), np.asarray(m.faces))) for m in obstacles
        ]
        self._meshes = list(obstacles)
        self._obstacle_bounds = np.stack([np.asarray(m.bounds, dtype=np.float64) for m in obstacles])
        corners = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")).reshape(3, -1).T
        self._part_corners = np.stack([p.bounds[corners, [0, 1, 2]] for p in hand.parts])  # (P, 8, 3)
        # One vertex per connected piece: a piece wholly inside a part touches no part triangle.
        self._anchors = np.concatenate(
            [np.stack([c.vertices[0] for c in m.split(only_watertight=False)]) for m in obstacles]
        )
        self._part_centres = np.stack([p.vertices.mean(axis=0) for p in hand.parts])

    def collides(self, T_world_site: FloatArray) -> NDArray[np.bool_]:
        """Which grip-site poses (Q, 4, 4) in the world put the open hand into an obstacle, shape ``(Q,)``."""
        T = np.asarray(T_world_site, dtype=np.float64).reshape(-1, 4, 4)
        R, t = T[:, :3, :3], T[:, :3, 3]
        corners = np.einsum("qij,pkj->qpki", R, self._part_corners) + t[:, None, None, :]
        lo, hi = corners.min(axis=2), corners.max(axis=2)  # (Q, P, 3)
        ob = self._obstacle_bounds
        overlap = np.all(
            (lo[:, :, None, :] <= ob[None, None, :, 1, :]) & (hi[:, :, None, :] >= ob[None, None, :, 0, :]),
            axis=3,
        )  # (Q, P, O)
        hit = np.zeros(len(T), dtype=bool)
        for q in np.flatnonzero(overlap.any(axis=(1, 2))):
            tf = fcl.Transform(R[q], t[q])
            for p, o in zip(*np.nonzero(overlap[q]), strict=True):
                self._parts[p].setTransform(tf)
                if fcl.collide(self._parts[p], self._obstacles[o], self._request, fcl.CollisionResult()) > 0:
                    hit[q] = True
                    break
        free = np.flatnonzero(~hit)
        if free.size:
            hit[free] = self._enclosed(T[free])
        return hit

    def _enclosed(self, T: FloatArray) -> NDArray[np.bool_]:
        T_site_world = invert(T)
        anchors_site = (
            np.einsum("qij,aj->qai", T_site_world[:, :3, :3], self._anchors) + T_site_world[:, None, :3, 3]
        )
        inside = np.asarray(self.hand.contains(anchors_site.reshape(-1, 3)).reshape(len(T), -1).any(axis=1))
        centres = np.einsum("qij,pj->qpi", T[:, :3, :3], self._part_centres) + T[:, None, :3, 3]
        flat = centres.reshape(-1, 3)
        for mesh, (lo, hi) in zip(self._meshes, self._obstacle_bounds, strict=True):
            near = np.all((flat >= lo) & (flat <= hi), axis=1)
            if mesh.is_watertight and np.any(near):
                within = np.zeros(len(flat), dtype=bool)
                within[near] = mesh.contains(flat[near])
                inside |= within.reshape(len(T), -1).any(axis=1)
        return inside


__all__ = ["JAW_FLIP", "HandCollisionChecker", "HandPart", "PandaHand", "gpg_to_site", "load_panda_hand"]
