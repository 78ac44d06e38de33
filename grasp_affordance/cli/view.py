"""``grasp-affordance view``: a rerun recording of a candidate set, one step of the "start" timeline per start.

Static: the object and table meshes (rebuilt from the set's scene record by ``models.object_from_metadata``),
and one gripper marker per grasp, green on the moving part and red on fixed geoms, or coloured by a run's
learned initiation probability (red 0 → green 1, averaged over the grasp's starts; from the run's newest
checkpoint) with ``--run``. On the timeline: the arm's link meshes at each start's configuration and that
start's marker, labelled, so scrubbing walks through the starts. ``--rollouts`` adds the task camera's frames
of a rollout from each chosen start (timeline ``frame``), ``--video`` writes them as an MP4 and ``--picture``
a PNG of the camera at a few starts.
"""

from __future__ import annotations

import argparse
import contextlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.errors import GraspAffordanceError, InputError

if TYPE_CHECKING:
    from collections.abc import Iterator

    import rerun as rr

    from grasp_affordance.envs import FrameRenderer, ManipulationTaskEnv
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.runs import Trainer
    from grasp_affordance.runs.evaluation import ActionFunction

DEFAULT_OUT_DIR = Path("runs") / "views"
"""Where the recording goes without ``--out``."""
TIMELINE = "start"
"""Sequence timeline indexed by start (row of the candidate set)."""
FRAME_TIMELINE = "frame"
"""Sequence timeline of the rollouts' camera frames (env steps since the reset)."""
PICTURE_STARTS = 4
"""Starts a ``--picture`` shows without ``--rollouts``, two per row."""
ROLLOUT_FRAME_PX = (320, 240)
"""Width and height [px] of the recorded rollout frames (JPEG-compressed in the recording)."""
PICTURE_FRAME_PX = (400, 300)
"""Width and height [px] of each start's image in a ``--picture``."""


@dataclass(frozen=True)
class ViewConfig:
    """What ``view`` draws and where it goes (the candidate set is its input)."""

    run: Path | None = None
    """Colour grasps by this run's learned initiation probability (its newest checkpoint); else by moving part."""
    rollouts: tuple[int, ...] = ()
    """Starts to record a rollout from: the run's greedy policy with ``run``, else the arm holding its start."""
    rollout_steps: int | None = None
    """Most steps per rollout; ``None``: the task's horizon."""
    video: Path | None = None
    """Also write the rollouts as an MP4 (without ``rollouts``: from :data:`PICTURE_STARTS` spread starts)."""
    picture: Path | None = None
    """Also write a PNG of the task's camera at a few starts once the gripper has closed."""
    out: Path | None = None
    """The recording (.rrd); ``None``: ``runs/views/<set name>.rrd``."""
    spawn: bool = False
    """Stream to a newly spawned rerun viewer instead of writing a recording."""

    def __post_init__(self) -> None:
        if self.rollout_steps is not None and (self.rollout_steps < 1 or not (self.rollouts or self.video)):
            raise InputError("--rollout-steps takes a count >= 1 and goes with --rollouts or --video")
        for name, path, suffix in (("picture", self.picture, ".png"), ("video", self.video, ".mp4")):
            if path is not None and Path(path).suffix != suffix:
                raise InputError(f"--{name} must end in {suffix}, got {str(path)!r}")
        if self.out is not None and (self.spawn or Path(self.out).suffix != ".rrd"):
            raise InputError(f"--out must end in .rrd and goes without --spawn, got {str(self.out)!r}")


OPTIONS: dict[str, Option] = {
    "run": Option("run", Path, "colour grasps by this run's learned initiation probability"),
    "rollouts": Option(
        "rollouts",
        int,
        "also record camera frames of a rollout from each of these starts (timeline 'frame'): the run's greedy "
        "policy with --run, else the arm holding its start with the gripper closed",
        many=True,
        metavar="START",
    ),
    "rollout_steps": Option("rollout_steps", int, "most steps per rollout", default="the task's horizon"),
    "video": Option(
        "video",
        Path,
        "also write the rollouts as an MP4 video at the task's 20 frames/s (without --rollouts: from "
        f"{PICTURE_STARTS} starts spread over the set)",
        metavar="FILE.mp4",
    ),
    "picture": Option(
        "picture",
        Path,
        f"also write a picture: the task's camera at {PICTURE_STARTS} starts (the --rollouts ones, else spread "
        "over the moving and fixed parts) once the gripper has closed",
        metavar="FILE.png",
    ),
    "out": Option(
        "out", Path, "recording to write (.rrd)", default=f"{DEFAULT_OUT_DIR}/<name>.rrd", group="sink"
    ),
    "spawn": Option(
        "spawn", bool, "stream to a newly spawned rerun viewer instead", switch=True, group="sink"
    ),
}
"""The options of ``view`` over its ``ViewConfig`` (starts checked in ``run`` against the candidate set)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``view``."""
    parser.add_argument("file", type=Path, help="candidate set (.npz)")
    add_options(parser, OPTIONS, ViewConfig)


def run_trainer(run: Path, cs: CandidateSet) -> Trainer:
    """The run's trainer at its newest checkpoint; ``InputError`` when it was trained on another set than ``cs``."""
    from grasp_affordance.runs import load_trainer

    trainer = load_trainer(run)
    if trainer.candidates_sha256 != cs.content_hash():
        trainer.close()
        theirs = trainer.config.candidates or "the shipped set of its task"
        raise InputError(f"run {str(run)!r} was trained on another candidate set ({theirs})")
    return trainer


def picture_starts(cs: CandidateSet, n: int = PICTURE_STARTS) -> list[int]:
    """``n`` starts spread over the set, half on the moving part and half on fixed parts where both exist."""
    moving, fixed = np.flatnonzero(cs.on_moving_part), np.flatnonzero(~cs.on_moving_part)
    if len(moving) and len(fixed):
        k = min(len(moving), max(n - len(fixed), n // 2))
        parts = [(moving, k), (fixed, min(len(fixed), n - k))]
    else:
        parts = [(moving if len(moving) else fixed, min(n, len(cs)))]
    picked = [
        rows[np.linspace(0, len(rows) - 1, count).round().astype(int)] for rows, count in parts if count
    ]
    return sorted(int(i) for i in np.unique(np.concatenate(picked)))


class VideoWriter:
    """RGB frames into an MP4 file (OpenCV's writer; robosuite depends on OpenCV), each labelled in a corner."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        import cv2

        self._cv2 = cv2
        self._writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, size)
        if not self._writer.isOpened():
            raise GraspAffordanceError(
                f"OpenCV cannot write an MP4 video to {str(path)!r} here (no mp4v encoder)"
            )

    def write(self, frame: NDArray[np.uint8], label: str) -> None:
        """Append ``frame`` (H, W, 3) RGB with ``label`` drawn on it."""
        cv2 = self._cv2
        bgr = np.ascontiguousarray(frame[..., ::-1])
        cv2.putText(bgr, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        self._writer.write(bgr)

    def close(self) -> None:
        """Finish the file."""
        self._writer.release()


def log_rollouts(
    rec: rr.RecordingStream,
    env: ManipulationTaskEnv,
    frames: FrameRenderer,
    starts: list[int],
    policy: ActionFunction,
    max_steps: int | None,
    video: VideoWriter | None = None,
) -> list[bool]:
    """Camera frames of one rollout per start on ``FRAME_TIMELINE`` (``rollouts/start_<i>``, with its outcome),
    and into ``video`` one start after another; returns whether each succeeded."""
    import rerun as rr

    data = env.robosuite_env.sim.data._data
    outcomes = []
    for start in starts:
        obs, info = env.reset(options={"start": start})
        path, step, done = f"rollouts/start_{start}", 0, False
        while True:
            frame = frames.render(data)
            rec.set_time(FRAME_TIMELINE, sequence=step)
            rec.log(path, rr.Image(frame).compress(jpeg_quality=85))
            if video is not None:
                video.write(frame, f"start {start}, step {step}" + (", success" if info["success"] else ""))
            if done or (max_steps is not None and step >= max_steps):
                break
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done, step = terminated or truncated, step + 1
        outcome = "succeeded" if info["success"] else "did not succeed"
        rec.log(f"{path}/outcome", rr.TextDocument(f"start {start} {outcome} after {step} steps"))
        outcomes.append(bool(info["success"]))
    return outcomes


def write_picture(path: Path, env: ManipulationTaskEnv, frames: FrameRenderer, starts: list[int]) -> None:
    """A PNG of the camera at each start once the gripper has closed, two per row (written atomically)."""
    from matplotlib.image import imsave

    from grasp_affordance.atomic import atomic_path

    data = env.robosuite_env.sim.data._data
    images = []
    for start in starts:
        env.reset(options={"start": start})
        images.append(frames.render(data))
    blank = np.full_like(images[0], 255)
    rows = [
        np.concatenate([*images[i : i + 2], *[blank] * (i + 2 - len(images))][:2], axis=1)
        for i in range(0, len(images), 2)
    ]
    with atomic_path(path) as tmp:
        imsave(tmp, np.concatenate(rows, axis=0))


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
    from grasp_affordance.viz import ObjectLogger, close_recording, open_recording

    cfg = apply(ViewConfig(), given(args, OPTIONS), OPTIONS)
    cs = CandidateSet.load(args.file)
    bad = [i for i in cfg.rollouts if not 0 <= i < len(cs)]
    if bad:
        raise InputError(f"--rollouts starts must lie in [0, {len(cs)}), got {bad}")
    for path in (cfg.picture, cfg.video):
        if path is not None:
            check_writable(path)
    starts = list(cfg.rollouts or (picture_starts(cs) if cfg.video is not None else []))
    with contextlib.ExitStack() as held:
        trainer: Trainer | None = None
        probability: NDArray[np.float64] | None = None
        if cfg.run is not None:
            trainer = run_trainer(cfg.run, cs)
            held.callback(trainer.close)
            probability = np.asarray(
                trainer.learner.probability(trainer.start_observations), dtype=np.float64
            )
        env: ManipulationTaskEnv | None = None
        if starts or cfg.picture is not None:
            if trainer is not None:  # the run's own env: its task and success test
                env = trainer.env.unwrapped  # type: ignore[assignment]
            else:
                from grasp_affordance.envs import ManipulationTaskEnv, task_of_candidates

                env = ManipulationTaskEnv(task_of_candidates(cs.metadata), candidates=cs)
                held.callback(env.close)
        video = None
        if cfg.video is not None and env is not None:
            # Entered last, so it is finished first (released, then renamed into place) when all went well.
            tmp_video = held.enter_context(atomic_path(cfg.video))
            video = VideoWriter(tmp_video, ROLLOUT_FRAME_PX, float(env.metadata["render_fps"]))
            held.callback(video.close)
        sink: contextlib.AbstractContextManager[Path | None] = contextlib.nullcontext()
        out_text = "a spawned viewer"
        if not cfg.spawn:
            out = cfg.out if cfg.out is not None else DEFAULT_OUT_DIR / f"{args.file.stem}.rrd"
            check_writable(out)
            sink, out_text = atomic_path(out), str(out)
        with sink as tmp:
            rec = open_recording("grasp_affordance_view", out=tmp, spawn=cfg.spawn)
            ObjectLogger(rec, cs.scene_object())
            log_candidates(rec, cs, probability)
            outcomes: list[bool] = []
            if starts and env is not None:
                from grasp_affordance.envs import pregrasp_action

                hold = pregrasp_action().astype(np.float32)
                policy: ActionFunction = trainer.greedy if trainer is not None else (lambda obs: hold)
                with _frames(env, ROLLOUT_FRAME_PX) as frames:
                    outcomes = log_rollouts(rec, env, frames, starts, policy, cfg.rollout_steps, video)
            close_recording(rec)
        if cfg.picture is not None and env is not None:
            starts = list(cfg.rollouts) or picture_starts(cs)
            with _frames(env, PICTURE_FRAME_PX) as frames:
                write_picture(cfg.picture, env, frames, starts)
            print(f"picture of starts {', '.join(map(str, starts))} -> {cfg.picture}")
    colour = "learned initiation probability" if probability is not None else "moving (green) / fixed (red)"
    print(f"{len(cs)} starts, {cs.n_grasps} grasps, coloured by {colour} -> {out_text}")
    if outcomes:
        print(
            f"rollouts from starts {', '.join(map(str, starts))}: {sum(outcomes)} of {len(outcomes)} succeeded"
        )
    if cfg.video is not None:
        print(f"video of the rollouts -> {cfg.video}")
    return 0


@contextlib.contextmanager
def _frames(env: ManipulationTaskEnv, size: tuple[int, int]) -> Iterator[FrameRenderer]:
    from grasp_affordance.envs import CameraConfig, FrameRenderer

    camera = CameraConfig(width=size[0], height=size[1])
    task = env.robosuite_env
    frames = FrameRenderer(
        task.sim.model._model, task.reader.object_body_id, task.reader.grip_site_id, camera
    )
    try:
        yield frames
    finally:
        frames.close()
