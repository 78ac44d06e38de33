"""Rerun logging of a task scene: object and table meshes, gripper markers, and the Panda's link meshes.

Everything is in the tasks' world frame (z up, Panda base at (-0.56, 0, 0.912)). The arm is drawn from the
visual meshes of robosuite's Panda MJCF, posed by MuJoCo's forward kinematics: each body is an entity with a
(possibly time-varying) transform and its meshes are static children, so a pose costs one transform per
body. Used by ``view`` (a candidate set on a "start" timeline) and by the training recording (rollouts on an
"env_step" timeline, fingers as they moved).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.hand import load_panda_hand
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.robot import ARM_JOINT_NAMES, BASE_POS_WORLD, FINGER_JOINT_NAMES, FINGER_OPEN_M
from grasp_affordance.models.se3 import FloatArray
from grasp_affordance.viz.recording import WORLD

MOVING_RGB = (40, 180, 80)
"""Marker colour of grasps on the moving part."""
FIXED_RGB = (200, 60, 50)
"""Marker colour of grasps on fixed geoms."""
_MID_RGB = (230, 200, 40)
_KIND_RGBA = {"object": (190, 160, 110, 255), "table": (170, 170, 160, 255)}


def log_meshes(rec: rr.RecordingStream, meshes: Sequence[GeomMesh], root: str = f"{WORLD}/scene") -> None:
    """Static world-frame meshes (object geoms and table), one entity per geom under ``root``."""
    for g in meshes:
        rec.log(
            f"{root}/{g.name}",
            rr.Mesh3D(
                vertex_positions=np.asarray(g.mesh.vertices, dtype=np.float32),
                triangle_indices=np.asarray(g.mesh.faces, dtype=np.uint32),
                albedo_factor=_KIND_RGBA.get(g.kind, _KIND_RGBA["object"]),
            ),
            static=True,
        )


def gripper_strips(T_world_grasp: ArrayLike) -> NDArray[np.float64]:
    """Line strips of the open Panda hand at each grip-site pose (N, 4, 4), shape ``(N, 4, 3)``: fingertip,
    palm corner, other palm corner, other fingertip (the palm and both fingers as one U) [m]."""
    T = np.asarray(T_world_grasp, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InputError(f"T_world_grasp must have shape (N, 4, 4), got {T.shape}")
    hand = load_panda_hand()
    half, palm, tip = hand.max_aperture_m / 2, hand.palm_z_m, hand.tip_z_m
    local = np.array([[-half, 0, tip], [-half, 0, palm], [half, 0, palm], [half, 0, tip]])
    return np.einsum("nij,kj->nki", T[:, :3, :3], local) + T[:, None, :3, 3]


def log_grasps(
    rec: rr.RecordingStream,
    T_world_grasp: ArrayLike,
    colors: ArrayLike,
    path: str = f"{WORLD}/grasps",
    static: bool = True,
    labels: Sequence[str] | None = None,
) -> None:
    """Gripper markers (one U-shaped strip per pose (N, 4, 4)) coloured by ``colors`` (N, 3) RGB 0-255."""
    strips = gripper_strips(T_world_grasp)
    rgb = np.asarray(colors, dtype=np.uint8).reshape(len(strips), -1)
    rec.log(path, rr.LineStrips3D(list(strips), colors=rgb, radii=0.0015, labels=labels), static=static)


def moving_colors(on_moving_part: ArrayLike) -> NDArray[np.uint8]:
    """Marker colours (N, 3): green on the moving part, red on fixed geoms."""
    moving = np.asarray(on_moving_part, dtype=bool)
    return np.where(moving[:, None], MOVING_RGB, FIXED_RGB).astype(np.uint8)


def probability_colors(probability: ArrayLike) -> NDArray[np.uint8]:
    """Marker colours (N, 3) from red (0) through yellow to green (1); NaN (unknown) is grey."""
    p = np.asarray(probability, dtype=np.float64).reshape(-1)
    stops = np.array([FIXED_RGB, _MID_RGB, MOVING_RGB], dtype=np.float64)
    t = np.clip(np.nan_to_num(p, nan=0.0), 0.0, 1.0)
    rgb = np.stack([np.interp(t, [0.0, 0.5, 1.0], stops[:, c]) for c in range(3)], axis=1)
    rgb[np.isnan(p)] = 128
    return np.round(rgb).astype(np.uint8)


def log_points(
    rec: rr.RecordingStream,
    points_world: ArrayLike,
    path: str = f"{WORLD}/scene/cloud",
    radius_m: float = 0.002,
) -> None:
    """A static point cloud (P, 3) [m] in the world frame."""
    pts = np.asarray(points_world, dtype=np.float32).reshape(-1, 3)
    rec.log(path, rr.Points3D(pts, radii=radius_m, colors=_KIND_RGBA["object"][:3]), static=True)


class ArmLogger:
    """The Panda's visual link meshes as rerun entities, posed per arm configuration and finger opening."""

    def __init__(self, rec: rr.RecordingStream, root: str = f"{WORLD}/robot") -> None:
        from grasp_affordance.models.robot import panda_mjcf

        self.rec, self.root = rec, root
        self.model = mujoco.MjModel.from_xml_string(panda_mjcf(BASE_POS_WORLD))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm = [m.jnt_qposadr[m.joint(n).id] for n in ARM_JOINT_NAMES]
        self._fingers = [m.jnt_qposadr[m.joint(n).id] for n in FINGER_JOINT_NAMES]
        visual = [
            g
            for g in range(m.ngeom)
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
            and m.geom_contype[g] == 0
            and m.geom_conaffinity[g] == 0
        ]
        self.bodies = sorted({int(m.geom_bodyid[g]) for g in visual})
        for g in visual:
            mid = int(m.geom_dataid[g])
            v0, f0 = m.mesh_vertadr[mid], m.mesh_faceadr[mid]
            rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
            rec.log(
                f"{self._body_path(int(m.geom_bodyid[g]))}/{m.geom(g).name}",
                rr.Transform3D(translation=m.geom_pos[g], quaternion=np.roll(m.geom_quat[g], -1)),
                rr.Mesh3D(
                    vertex_positions=m.mesh_vert[v0 : v0 + m.mesh_vertnum[mid]],
                    triangle_indices=m.mesh_face[f0 : f0 + m.mesh_facenum[mid]].astype(np.uint32),
                    albedo_factor=np.round(255 * np.asarray(rgba)).astype(np.uint8),
                ),
                static=True,
            )

    def _body_path(self, body: int) -> str:
        return f"{self.root}/{self.model.body(body).name}"

    def body_poses(
        self, qpos: ArrayLike, finger_qpos_m: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """World positions (N, B, 3) and rotations (N, B, 3, 3) of the drawn bodies at arm configurations (N, 7)
        [rad] and finger joint positions (N, 2) [m] (left opens towards +, right towards −; open when None)."""
        Q = np.asarray(qpos, dtype=np.float64).reshape(-1, len(self._arm))
        if finger_qpos_m is None:
            F = np.tile((FINGER_OPEN_M, -FINGER_OPEN_M), (len(Q), 1))
        else:
            F = np.asarray(finger_qpos_m, dtype=np.float64).reshape(-1, len(self._fingers))
            if len(F) != len(Q):
                raise InputError(f"got {len(Q)} arm configurations but {len(F)} finger positions")
        if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(F))):
            raise InputError("arm configurations [rad] and finger positions [m] must be finite")
        pos = np.empty((len(Q), len(self.bodies), 3))
        rot = np.empty((len(Q), len(self.bodies), 3, 3))
        for i, (q, f) in enumerate(zip(Q, F, strict=True)):
            self.data.qpos[self._arm] = q
            self.data.qpos[self._fingers] = f
            mujoco.mj_kinematics(self.model, self.data)
            pos[i] = self.data.xpos[self.bodies]
            rot[i] = self.data.xmat[self.bodies].reshape(-1, 3, 3)
        return pos, rot

    def log_timeline(
        self,
        qpos: ArrayLike,
        timeline: str = "start",
        first_step: int = 0,
        finger_qpos_m: ArrayLike | None = None,
    ) -> None:
        """Pose the arm at configurations (N, 7) [rad] with fingers at (N, 2) [m] (open when None) at steps
        ``first_step`` .. ``first_step + N − 1`` of the sequence ``timeline``."""
        pos, rot = self.body_poses(qpos, finger_qpos_m)
        steps = rr.TimeColumn(timeline, sequence=first_step + np.arange(len(pos)))
        for b, body in enumerate(self.bodies):
            self.rec.send_columns(
                self._body_path(body),
                [steps],
                rr.Transform3D.columns(translation=pos[:, b], mat3x3=rot[:, b]),
            )


__all__ = [
    "FIXED_RGB",
    "MOVING_RGB",
    "ArmLogger",
    "gripper_strips",
    "log_grasps",
    "log_meshes",
    "log_points",
    "moving_colors",
    "probability_colors",
]
