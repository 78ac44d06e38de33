"""GPG's slab hand search (ten Pas et al.): finger placements, palm test, deepening and closing region.

At each seed, the cloud points within reach are cut to a slab ``|z| < hand_height_m`` about the hand axis and
expressed in hand coordinates for every orientation (x along the approach from the seed, y along the closing
axis). A hand fits where both fingers have a point-free slot and the palm is clear; GPD's middle fitting
placement is then pushed forward while it stays clear, and the points between the fingers (the closing region)
give the grasp's width, geom and antipodal label. Hand frame columns: a = approach, b = closing, c = hand axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from grasp_affordance.grasps.local_frame import estimate_local_frames, hand_orientations
from grasp_affordance.grasps.surface import SurfaceCloud
from grasp_affordance.models.se3 import FloatArray

if TYPE_CHECKING:
    # Only for annotations: the config lives with the sampler's entry points, which import this module.
    from grasp_affordance.grasps.sampler import GraspSamplerConfig


@dataclass(frozen=True)
class SlabHands:
    """GPG hands that passed the slab checks (palm, fingers, closing region, aperture)."""

    palm: FloatArray
    """Palm centre in the world frame [m], shape ``(H, 3)``."""
    frame: FloatArray
    """Hand frame in the world, columns [approach, closing, hand axis], shape ``(H, 3, 3)``."""
    sample: NDArray[np.int64]
    """Which seed (row of ``seeds``) the hand grew from, shape ``(H,)``."""
    geom: NDArray[np.int64]
    """Row of ``cloud.geom_names`` most closing-region points lie on, shape ``(H,)``."""
    width_m: FloatArray
    """Extent of the closing-region points along the closing axis [m], shape ``(H,)``."""
    antipodal: NDArray[np.int8]
    """GPD antipodal label: 0 none, 1 half, 2 full, shape ``(H,)``."""
    n_closing: NDArray[np.int64]
    """Cloud points in the closing region, shape ``(H,)``."""


@dataclass(frozen=True)
class _Placement:
    """The finger pair chosen at each of K orientations of one seed."""

    found: NDArray[np.bool_]
    """Some placement has both finger slots free and the palm clear, with points ahead of it, ``(K,)``."""
    left_m: FloatArray
    """Lower edge of the left finger along the closing axis [m], ``(K,)``."""
    right_m: FloatArray
    """Lower edge of the right finger along the closing axis [m], ``(K,)``."""


@dataclass(frozen=True)
class _Fit:
    """The slab search at K orientations of one seed; points ``(K, N)`` in hand coordinates."""

    found: NDArray[np.bool_]
    """A hand fits at this orientation, ``(K,)``."""
    tip_m: FloatArray
    """Fingertip position along the approach, from the seed [m], ``(K,)``."""
    inner_left_m: FloatArray
    """Inner face of the left finger along the closing axis [m], ``(K,)``."""
    inner_right_m: FloatArray
    """Inner face of the right finger along the closing axis [m], ``(K,)``."""
    closing: NDArray[np.bool_]
    """Which points lie between the fingers, ``(K, N)``."""
    label: NDArray[np.int8]
    """GPD antipodal label, ``(K,)``."""


def _place_fingers(x: FloatArray, y: FloatArray, cfg: GraspSamplerConfig) -> _Placement:
    """Finger placements and palm test at the initial bite; the middle fitting placement of each orientation."""
    D, w, n = cfg.hand_outer_diameter_m, cfg.finger_width_m, cfg.num_finger_placements
    spacing = np.linspace(0.0, D - w, n)
    starts = np.concatenate([spacing - D + w, spacing])  # left finger slots, then right
    bite = cfg.init_bite_m
    below = x < bite
    in_slot = below[:, None, :] & (y[:, None, :] > starts[:, None]) & (y[:, None, :] < starts[:, None] + w)
    free = ~np.asarray(in_slot.any(axis=2))
    # The palm is clear, and there is something to grasp.
    feasible = np.asarray(~(x < bite - cfg.hand_depth_m).any(axis=1) & below.any(axis=1))
    ok = free[:, :n] & free[:, n:] & feasible[:, None]
    count = ok.sum(axis=1)
    # GPD deepens the middle feasible placement: the ceil(count / 2)-th one.
    mid = np.argmax(np.cumsum(ok, axis=1) >= np.ceil(count / 2)[:, None], axis=1)
    return _Placement(found=count > 0, left_m=starts[mid], right_m=starts[n + mid])


def _deepen(x: FloatArray, y: FloatArray, placement: _Placement, cfg: GraspSamplerConfig) -> FloatArray:
    """Fingertip position (K,) [m]: pushed forward by ``deepen_step_m`` until a finger or the palm would hit."""
    w, depth, bite = cfg.finger_width_m, cfg.hand_depth_m, cfg.init_bite_m
    left, right = placement.left_m, placement.right_m
    tip = np.full(len(x), bite)
    active = placement.found.copy()
    deepest = depth if cfg.max_bite_m is None else cfg.max_bite_m
    for d in np.arange(bite + cfg.deepen_step_m, deepest + 1e-9, cfg.deepen_step_m):
        b = x < d
        hit_l = (b & (y > left[:, None]) & (y < left[:, None] + w)).any(axis=1)
        hit_r = (b & (y > right[:, None]) & (y < right[:, None] + w)).any(axis=1)
        active &= ~hit_l & ~hit_r & ~(x < d - depth).any(axis=1)
        tip[active] = d
    return tip


def _fit_orientations(
    x: FloatArray, y: FloatArray, z: FloatArray, n_lat: FloatArray, cfg: GraspSamplerConfig
) -> _Fit:
    """Slab-hand search for K orientations of one seed; inputs (K, N): slab points in hand coordinates and
    their normals' closing-axis components."""
    depth = cfg.hand_depth_m
    placement = _place_fingers(x, y, cfg)
    tip = _deepen(x, y, placement, cfg)
    inner_l, inner_r = placement.left_m + cfg.finger_width_m, placement.right_m
    closing = (
        (x > (tip - depth)[:, None]) & (x < tip[:, None]) & (y > inner_l[:, None]) & (y < inner_r[:, None])
    )
    closing &= placement.found[:, None]
    y_min = np.where(closing, y, np.inf).min(axis=1, initial=np.inf)
    y_max = np.where(closing, y, -np.inf).max(axis=1, initial=-np.inf)
    cos_fc = math.cos(cfg.friction_cone_rad)
    side_l = closing & (y < y_min[:, None] + cfg.antipodal_band_m) & (n_lat < -cos_fc)
    side_r = closing & (y > y_max[:, None] - cfg.antipodal_band_m) & (n_lat > cos_fc)
    overlap = np.ones(len(x), dtype=bool)
    for coord in (x, z):
        lo = np.maximum(
            np.where(side_l, coord, np.inf).min(axis=1), np.where(side_r, coord, np.inf).min(axis=1)
        )
        hi = np.minimum(
            np.where(side_l, coord, -np.inf).max(axis=1), np.where(side_r, coord, -np.inf).max(axis=1)
        )
        overlap &= lo <= hi
    viable_l, viable_r = side_l.sum(axis=1) >= cfg.min_viable, side_r.sum(axis=1) >= cfg.min_viable
    label = np.where(viable_l & viable_r & overlap, 2, np.where(viable_l | viable_r, 1, 0)).astype(np.int8)
    width = np.where(closing.any(axis=1), y_max - y_min, 0.0)
    found = (
        placement.found
        & (closing.sum(axis=1) >= max(1, cfg.min_closing_points))
        & (width <= cfg.max_aperture_m)
    )
    return _Fit(found, tip, inner_l, inner_r, closing, label)


def search_hands(
    cloud: SurfaceCloud, seeds: NDArray[np.int64], cfg: GraspSamplerConfig, tree: cKDTree
) -> SlabHands:
    """The GPG hands at every seed (rows of ``cloud``) and orientation; ``tree`` indexes ``cloud.points``."""
    frames = estimate_local_frames(cloud.points, cloud.normals, seeds, cfg.nn_radius_m, tree)
    R_hand = hand_orientations(frames, cfg.num_orientations)  # (S, K, 3, 3)
    onehot = np.eye(len(cloud.geom_names), dtype=np.int64)[cloud.geom_index]  # (P, G)
    found_hands: list[SlabHands] = []
    for s, nb in enumerate(tree.query_ball_point(frames.origin, r=cfg.reach_m)):
        idx = np.asarray(nb, dtype=np.int64)
        rel = cloud.points[idx] - frames.origin[s]
        # Every orientation turns about the hand axis, so the slab crop |z| < h is the same for all of them.
        slab = np.abs(rel @ R_hand[s, 0, :, 2]) < cfg.hand_height_m
        idx, rel = idx[slab], rel[slab]
        K = cfg.num_orientations
        local = (rel @ R_hand[s].transpose(1, 0, 2).reshape(3, 3 * K)).reshape(-1, K, 3).transpose(1, 0, 2)
        x, y, z = local[..., 0], local[..., 1], local[..., 2]
        n_lat = (cloud.normals[idx] @ R_hand[s, :, :, 1].T).T  # (K, N)
        fit = _fit_orientations(x, y, z, n_lat, cfg)
        ks = np.flatnonzero(fit.found)
        if ks.size == 0:
            continue
        # The palm centre in hand coordinates: behind the fingertips by the hand depth, between the fingers.
        palm_local = np.zeros((ks.size, 3))
        palm_local[:, 0] = fit.tip_m[ks] - cfg.hand_depth_m
        palm_local[:, 1] = 0.5 * (fit.inner_left_m[ks] + fit.inner_right_m[ks])
        inside = fit.closing[ks]
        ys = np.where(inside, y[ks], np.nan)
        found_hands.append(
            SlabHands(
                palm=frames.origin[s] + np.einsum("kij,kj->ki", R_hand[s, ks], palm_local),
                frame=R_hand[s, ks],
                sample=np.full(ks.size, s, dtype=np.int64),
                geom=np.argmax(inside.astype(np.int64) @ onehot[idx], axis=1),
                width_m=np.nanmax(ys, axis=1) - np.nanmin(ys, axis=1),
                antipodal=fit.label[ks],
                n_closing=inside.sum(axis=1),
            )
        )
    if not found_hands:
        none = np.zeros(0, dtype=np.int64)
        return SlabHands(
            np.zeros((0, 3)), np.zeros((0, 3, 3)), none, none, np.zeros(0), none.astype(np.int8), none
        )
    return SlabHands(*(np.concatenate([getattr(h, f.name) for h in found_hands]) for f in fields(SlabHands)))


__all__ = ["SlabHands", "search_hands"]
