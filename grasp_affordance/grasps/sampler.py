"""GPG-style grasp sampling for the robosuite Panda, finished by an exact hand-mesh collision check.

GPG (ten Pas et al.) proposes hands from a surface cloud with a 2-D slab hand model. The Panda palm is far
wider than that slab, so every proposal is then checked against the real open-hand geometry: python-fcl
against the object and table meshes, or a point-in-hull test when only a point cloud is known.
GPG hand frame columns: a = approach, b = closing, c = hand axis; grip site rotation = [b | c | a].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.hand import JAW_FLIP, HandCollisionChecker, gpg_to_site, load_panda_hand
from grasp_affordance.grasps.hand_search import search_hands
from grasp_affordance.grasps.surface import SurfaceCloud, sample_surface, voxel_downsample
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.se3 import FloatArray


@dataclass(frozen=True)
class GraspSamplerConfig:
    """Parameters of the GPG search; the hand numbers default to the robosuite Panda (fingers open)."""

    num_samples: int = 200
    """Surface points the search seeds hands at (drawn without replacement from the cloud)."""
    point_spacing_m: float = 0.003
    """Surface cloud density: about one point per ``point_spacing_m``² of object area [m]."""
    max_cloud_points: int = 200_000
    """Cap on the surface cloud size for large objects."""
    voxel_m: float | None = None
    """If set, keep one cloud point per cube of this edge [m] before the search (GPG used 0.003)."""
    nn_radius_m: float = 0.01
    """Radius of the normals that define each local frame [m]."""
    num_orientations: int = 8
    """Hand rotations about the hand axis, θ ∈ linspace(−π/2, π/2, K + 1)[:-1]."""
    num_finger_placements: int = 10
    """Lateral offsets of the finger pair tried per orientation."""
    hand_depth_m: float = 0.040
    """Palm face to fingertip along the approach [m] (robosuite Panda: 0.040)."""
    finger_width_m: float = 0.02
    """Thickness of each finger along the closing axis in the slab model [m]."""
    hand_outer_diameter_m: float = 0.12
    """Outer span of the two fingers along the closing axis [m]; the gap is this minus two finger widths."""
    hand_height_m: float = 0.0105
    """Half thickness of the slab along the hand axis [m] (points with |z| < this are considered)."""
    init_bite_m: float = 0.01
    """How far past the seed point the fingertips start [m]."""
    deepen_step_m: float = 0.005
    """Step [m] by which a feasible hand is pushed forward, up to ``max_bite_m``."""
    max_bite_m: float | None = None
    """Deepest fingertip position past the seed [m]; None = ``hand_depth_m`` (GPD: the palm may reach the
    seed, so a thin handle ends up against the palm). About 0.022 centres a 2 cm handle between the pads."""
    max_aperture_m: float = 0.08
    """Widest object extent the closing region may hold [m] (Panda open fingers: 0.0798)."""
    min_closing_points: int = 1
    """Fewest cloud points that must lie between the fingers for a grasp."""
    jaw_flips: bool = True
    """Also emit each grasp turned 180° about its approach axis (same hand, other wrist branch)."""
    friction_cone_rad: float = math.radians(20.0)
    """Half angle of the friction cone for the antipodal label [rad]."""
    antipodal_band_m: float = 0.003
    """Points within this of the left or right extreme of the closing region count as contacts [m]."""
    min_viable: int = 6
    """Contact points one side needs (normal inside the cone) to count as antipodal."""
    check_collisions: bool = True
    """Run the exact open-hand collision check (off only for timing the GPG stage alone)."""
    moving_seed_share: float | None = None
    """If set, this fraction of the seeds is drawn from the cloud points on moving geoms (as many as there are),
    the same number on each moving geom, and the rest from the fixed ones; None draws them uniformly over the
    cloud, by area, as the paper did."""

    def __post_init__(self) -> None:
        for name in ("num_samples", "max_cloud_points", "num_orientations", "num_finger_placements"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise InputError(f"{name} must be an integer >= 1, got {getattr(self, name)!r}")
        for name in ("min_closing_points", "min_viable"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 0):
                raise InputError(f"{name} must be an integer >= 0, got {getattr(self, name)!r}")
        lengths = [
            f.name for f in fields(self) if f.name.endswith("_m") and f.name not in ("voxel_m", "max_bite_m")
        ]
        for name in lengths:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite length > 0 m, got {value!r}")
        if self.voxel_m is not None and not self.voxel_m > 0:
            raise InputError(f"voxel_m must be None or > 0 m, got {self.voxel_m!r}")
        if not 2 * self.finger_width_m < self.hand_outer_diameter_m:
            raise InputError("hand_outer_diameter_m must exceed 2 * finger_width_m (the fingers need a gap)")
        if not self.init_bite_m < self.hand_depth_m:
            raise InputError(
                f"init_bite_m must be < hand_depth_m ({self.hand_depth_m}), got {self.init_bite_m}"
            )
        if self.max_bite_m is not None and not self.init_bite_m <= self.max_bite_m <= self.hand_depth_m:
            raise InputError(
                f"max_bite_m must be None or within [init_bite_m, hand_depth_m] = "
                f"[{self.init_bite_m}, {self.hand_depth_m}], got {self.max_bite_m!r}"
            )
        if not 0.0 < self.friction_cone_rad < math.pi / 2:
            raise InputError(f"friction_cone_rad must lie in (0, pi/2), got {self.friction_cone_rad!r}")
        share = self.moving_seed_share
        if share is not None and not (isinstance(share, int | float) and 0.0 <= share <= 1.0):
            raise InputError(f"moving_seed_share must be None or a fraction in [0, 1], got {share!r}")

    @property
    def reach_m(self) -> float:
        """Radius about a seed [m] that holds the slab hand at every lateral placement and depth."""
        return math.sqrt(self.hand_outer_diameter_m**2 + self.hand_depth_m**2 + self.hand_height_m**2)


@dataclass(frozen=True)
class GraspStats:
    """How many proposals each stage of one sampler call saw."""

    n_cloud_points: int
    """Surface points the search ran on."""
    n_samples: int
    """Seed points hands were searched at."""
    n_hands: int
    """GPG hands that passed the slab checks (palm, fingers, closing region, aperture)."""
    n_poses_checked: int
    """Grip-site poses sent to the exact collision check (hands × jaw flips)."""
    n_collision_free: int
    """Poses that passed it: the returned grasps."""


@dataclass(frozen=True)
class Grasps:
    """M grasp poses of the open Panda hand, with what each one closes on."""

    T_world_grasp: FloatArray
    """Grip-site pose in the world frame, shape ``(M, 4, 4)``; z = approach, x = closing axis."""
    geom: NDArray[np.str_]
    """Geom most of the closing-region points lie on, shape ``(M,)`` ("" for a bare point cloud)."""
    body: NDArray[np.str_]
    """Body carrying ``geom``, shape ``(M,)`` ("" for a bare point cloud)."""
    on_moving_part: NDArray[np.bool_]
    """Whether ``body`` moves with the object joint, shape ``(M,)``."""
    width_m: FloatArray
    """Extent of the closing-region points along the closing axis [m], shape ``(M,)``."""
    antipodal: NDArray[np.int8]
    """GPD antipodal label: 0 none, 1 half (one side has contacts in the cone), 2 full, shape ``(M,)``."""
    n_closing_points: NDArray[np.int64]
    """Cloud points between the fingers, shape ``(M,)``."""
    sample_index: NDArray[np.int64]
    """Which seed (0 .. n_samples − 1) the grasp grew from, shape ``(M,)``."""
    hand_index: NDArray[np.int64]
    """GPG hand the pose comes from; a jaw-flip pair shares it, shape ``(M,)``."""
    jaw_flipped: NDArray[np.bool_]
    """True for the copy turned 180° about the approach axis, shape ``(M,)``."""
    stats: GraspStats
    """Stage counts of the call that made these grasps."""

    def __post_init__(self) -> None:
        m = len(self.T_world_grasp)
        if self.T_world_grasp.shape != (m, 4, 4):
            raise InputError(f"T_world_grasp must be (M, 4, 4), got {self.T_world_grasp.shape}")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and f.name != "T_world_grasp" and value.shape != (m,):
                raise InputError(f"Grasps.{f.name} must have shape ({m},), got {value.shape}")

    def __len__(self) -> int:
        return len(self.T_world_grasp)

    def subset(self, rows: NDArray[np.int64] | NDArray[np.bool_]) -> Grasps:
        """The grasps at ``rows`` (indices or a boolean mask); ``stats`` kept."""
        picked = {
            f.name: getattr(self, f.name)[rows]
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        return Grasps(**picked, stats=self.stats)


def search_grasps(
    cloud: SurfaceCloud,
    cfg: GraspSamplerConfig,
    rng: np.random.Generator,
    collides: Callable[[FloatArray], NDArray[np.bool_]] | None,
) -> Grasps:
    """GPG hands grown from ``cfg.num_samples`` random seeds of ``cloud``, kept where ``collides`` is False.

    ``collides`` maps grip-site poses (Q, 4, 4) in the world to a (Q,) mask of poses in collision; None keeps
    every hand (no collision check).
    """
    if cfg.voxel_m is not None:
        cloud = voxel_downsample(cloud, cfg.voxel_m)
    tree = cKDTree(cloud.points)
    seeds = _seeds(cloud, cfg, rng)
    hands = search_hands(cloud, seeds, cfg, tree)
    T = gpg_to_site(hands.palm, hands.frame, load_panda_hand())
    index = np.arange(len(T), dtype=np.int64)
    flipped = np.zeros(len(T), dtype=bool)
    if cfg.jaw_flips:
        T = np.stack([T, T @ JAW_FLIP], axis=1).reshape(-1, 4, 4)
        index, flipped = np.repeat(index, 2), np.tile([False, True], len(index))
    keep = ~collides(T) if collides is not None and len(T) else np.ones(len(T), dtype=bool)
    T, index, flipped = T[keep], index[keep], flipped[keep]
    stats = GraspStats(
        n_cloud_points=len(cloud),
        n_samples=len(seeds),
        n_hands=len(hands.palm),
        n_poses_checked=len(keep) if collides is not None else 0,
        n_collision_free=int(keep.sum()),
    )
    geom = hands.geom[index]
    return Grasps(
        T_world_grasp=T,
        geom=np.array(cloud.geom_names, dtype=np.str_)[geom],
        body=np.array(cloud.body_names, dtype=np.str_)[geom],
        on_moving_part=np.array(cloud.geom_moving, dtype=bool)[geom],
        width_m=hands.width_m[index],
        antipodal=hands.antipodal[index],
        n_closing_points=hands.n_closing[index],
        sample_index=hands.sample[index],
        hand_index=index,
        jaw_flipped=flipped,
        stats=stats,
    )


def _seeds(cloud: SurfaceCloud, cfg: GraspSamplerConfig, rng: np.random.Generator) -> NDArray[np.int64]:
    """Rows of ``cloud`` to grow hands from: uniform, or ``cfg.moving_seed_share`` of them on moving geoms."""
    n = min(cfg.num_samples, len(cloud))
    if cfg.moving_seed_share is None:
        return rng.choice(len(cloud), size=n, replace=False).astype(np.int64)
    moving = np.asarray(cloud.geom_moving, dtype=bool)[cloud.geom_index]
    on_moving, on_fixed = np.flatnonzero(moving), np.flatnonzero(~moving)
    n_moving = min(len(on_moving), math.ceil(cfg.moving_seed_share * n))
    n_fixed = min(len(on_fixed), n - n_moving)
    picked = [
        rng.choice(on_moving, size=n_moving, replace=False),
        rng.choice(on_fixed, size=n_fixed, replace=False),
    ]
    return np.concatenate(picked).astype(np.int64)


def sample_grasps(meshes: Sequence[GeomMesh], cfg: GraspSamplerConfig, rng: np.random.Generator) -> Grasps:
    """Collision-free open-hand grasps on the ``kind == "object"`` geoms of ``meshes`` (world frame).

    The surface cloud covers every object geom, fixed and moving alike; the exact check runs the open Panda
    hand against every geom, the table included. Deterministic given ``rng``.
    """
    hand = load_panda_hand()
    cloud = sample_surface(meshes, cfg.point_spacing_m, rng, cfg.max_cloud_points)
    checker = HandCollisionChecker(hand, [g.mesh for g in meshes]) if cfg.check_collisions else None
    return search_grasps(cloud, cfg, rng, checker.collides if checker is not None else None)


__all__ = ["GraspSamplerConfig", "GraspStats", "Grasps", "sample_grasps", "search_grasps"]
