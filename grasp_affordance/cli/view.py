"""``grasp-affordance view``: a rerun recording of a candidate set, one step of the "start" timeline per start.

Static: the object and table meshes (rebuilt from the set's scene record by ``models.object_from_metadata``), and one gripper marker per
grasp, green on the moving part and red on fixed geoms, or coloured by a run's learned initiation probability
(red 0 → green 1, averaged over the grasp's starts; from the run's newest checkpoint) with ``--run``. On the timeline: the arm's link meshes at
each start's configuration and that start's marker, labelled, so scrubbing walks through the starts.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError

if TYPE_CHECKING:
    import rerun as rr

    from grasp_affordance.grasps.candidates import CandidateSet

DEFAULT_OUT_DIR = Path("runs") / "views"
"""Where the recording goes without ``--out``."""
TIMELINE = "start"
"""Sequence timeline indexed by start (row of the candidate set)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``view``."""
    parser.add_argument("file", type=Path, help="candidate set (.npz)")
    sink = parser.add_mutually_exclusive_group()
    sink.add_argument(
        "--out", type=Path, help=f"recording to write (.rrd; default {DEFAULT_OUT_DIR}/<name>.rrd)"
    )
    sink.add_argument("--spawn", action="store_true", help="stream to a newly spawned rerun viewer instead")
    parser.add_argument("--run", type=Path, help="colour grasps by this run's learned initiation probability")


def start_probabilities(run: Path, cs: CandidateSet) -> NDArray[np.float64]:
    """Learned initiation probability (no optimism bonus) of each start of ``cs`` (N,), from the run's newest
    checkpoint; ``InputError`` when the run was trained on another candidate set."""
    from grasp_affordance.runs import load_trainer

    trainer = load_trainer(run)
    try:
        if trainer.candidates_sha256 != cs.content_hash():
            theirs = trainer.config.candidates or "the shipped set of its task"
            raise InputError(f"run {str(run)!r} was trained on another candidate set ({theirs})")
        return np.asarray(trainer.learner.probability(trainer.start_observations), dtype=np.float64)
    finally:
        trainer.close()


def draw_object(rec: rr.RecordingStream, metadata: dict[str, object]) -> None:
    """Log the object and table the set records, rebuilt by ``models.object_from_metadata`` (a point cloud:
    its points, read again from its file); ``InputError`` when its source is missing or changed."""
    from grasp_affordance.models import (
        GeomMesh,
        make_pose,
        object_from_metadata,
        record_kind,
        recorded_pose,
        recorded_source,
        recorded_table,
    )
    from grasp_affordance.viz import log_meshes, log_points

    if record_kind(metadata) != "point_cloud":
        log_meshes(rec, object_from_metadata(metadata).collision_meshes())
        return
    from grasp_affordance.grasps import load_point_cloud

    cloud = load_point_cloud(recorded_source(metadata))
    T = make_pose(*recorded_pose(metadata))
    log_points(rec, cloud.points @ T[:3, :3].T + T[:3, 3])
    table = recorded_table(metadata)
    if table is not None:
        log_meshes(rec, [GeomMesh("table_collision", "table", False, table.mesh(), kind="table")])


def log_candidates(
    rec: rr.RecordingStream, cs: CandidateSet, probability: NDArray[np.float64] | None
) -> None:
    """Grasp markers (static) and, per start on the timeline, the arm and that start's labelled marker."""
    import rerun as rr

    from grasp_affordance.viz import WORLD, ArmLogger, log_grasps, moving_colors, probability_colors

    grasps, first = np.unique(cs.grasp_index, return_index=True)
    if probability is None:
        colors = moving_colors(cs.on_moving_part)
        grasp_colors = colors[first]
    else:
        colors = probability_colors(probability)
        finite = [probability[(cs.grasp_index == g) & np.isfinite(probability)] for g in grasps]
        mean = [float(p.mean()) if p.size else np.nan for p in finite]
        grasp_colors = probability_colors(np.array(mean))
    log_grasps(rec, cs.T_world_grasp[first], grasp_colors, labels=[f"grasp {g}" for g in grasps])
    arm = ArmLogger(rec)
    arm.log_timeline(cs.qpos, TIMELINE)
    for i in range(len(cs)):
        rec.set_time(TIMELINE, sequence=i)
        part = "moving" if cs.on_moving_part[i] else "fixed"
        label = f"start {i}: grasp {cs.grasp_index[i]} on {cs.grasp_geom[i] or 'cloud'} ({part})"
        if probability is not None:
            label += f", p = {probability[i]:.2f}"
        log_grasps(
            rec, cs.T_world_grasp[i : i + 1], colors[i : i + 1], f"{WORLD}/current_start", False, [label]
        )
        rec.log(f"{WORLD}/current_start/info", rr.TextDocument(label))


def run(args: argparse.Namespace) -> int:
    """Load and check everything first, then write the recording (atomically) or stream it to a viewer."""
    from grasp_affordance.atomic import atomic_path, check_writable
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.viz import open_recording

    cs = CandidateSet.load(args.file)
    probability = start_probabilities(args.run, cs) if args.run is not None else None
    if args.spawn:
        rec = open_recording("grasp_affordance_view", spawn=True)
        draw_object(rec, cs.metadata)
        log_candidates(rec, cs, probability)
        rec.flush()
        out_text = "a spawned viewer"
    else:
        out = args.out if args.out is not None else DEFAULT_OUT_DIR / f"{args.file.stem}.rrd"
        if out.suffix != ".rrd":
            raise InputError(f"--out must end in .rrd, got {str(out)!r}")
        check_writable(out)
        with atomic_path(out) as tmp:
            rec = open_recording("grasp_affordance_view", out=tmp)
            draw_object(rec, cs.metadata)
            log_candidates(rec, cs, probability)
            rec.flush()
            rec.disconnect()
        out_text = str(out)
    colour = "learned initiation probability" if probability is not None else "moving (green) / fixed (red)"
    print(f"{len(cs)} starts, {cs.n_grasps} grasps, coloured by {colour} -> {out_text}")
    return 0
