"""``RerunHook``: a training run as a rerun recording, to an ``.rrd`` file and/or live to a viewer.

Static: the task's object and table (rebuilt from the candidate set's scene record) and the arm's link
meshes. Timeline ``episode``: ``world/initiation/starts`` (a point at every start's grasp position, coloured
red → green by its learned initiation probability), ``episode/*`` and ``eval/*`` scalars, and every
``rollout_every`` episodes the rollout's grip-site path ``world/rollout/eef_path``. Timeline ``env_step``
(run-wide): that rollout's arm and finger poses as they were, the object's moving geoms at its joint position,
and the ``rollout/joints/j<i>`` [rad], ``rollout/fingers/{left,right}`` [m] and ``rollout/object_joint``
([rad] or [m]) scalars.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.viz.object_log import ObjectLogger
from grasp_affordance.viz.recording import WORLD, close_recording, open_recording
from grasp_affordance.viz.scene_log import ArmLogger, probability_colors

if TYPE_CHECKING:  # the runner's package loads torch, which a view without training does not need
    from grasp_affordance.runs.hooks import EpisodeEvent, EvaluationEvent, RolloutEvent

STEP_TIMELINE = "env_step"
"""Run-wide sequence timeline of env steps, on which rollouts are logged."""
EPISODE_TIMELINE = "episode"
"""Sequence timeline of training episodes."""
_EPISODE_SCALARS = ("success", "return", "length", "score", "probability", "object_qpos_max")
_EVAL_SCALARS = ("accuracy", "true_size", "predicted_size", "score_weighted_success")


class RerunHook:
    """A ``TrainHooks`` (by its four methods) that records a run to ``out`` and/or a viewer.

    The file is written under a temporary name and renamed into place when the run ends or is interrupted, so
    a crash leaves no half-written recording; a viewer (spawned, or running at ``connect``) sees the run as it
    trains.
    """

    def __init__(
        self,
        candidates: CandidateSet,
        out: str | os.PathLike[str] | None = None,
        spawn: bool = False,
        connect: str | None = None,
        rollout_every: int = 10,
    ) -> None:
        from grasp_affordance.atomic import atomic_path

        if out is not None and Path(out).suffix != ".rrd":
            raise InputError(f"--rerun expects a .rrd file name, got {str(out)!r}")
        if rollout_every < 1:
            raise InputError(f"rollout_every must be at least 1, got {rollout_every}")
        self.rollout_every = rollout_every
        self.positions = candidates.T_world_grasp[:, :3, 3]
        with contextlib.ExitStack() as stack:  # on a failure below, the temporary file goes again
            tmp = stack.enter_context(atomic_path(out)) if out is not None else None
            self.rec = open_recording("grasp_affordance_train", out=tmp, spawn=spawn, connect=connect)
            self.object: ObjectLogger | None = None
            self.object_missing: str | None = None
            """Why the object is not in the recording, when it is not (for the caller to tell)."""
            try:
                self.object = ObjectLogger(self.rec, candidates.scene_object())
            except InputError as exc:
                self.object_missing = str(exc)
            self._exit = stack.pop_all()
        self.arm: ArmLogger | None = None

    def on_episode(self, event: EpisodeEvent) -> None:
        self.rec.set_time(EPISODE_TIMELINE, sequence=event.episode)
        colors = probability_colors(event.probabilities)
        self.rec.log(f"{WORLD}/initiation/starts", rr.Points3D(self.positions, colors=colors, radii=0.004))
        for key in _EPISODE_SCALARS:
            self.rec.log(f"episode/{key}", rr.Scalars(float(event.row[key])))

    def on_evaluation(self, event: EvaluationEvent) -> None:
        self.rec.set_time(EPISODE_TIMELINE, sequence=event.episode)
        for key in _EVAL_SCALARS:
            self.rec.log(f"eval/{key}", rr.Scalars(float(event.row[key])))

    def on_rollout(self, event: RolloutEvent) -> None:
        if event.episode % self.rollout_every:
            return
        from grasp_affordance.envs import OBSERVATION_LAYOUT, arm_qpos_from_obs

        traj = event.trajectory
        # Trajectories hold any observation dtype (pixels too); a manipulation rollout's are vectors of floats.
        states = np.concatenate([traj.observations[:1], traj.next_observations], dtype=np.float64)
        self.rec.set_time(EPISODE_TIMELINE, sequence=event.episode)
        color = (40, 180, 80) if traj.success else (200, 60, 50)
        eef = states[:, OBSERVATION_LAYOUT["eef_pos"]]
        self.rec.log(f"{WORLD}/rollout/eef_path", rr.LineStrips3D([eef], colors=[color], radii=0.002))
        q = arm_qpos_from_obs(states)
        fingers = states[:, OBSERVATION_LAYOUT["gripper_qpos"]]
        joint = states[:, OBSERVATION_LAYOUT["object_joint_pos"]][:, 0]
        if self.arm is None:
            self.arm = ArmLogger(self.rec)
        self.arm.log_timeline(q, STEP_TIMELINE, first_step=event.first_step, finger_qpos_m=fingers)
        if self.object is not None:
            self.object.log_joint_timeline(joint, STEP_TIMELINE, first_step=event.first_step)
        steps = [rr.TimeColumn(STEP_TIMELINE, sequence=event.first_step + np.arange(len(states)))]
        scalars = {f"rollout/joints/j{j + 1}": q[:, j] for j in range(q.shape[1])}
        scalars |= {"rollout/fingers/left": fingers[:, 0], "rollout/fingers/right": fingers[:, 1]}
        scalars["rollout/object_joint"] = joint
        for path, values in scalars.items():
            self.rec.send_columns(path, steps, rr.Scalars.columns(scalars=values))

    def close(self) -> None:
        close_recording(self.rec)
        self._exit.close()


__all__ = ["EPISODE_TIMELINE", "STEP_TIMELINE", "RerunHook"]
