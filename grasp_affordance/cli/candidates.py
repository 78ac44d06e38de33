"""``grasp-affordance candidates``: generate a task's start configurations (grasps x IK solutions) for an object.

The object is a built-in task object (``--object``), a triangle mesh, a robosuite-style MJCF file or a point
cloud placed in the tasks' world frame (Panda base at (-0.56, 0, 0.912)). The command stored in the file's
metadata lists every option explicitly, so running it again reproduces the arrays bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.errors import InputError

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.grasps.cloud_object import PointCloudObject
    from grasp_affordance.grasps.generate import CandidateConfig
    from grasp_affordance.models import SceneObject, Table

DEFAULT_OUT_DIR = Path("runs") / "candidates"
"""Where a set goes without ``--out`` (the shipped sets in ``candidates/`` are only written on purpose)."""
QUAT_NORM_TOL = 1e-3
"""How far from 1 the norm of a given orientation quaternion may be."""

OPTIONS: dict[str, Option] = {
    "grasps": Option("n_grasps", int, "grasps to keep"),
    "ik_per_grasp": Option("ik_per_grasp", int, "arm configurations per grasp"),
    "pregrasp_offset": Option("pregrasp_offset_m", float, "also check the hand this far back [m]"),
    "moving_share": Option(
        "moving_share",
        float,
        "at least this fraction of the kept grasps on parts that move with the joint (0: as sampled)",
        metavar="F",
    ),
    "moving_grasps": Option(
        "moving_grasps",
        int,
        "exactly K of the kept grasps on moving parts, the rest on fixed ones (the authors' sets: door 39, "
        "lever 9, slide 3 of 50; not with --moving-share)",
        default="none",
        metavar="K",
    ),
}
"""The options of ``candidates`` that set its ``CandidateConfig``."""


def _defaults() -> CandidateConfig:
    from grasp_affordance.grasps.generate import CandidateConfig

    return CandidateConfig()


DEFAULT_SCALE = 1.0
"""Mesh units to metres without ``--scale``."""
DEFAULT_SEED = 0
"""Random seed without ``--seed``."""
SOURCE: dict[str, Option] = {
    "object": Option(
        "object",
        str,
        "built-in task object: door, lever or slide",
        group="source",
        required=True,
        metavar="NAME",
    ),
    "mesh": Option(
        "mesh", str, "triangle mesh (.stl, .obj, .ply), a rigid object", group="source", metavar="FILE"
    ),
    "mjcf": Option(
        "mjcf", str, "robosuite-style MJCF object (at most one joint)", group="source", metavar="FILE"
    ),
    "point_cloud": Option(
        "point_cloud",
        str,
        "point cloud (.ply, .pcd); needs the pointcloud extra",
        group="source",
        metavar="FILE",
    ),
}
"""Where the object comes from: exactly one of these."""
PLACEMENT: dict[str, Option] = {
    "position": Option(
        "position", float, "object position X Y Z [m]", default="the object's", many=True, metavar="X"
    ),
    "orientation": Option(
        "orientation",
        float,
        "object orientation W X Y Z (unit quaternion)",
        default="the object's",
        many=True,
    ),
    "table_position": Option(
        "table_position", float, "table top centre X Y Z [m]", default="none", many=True, metavar="X"
    ),
    "table_size": Option(
        "table_size", float, "table full size SX SY SZ [m]", default="the Table's", many=True, metavar="S"
    ),
    "scale": Option("scale", float, "mesh units to metres", default=str(DEFAULT_SCALE)),
    "name": Option("name", str, "object name; letters, digits and _", default="the file name"),
}
"""How the object is placed and named (vectors are checked in ``run``: one-line errors)."""
OUTPUT: dict[str, Option] = {
    "seed": Option("seed", int, "random seed", default=str(DEFAULT_SEED)),
    "out": Option("out", Path, "output .npz", default=f"{DEFAULT_OUT_DIR}/<name>.npz"),
}
"""The seed and where the set goes."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``candidates``."""
    add_options(parser, SOURCE, lambda: None)
    add_options(parser, PLACEMENT, lambda: None)
    add_options(parser, OPTIONS, _defaults)
    add_options(parser, OUTPUT, lambda: None)


def _scale(args: argparse.Namespace) -> float:
    return DEFAULT_SCALE if args.scale is None else float(args.scale)


def _seed(args: argparse.Namespace) -> int:
    return DEFAULT_SEED if args.seed is None else int(args.seed)


def _vector(args: argparse.Namespace, name: str, n: int) -> tuple[float, ...] | None:
    """The option's values, checked to be ``n`` finite numbers (None when the option is absent)."""
    value = getattr(args, name)
    if value is None:
        return None
    if len(value) != n or not all(math.isfinite(v) for v in value):
        flag = "--" + name.replace("_", "-")
        raise InputError(f"{flag} takes {n} finite numbers, got {len(value)}: {' '.join(map(str, value))}")
    return tuple(float(v) for v in value)


def _xyz(args: argparse.Namespace, name: str) -> tuple[float, float, float] | None:
    v = _vector(args, name, 3)
    return None if v is None else (v[0], v[1], v[2])


def _quat(args: argparse.Namespace) -> tuple[float, float, float, float] | None:
    q = _vector(args, "orientation", 4)
    if q is None:
        return None
    norm = math.sqrt(sum(v * v for v in q))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise InputError(
            f"--orientation must be a unit quaternion W X Y Z (norm 1 ± {QUAT_NORM_TOL:g}), got norm {norm:.4g}"
        )
    return (q[0], q[1], q[2], q[3])


def _table(args: argparse.Namespace) -> Table | None:
    from grasp_affordance.models import Table

    top, size = _xyz(args, "table_position"), _xyz(args, "table_size")
    if top is None:
        if size is not None:
            raise InputError("--table-size needs --table-position (the centre of the table top)")
        return None
    return Table(top_center_world=top) if size is None else Table(top_center_world=top, full_size_m=size)


def source_kind(args: argparse.Namespace) -> str:
    """Which object source the arguments name: ``object``, ``mesh``, ``mjcf`` or ``point_cloud``."""
    return next(k for k in SOURCE if getattr(args, k) is not None)


def object_name(args: argparse.Namespace) -> str:
    """Name of the object (built-in name, ``--name``, or the file stem reduced to letters, digits and _)."""
    kind = source_kind(args)
    if kind == "object":
        return str(args.object)
    if args.name is not None:
        return str(args.name)
    stem = re.sub(r"[^0-9A-Za-z_]", "", Path(getattr(args, kind)).stem)
    return stem or "Object"


def build_object(args: argparse.Namespace) -> SceneObject | PointCloudObject:
    """The object the arguments describe, placed in the world (files are read here)."""
    from grasp_affordance.models import MeshObject, MJCFObject, get_object, make_pose

    kind = source_kind(args)
    position, quat, table = _xyz(args, "position"), _quat(args), _table(args)
    if kind == "object":
        obj = get_object(args.object)
        return dataclasses.replace(
            obj,
            position=position or obj.position,
            quat_wxyz=quat or obj.quat_wxyz,
            table=table if args.table_position is not None else obj.table,
        )
    if position is None:
        raise InputError(f"--position X Y Z is required with --{kind.replace('_', '-')}")
    quat = quat or (1.0, 0.0, 0.0, 0.0)
    name = object_name(args)
    if kind == "mesh":
        return MeshObject.from_file(args.mesh, position, quat, table, name=name, scale=_scale(args))
    if kind == "mjcf":
        return MJCFObject.from_file(args.mjcf, position, quat, table, name=name)
    from grasp_affordance.grasps import load_point_cloud
    from grasp_affordance.grasps.cloud_object import PointCloudObject

    cloud = load_point_cloud(Path(args.point_cloud))
    T = make_pose(position, quat)
    return PointCloudObject(
        name=name,
        points_world=cloud.points @ T[:3, :3].T + T[:3, 3],
        normals_world=cloud.normals @ T[:3, :3].T,
        position=position,
        quat_wxyz=quat,
        table=table,
        source=Path(args.point_cloud),
    )


def command_line(args: argparse.Namespace, cfg: CandidateConfig, out: Path) -> list[str]:
    """The full command, every option explicit, that makes the same set again with ``cfg``."""
    kind = source_kind(args)
    argv = ["grasp-affordance", "candidates", "--" + kind.replace("_", "-"), str(getattr(args, kind))]
    for name in ("position", "orientation", "table_position", "table_size"):
        if getattr(args, name) is not None:
            argv += ["--" + name.replace("_", "-"), *(repr(float(v)) for v in getattr(args, name))]
    if kind != "object":
        argv += ["--name", object_name(args)]
    if kind == "mesh":
        argv += ["--scale", repr(_scale(args))]
    argv += ["--grasps", str(cfg.n_grasps), "--ik-per-grasp", str(cfg.ik_per_grasp)]
    argv += ["--pregrasp-offset", repr(float(cfg.pregrasp_offset_m))]
    argv += ["--moving-share", repr(float(cfg.moving_share))]
    if cfg.moving_grasps is not None:
        argv += ["--moving-grasps", str(cfg.moving_grasps)]
    return [*argv, "--seed", str(_seed(args)), "--out", str(out)]


def summary(cs: CandidateSet, out: Path) -> list[str]:
    """Printable lines: what was made, how much of it is on the moving part, time and rejection counts."""
    meta, counts = cs.metadata, cs.metadata["counts"]
    k = len(cs) // max(cs.n_grasps, 1)
    lines = [
        f"{meta['object']['name']}: {cs.n_grasps} grasps x {k} = {len(cs)} configurations, "
        f"{100 * cs.moving_fraction:.1f} % on the moving part, {meta['wall_time_s']:.1f} s -> {out}",
        f"  grasps: {counts['grasps_sampled']} sampled in {counts['sampling_rounds']} round(s), "
        f"{counts['grasps_tried']} tried; rejected: {counts['rejected_few_solutions']} with < {k} solutions, "
        f"{counts['rejected_out_of_reach']} out of reach, {counts['rejected_pregrasp']} pre-grasp collision, "
        f"{counts['skipped_twin']} jaw-flip twins skipped"
        + (
            f", {counts['skipped_for_moving_share']} fixed-part grasps left out for the moving share"
            if counts["skipped_for_moving_share"]
            else ""
        ),
        f"  IK solutions rejected: {counts['ik_rejected_arm_collision']} arm collision (coal), "
        f"{counts['ik_rejected_mujoco_contact']} MuJoCo contact, {counts['ik_rejected_cloud_points']} cloud points",
    ]
    if cs.n_grasps < meta["n_grasps_requested"]:
        lines.append(
            f"  note: only {cs.n_grasps} of the {meta['n_grasps_requested']} requested grasps were found"
        )
    return lines


def run(args: argparse.Namespace) -> int:
    """Generate, save atomically, print the summary; bad input raises ``InputError`` before any work."""
    from tqdm import tqdm

    from grasp_affordance.atomic import check_writable
    from grasp_affordance.grasps.generate import generate_candidates

    out = args.out if args.out is not None else DEFAULT_OUT_DIR / f"{object_name(args).lower()}.npz"
    if out.suffix != ".npz":
        raise InputError(f"--out must end in .npz, got {str(out)!r}")
    check_writable(out)
    cfg = apply(_defaults(), given(args, OPTIONS), OPTIONS)
    obj = build_object(args)
    argv = command_line(args, cfg, out)
    source = Path(args.point_cloud) if args.point_cloud is not None else None
    # disable=None: no bar when stderr is not a terminal, so errors there stay one line.
    with tqdm(
        total=cfg.n_grasps, desc="grasps", unit="grasp", disable=None, leave=False, file=sys.stderr
    ) as bar:

        def progress(kept: int, tried: int) -> None:
            bar.update(kept - bar.n)
            bar.set_postfix(tried=tried)

        cs = generate_candidates(obj, cfg, _seed(args), progress, command=shlex.join(argv), source=source)
    cs.save(out)
    print("\n".join(summary(cs, out)))
    return 0
