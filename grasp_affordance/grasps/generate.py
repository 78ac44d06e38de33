"""The candidate-set pipeline: grasps on an object, each realised by k diverse collision-free arm configurations.

Grasps are sampled on the object's whole collision surface, fixed and moving geoms alike (as the paper did),
shuffled, and taken in turn. A grasp is kept only when ``ik_per_grasp`` IK solutions, pairwise at least
``min_separation_rad`` apart, pass two checks with the fingers at the legal 0.04 m opening (the opening the
tasks reset to, so a start never begins with a squeeze): Pinocchio/coal (self, object and table, as convex
hulls the way MuJoCo collides them), where merely touching counts as a collision, and then MuJoCo's own
contacts in the full task scene (none deeper than ``max_contact_depth_m``). Touching is rejected in the first
check because a pad resting on the handle at reset already pushes the object before the agent acts.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError, UnreachableError
from grasp_affordance.grasps.candidates import FORMAT_VERSION, CandidateSet
from grasp_affordance.grasps.cloud_object import ArmPointCheck, PointCloudObject
from grasp_affordance.grasps.hand import HandCollisionChecker, load_panda_hand
from grasp_affordance.grasps.pointcloud import hand_cloud_check, sample_grasps_from_points
from grasp_affordance.grasps.sampler import Grasps, GraspSamplerConfig, sample_grasps
from grasp_affordance.kinematics import (
    CollisionChecker,
    IKConfig,
    IKResult,
    PandaKinematics,
    diverse_solutions,
)
from grasp_affordance.models import (
    TABLE_BODY_NAME,
    TABLE_GEOM_NAME,
    GeomMesh,
    SceneObject,
    build_scene,
    file_sha256,
    make_pose,
    object_geom_meshes,
    robot_contacts,
    scene_metadata,
)
from grasp_affordance.models.robot import BASE_POS_WORLD, FINGER_OPEN_M
from grasp_affordance.models.se3 import FloatArray

Progress = Callable[[int, int], None]
"""Called after each grasp tried with (grasps kept so far, grasps tried so far)."""


@dataclass(frozen=True)
class CandidateConfig:
    """Settings of :func:`generate_candidates`; the defaults make the paper's 50 grasps x 5 IK solutions."""

    n_grasps: int = 50
    """Grasps to keep; the set holds ``n_grasps * ik_per_grasp`` configurations."""
    ik_per_grasp: int = 5
    """Arm configurations per grasp; a grasp with fewer collision-free solutions is dropped."""
    min_separation_rad: float = 0.3
    """Solutions of one grasp differ by at least this in some joint (max-abs joint distance) [rad]."""
    ik_attempts_per_grasp: int = 100
    """Random IK seeds tried per grasp before it is given up."""
    clearance_m: float = 0.0
    """Arm-to-object/table distance [m] below which the coal check rejects (0: touching rejects)."""
    max_contact_depth_m: float = 1e-3
    """Deepest robot contact with the object or table MuJoCo may report at a kept start [m]."""
    pregrasp_offset_m: float = 0.0
    """If > 0, the open hand must also be collision-free this far back along −approach [m] (0: no check)."""
    one_grasp_per_hand: bool = True
    """Keep at most one of the two jaw orders of a sampled hand (they are the same grasp, turned 180°)."""
    max_sampling_rounds: int = 4
    """Most sampler runs (fresh seeds each) while grasps run out before ``n_grasps`` are kept; a run that adds
    no grasp ends the search."""
    moving_share: float = 0.0
    """At least this fraction of the kept grasps lie on bodies that move with the object joint: fixed-part grasps
    beyond the share are skipped (and, when moving grasps run out, dropped); the sampler draws this share of its
    seeds on moving geoms, and all of them once the fixed-part grasps are complete. 0 keeps grasps as they come
    (the paper's door set has 0.40 by chance)."""
    moving_grasps: int | None = None
    """Exactly this many of the ``n_grasps`` kept grasps on moving parts, the rest on fixed ones (the authors'
    kept sets: door 39, lever 9, slide 3 of 50); moving grasps beyond it are skipped as fixed ones beyond
    ``n_grasps - moving_grasps`` are. ``None`` leaves the split to ``moving_share``. When one kind runs out,
    grasps of the other are dropped so that the kept set keeps the asked-for ratio."""
    sampler: GraspSamplerConfig = field(default_factory=GraspSamplerConfig)
    """Grasp sampler settings."""
    ik: IKConfig = field(default_factory=IKConfig)
    """IK solver settings (tolerances, joint margin to the limits)."""

    @property
    def moving_fraction(self) -> float:
        """The share of kept grasps asked to lie on moving parts (0: as sampled)."""
        if self.moving_grasps is not None:
            return self.moving_grasps / self.n_grasps
        return self.moving_share

    def __post_init__(self) -> None:
        for name in ("n_grasps", "ik_per_grasp", "max_sampling_rounds"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise InputError(f"{name} must be an integer >= 1, got {getattr(self, name)!r}")
        if not (
            isinstance(self.ik_attempts_per_grasp, int) and self.ik_attempts_per_grasp >= self.ik_per_grasp
        ):
            raise InputError(
                f"ik_attempts_per_grasp must be an integer >= ik_per_grasp ({self.ik_per_grasp}), "
                f"got {self.ik_attempts_per_grasp!r}"
            )
        for name in ("min_separation_rad", "clearance_m", "max_contact_depth_m", "pregrasp_offset_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.moving_share, int | float) and 0.0 <= self.moving_share <= 1.0):
            raise InputError(f"moving_share must be a fraction in [0, 1], got {self.moving_share!r}")
        if self.moving_grasps is not None:
            if not (isinstance(self.moving_grasps, int) and 0 <= self.moving_grasps <= self.n_grasps):
                raise InputError(
                    f"moving_grasps must be an integer in [0, n_grasps = {self.n_grasps}] or None, got "
                    f"{self.moving_grasps!r}"
                )
            if self.moving_share > 0:
                raise InputError(
                    "give moving_grasps (an exact count) or moving_share (a least share), not both"
                )
        if not isinstance(self.sampler, GraspSamplerConfig) or not isinstance(self.ik, IKConfig):
            raise InputError("sampler must be a GraspSamplerConfig and ik an IKConfig")


@dataclass
class GenerationStats:
    """Counts of one pipeline run: what was sampled, tried, kept and why the rest was rejected."""

    grasps_sampled: int = 0
    """Collision-free open-hand grasps the sampler returned, over all rounds."""
    sampling_rounds: int = 0
    """Sampler calls made."""
    grasps_tried: int = 0
    """Grasps that went through IK."""
    grasps_kept: int = 0
    """Grasps with ``ik_per_grasp`` accepted solutions."""
    rejected_out_of_reach: int = 0
    """Grasps farther from the shoulder than the arm's reach (no IK tried)."""
    rejected_pregrasp: int = 0
    """Grasps whose pre-grasp hand pose collides."""
    rejected_few_solutions: int = 0
    """Grasps that got fewer than ``ik_per_grasp`` accepted IK solutions."""
    skipped_twin: int = 0
    """Grasps skipped because the other jaw order of their hand was already kept."""
    skipped_for_moving_share: int = 0
    """Fixed-part grasps skipped or dropped so that ``moving_share`` of the kept grasps lie on moving parts."""
    ik_rejected_arm_collision: int = 0
    """Converged IK solutions rejected by the coal check (self, object, table)."""
    ik_rejected_mujoco_contact: int = 0
    """Converged IK solutions rejected by MuJoCo (contact deeper than the limit)."""
    ik_rejected_cloud_points: int = 0
    """Converged IK solutions with cloud points inside an arm link (point-cloud input only)."""


def _reach_m(kin: PandaKinematics) -> tuple[FloatArray, float]:
    """Shoulder position in the base frame (3,) and an upper bound [m] on its distance to the grip frame."""
    placements = kin.model.jointPlacements
    links = sum(float(np.linalg.norm(placements[j].translation)) for j in range(2, kin.model.njoints))
    grip = float(np.linalg.norm(kin.model.frames[kin.grip_frame_id].placement.translation))
    return np.array(placements[1].translation), links + grip


@dataclass(frozen=True)
class _Kept:
    """A kept grasp: the sampler output it came from, its row there, its row over all rounds, its IK solutions."""

    grasps: Grasps
    row: int
    index: int
    solutions: list[IKResult]


@dataclass(frozen=True)
class _ArmChecks:
    """The checks a converged IK solution must pass, in order; each rejection is counted under its own name."""

    arm_collision: Callable[[FloatArray], bool]
    """coal: self, object and table (or only the table for a point cloud)."""
    mujoco_contact: Callable[[FloatArray], bool] | None = None
    """MuJoCo's contacts in the full task scene (objects with a model)."""
    cloud_points: Callable[[FloatArray], bool] | None = None
    """Cloud points inside an arm link (point clouds)."""

    def accept(self, q: FloatArray, stats: GenerationStats) -> bool:
        """Whether ``q`` passes every check; the first one it fails is counted in ``stats.ik_rejected_<check>``."""
        for check in dataclasses.fields(self):
            rejects = getattr(self, check.name)
            if rejects is not None and rejects(q):
                counter = f"ik_rejected_{check.name}"
                setattr(stats, counter, getattr(stats, counter) + 1)
                return False
        return True


@dataclass(frozen=True)
class _Setup:
    """What the search needs from one kind of input."""

    sample: Callable[[np.random.Generator, bool], Grasps]
    """Samples collision-free open-hand grasps; with True, seeded on moving geoms only (no more fixed-part grasps
    are wanted)."""
    arm_checks: _ArmChecks
    """Checks of each converged IK solution."""
    hand_blocked: Callable[[FloatArray], NDArray[np.bool_]]
    """Whether the open hand collides at poses (N, 4, 4) (the pre-grasp check, run when its offset is > 0)."""


class _Search:
    """The grasps kept from sampling rounds, in the order found, and the run's counts."""

    def __init__(
        self, kin: PandaKinematics, setup: _Setup, cfg: CandidateConfig, seed: int, progress: Progress | None
    ) -> None:
        self.kin, self.setup, self.cfg, self.progress = kin, setup, cfg, progress
        self.sample_rng, self.order_rng, self.ik_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
        self.stats = GenerationStats()
        self.shoulder, self.reach = _reach_m(kin)
        self.kept: list[_Kept] = []
        # Fixed-part grasps beyond this count would leave less than the asked share of n_grasps on moving parts.
        self.fixed_cap = math.floor((1.0 - cfg.moving_fraction) * cfg.n_grasps + 1e-9)
        self.moving_cap = cfg.n_grasps if cfg.moving_grasps is None else cfg.moving_grasps
        self.fixed_kept = 0

    def run(self) -> tuple[list[_Kept], GenerationStats]:
        offset, before = 0, -1
        # A round that adds no grasp means fresh seeds on the same surface will not either (e.g. out of reach).
        while (
            len(self.kept) < self.cfg.n_grasps
            and self.stats.sampling_rounds < self.cfg.max_sampling_rounds
            and len(self.kept) > before
        ):
            before = len(self.kept)
            moving_only = self.cfg.moving_fraction > 0 and self.fixed_kept >= self.fixed_cap
            grasps = self.setup.sample(self.sample_rng, moving_only)
            self.stats.sampling_rounds += 1
            self.stats.grasps_sampled += len(grasps)
            self._round(grasps, offset)
            offset += len(grasps)
        if self.cfg.moving_grasps is not None or self.cfg.moving_share > 0:
            self._drop_for_ratio()
        self.stats.grasps_kept = len(self.kept)
        return self.kept, self.stats

    def _drop_for_ratio(self) -> None:
        """Where one kind ran short, drop the last grasps of the other: with an exact ``moving_grasps`` down to
        the asked-for ratio (a smaller set, never a different mix), with ``moving_share`` the fixed-part grasps
        beyond what the moving ones found make up the share."""
        cfg = self.cfg
        moving = sum(bool(k.grasps.on_moving_part[k.row]) for k in self.kept)
        if cfg.moving_grasps is None:
            share = cfg.moving_share
            allowed = {True: len(self.kept), False: math.floor(moving * (1.0 - share) / share + 1e-9)}
        else:
            want_fixed = cfg.n_grasps - cfg.moving_grasps
            # The largest scale of the (moving, fixed) split both kinds can fill.
            scale = min(
                moving / cfg.moving_grasps if cfg.moving_grasps else math.inf,
                (len(self.kept) - moving) / want_fixed if want_fixed else math.inf,
                1.0,
            )
            allowed = {
                True: math.floor(scale * cfg.moving_grasps + 1e-9),
                False: math.floor(scale * want_fixed + 1e-9),
            }
        out, seen = [], {True: 0, False: 0}
        for k in self.kept:
            kind = bool(k.grasps.on_moving_part[k.row])
            seen[kind] += 1
            if seen[kind] <= allowed[kind]:
                out.append(k)
        self.stats.skipped_for_moving_share += len(self.kept) - len(out)
        self.kept = out

    def _round(self, grasps: Grasps, offset: int) -> None:
        """Try one sampler output's grasps in a random order until enough are kept."""
        cfg, stats, T = self.cfg, self.stats, grasps.T_world_grasp
        T_base_world = self.kin.T_base_world
        p_base = (T_base_world[:3, :3] @ T[:, :3, 3].T).T + T_base_world[:3, 3]
        far = np.linalg.norm(p_base - self.shoulder, axis=1) > self.reach
        blocked = np.zeros(len(T), dtype=bool)
        if cfg.pregrasp_offset_m > 0 and len(T):
            blocked = self.setup.hand_blocked(T @ make_pose([0.0, 0.0, -cfg.pregrasp_offset_m]))
        kept_hands: set[int] = set()
        for row in self.order_rng.permutation(len(T)):
            hand = int(grasps.hand_index[row])
            if cfg.one_grasp_per_hand and hand in kept_hands:
                stats.skipped_twin += 1
            elif far[row]:
                stats.rejected_out_of_reach += 1
            elif blocked[row]:
                stats.rejected_pregrasp += 1
            elif self._kind_full(bool(grasps.on_moving_part[row])):
                stats.skipped_for_moving_share += 1
            elif self._try(grasps, int(row), offset):
                kept_hands.add(hand)
                if len(self.kept) == cfg.n_grasps:
                    break

    def _kind_full(self, moving: bool) -> bool:
        """Whether grasps of this kind (on a moving part, or not) already fill their share of the set."""
        if moving:
            return len(self.kept) - self.fixed_kept >= self.moving_cap
        return self.fixed_kept >= self.fixed_cap

    def _try(self, grasps: Grasps, row: int, offset: int) -> bool:
        """Run IK for one grasp; keep it (and say so) when it gets ``ik_per_grasp`` accepted solutions."""
        cfg, stats = self.cfg, self.stats
        stats.grasps_tried += 1
        sols = diverse_solutions(
            self.kin,
            grasps.T_world_grasp[row],
            cfg.ik_per_grasp,
            self.ik_rng,
            cfg.ik,
            cfg.min_separation_rad,
            lambda q: self.setup.arm_checks.accept(q, stats),
            cfg.ik_attempts_per_grasp,
        )
        kept = len(sols) == cfg.ik_per_grasp
        if kept:
            self.kept.append(_Kept(grasps, row, offset + row, sols))
            self.fixed_kept += not bool(grasps.on_moving_part[row])
        else:
            stats.rejected_few_solutions += 1
        if self.progress is not None:
            self.progress(len(self.kept), stats.grasps_tried)
        return kept


def _versions() -> dict[str, str]:
    out = {}
    for dist in ("grasp-affordance", "mujoco", "pin", "robosuite", "numpy", "trimesh", "python-fcl"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _scene_metadata(obj: SceneObject | PointCloudObject, source: Path | None) -> dict[str, Any]:
    """The ``object``, ``object_pose`` and ``table`` entries (``CandidateSet.scene_object`` reads them back)."""
    if isinstance(obj, SceneObject):
        return scene_metadata(obj)
    path = source.resolve() if source is not None else None
    return {
        "object": {
            "kind": "point_cloud",
            "name": obj.name,
            "class": type(obj).__name__,
            "n_points": len(obj.points_world),
            "source": str(path) if path is not None else None,
            "source_sha256": file_sha256(path) if path is not None and path.is_file() else None,
        },
        "object_pose": {"position": list(obj.position), "quat_wxyz": list(obj.quat_wxyz)},
        "table": asdict(obj.table) if obj.table is not None else None,
    }


def _object_setup(obj: SceneObject, cfg: CandidateConfig, kin: PandaKinematics) -> _Setup:
    """Sampling on the object's collision surface; the arm checked by coal, then by MuJoCo in the task scene."""
    meshes = obj.collision_meshes()
    share = (
        cfg.sampler.moving_seed_share if cfg.sampler.moving_seed_share is not None else cfg.moving_fraction
    )
    samplers = {
        False: dataclasses.replace(cfg.sampler, moving_seed_share=share) if share > 0 else cfg.sampler,
        True: dataclasses.replace(cfg.sampler, moving_seed_share=1.0),
    }
    # The arm check uses the geoms MuJoCo collides (a user mesh's convex parts, not its exact surface).
    coal = CollisionChecker(kin, object_geom_meshes(*obj.compile(), obj), margin_m=cfg.clearance_m)
    scene = build_scene(obj)
    return _Setup(
        sample=lambda rng, moving_only: sample_grasps(meshes, samplers[moving_only], rng),
        arm_checks=_ArmChecks(
            arm_collision=coal.in_collision,
            mujoco_contact=lambda q: bool(robot_contacts(scene, q, cfg.max_contact_depth_m)),
        ),
        hand_blocked=HandCollisionChecker(load_panda_hand(), [g.mesh for g in meshes]).collides,
    )


def _cloud_setup(obj: PointCloudObject, cfg: CandidateConfig, kin: PandaKinematics) -> _Setup:
    """Sampling on the cloud; the arm checked against the table (coal) and against the points."""
    table = (
        GeomMesh(TABLE_GEOM_NAME, TABLE_BODY_NAME, False, obj.table.mesh(), "table") if obj.table else None
    )
    coal = CollisionChecker(kin, [table] if table else [], margin_m=cfg.clearance_m)
    cloud = ArmPointCheck(kin, obj.points_world)
    return _Setup(
        # A point cloud has no moving part, so moving_only never holds (moving_share is 0 here).
        sample=lambda rng, moving_only: sample_grasps_from_points(
            obj.points_world, obj.normals_world, cfg.sampler, rng, table
        ),
        arm_checks=_ArmChecks(arm_collision=coal.in_collision, cloud_points=cloud.hits),
        hand_blocked=hand_cloud_check(obj.points_world, table),
    )


def generate_candidates(
    obj: SceneObject | PointCloudObject,
    cfg: CandidateConfig = CandidateConfig(),
    seed: int = 0,
    progress: Progress | None = None,
    command: str | None = None,
    source: str | Path | None = None,
) -> CandidateSet:
    """The candidate set of ``obj``: ``cfg.n_grasps`` grasps x ``cfg.ik_per_grasp`` arm configurations.

    ``command`` (the command line that asked for the set) goes into the metadata, and so does the scene
    (``models.scene_metadata``: object kind, source file and sha256, pose, table, joint, moving body, handle
    site); ``source`` is the file a point cloud was read from (scene objects know their own). Deterministic in
    ``seed``. Fewer grasps than asked are a result (``metadata["counts"]`` says why); none at all raises
    ``UnreachableError``.
    For a :class:`PointCloudObject` the arm is checked against the table (coal) and the cloud points (inside
    the arm's convex parts); there is no object model for MuJoCo to verify against.
    """
    if cfg.moving_fraction > 0 and (not isinstance(obj, SceneObject) or obj.joint_name is None):
        raise InputError(
            f"object {obj.name!r} has no moving part, so no share of its grasps can be on one; use moving_share 0 "
            "or an object with a joint"
        )
    start = time.perf_counter()
    kin = PandaKinematics(finger_open_m=FINGER_OPEN_M)
    setup = _object_setup(obj, cfg, kin) if isinstance(obj, SceneObject) else _cloud_setup(obj, cfg, kin)
    kept, stats = _Search(kin, setup, cfg, seed, progress).run()
    if not kept:
        raise UnreachableError(
            f"no grasp on {obj.name!r} has {cfg.ik_per_grasp} collision-free arm configurations "
            f"({stats.grasps_sampled} grasps sampled, {stats.rejected_out_of_reach} out of reach, "
            f"{stats.grasps_tried} tried): the object is out of the arm's reach or blocked; move it closer "
            f"to the robot base at world ({BASE_POS_WORLD[0]:g}, {BASE_POS_WORLD[1]:g}, {BASE_POS_WORLD[2]:g})"
        )
    metadata = {
        "format_version": FORMAT_VERSION,
        **_scene_metadata(obj, Path(source) if source is not None else None),
        "robot": {"name": "panda", "gripper": "PandaGripper (tactile)", "finger_open_m": FINGER_OPEN_M},
        "seed": int(seed),
        "generator": {"candidates": asdict(cfg)},
        "n_grasps_requested": cfg.n_grasps,
        "command": command,
        "versions": _versions(),
        "counts": asdict(stats),
        "wall_time_s": time.perf_counter() - start,
    }
    sols = [r for g in kept for r in g.solutions]
    qpos = np.array([r.q for r in sols])
    rows = np.repeat(np.arange(len(kept)), cfg.ik_per_grasp)  # ik_per_grasp consecutive rows per kept grasp
    return CandidateSet(
        qpos=qpos,
        T_world_grasp=kin.fk_batch(qpos),
        grasp_index=np.array([g.index for g in kept], dtype=np.int64)[rows],
        on_moving_part=np.array([bool(g.grasps.on_moving_part[g.row]) for g in kept], dtype=bool)[rows],
        grasp_geom=np.array([str(g.grasps.geom[g.row]) for g in kept], dtype=np.str_)[rows],
        grasp_body=np.array([str(g.grasps.body[g.row]) for g in kept], dtype=np.str_)[rows],
        ik_pos_err_m=np.array([r.pos_err_m for r in sols]),
        ik_rot_err_rad=np.array([r.rot_err_rad for r in sols]),
        metadata=metadata,
    )


__all__ = ["CandidateConfig", "GenerationStats", "Progress", "generate_candidates"]
