"""``grasp-affordance train``: train a task's skill and its initiation learner into a run directory.

With no arguments at all it runs the embedded default: a short real training of DOOR from the shipped
candidates (weighted classifier with count bonus, 40 episodes, a 10-start evaluation subset; a few minutes
on two CPU cores) into ``runs/default``, continued there if it exists. Every run ends with a summary table and
a PNG of its curves (``training.png`` in the run directory). ``--rerun FILE.rrd`` records, while training,
each start's initiation probability at its grasp position, the episode outcomes and now and then a rollout.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from grasp_affordance.errors import InputError

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.runs import EpisodeEvent, EvaluationEvent, RolloutEvent, TrainConfig

DEFAULT_OUT = "runs/default"
DEFAULT_RUN: dict[str, Any] = {
    "task": "door",
    "learner": "weighted",
    "optimism": "count",
    "episodes": 40,
    "eval_every": 20,
    "eval_starts": 10,
    "checkpoint_every": 20,
}
"""The embedded default run (the arguments it stands for)."""

# CLI option -> (TrainConfig field, or "td3.<field>"), type, help
OPTIONS: dict[str, tuple[str, type, str]] = {
    "task": ("task", str, "door, lever or slide"),
    "learner": ("learner", str, "random, binary, ivf or weighted"),
    "optimism": ("optimism", str, "none, count or competence"),
    "seed": ("seed", int, "seed of everything"),
    "episodes": ("episodes", int, "training episodes (a resumed run may raise it)"),
    "eval_every": ("eval_every", int, "evaluate every this many episodes"),
    "eval_starts": (
        "eval_starts",
        int,
        "evaluate on a fixed random subset of this many starts (default all)",
    ),
    "candidates": ("candidates", str, "candidate .npz file (default: the shipped candidates/<task>.npz)"),
    "reward": ("reward", str, "progress or dense"),
    "count_key": ("count_key", str, "count bonus per 'start' or per 'grasp'"),
    "checkpoint_every": ("checkpoint_every", int, "checkpoint every this many episodes"),
    "device": ("device", str, "cpu or cuda"),
    "threads": ("torch_threads", int, "torch threads"),
    "max_episode_steps": ("max_episode_steps", int, "horizon override in env steps (smoke runs)"),
    "learning_starts": ("td3.learning_starts", int, "env steps of random actions before TD3 updates"),
    "batch_size": ("td3.batch_size", int, "TD3 batch size"),
    "buffer_size": ("td3.buffer_size", int, "TD3 replay capacity"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``train``; every one defaults to the run's stored value with --resume."""
    for option, (_, kind, help_text) in OPTIONS.items():
        parser.add_argument(
            f"--{option.replace('_', '-')}", dest=option, type=kind, default=None, help=help_text
        )
    parser.add_argument(
        "--out", default=None, help="run directory (default runs/<task>_<learner>_<optimism>_s<seed>)"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    parser.add_argument(
        "--rerun", metavar="FILE.rrd", default=None, help="also record a rerun view of the run"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_config(given: dict[str, Any], base: TrainConfig | None) -> TrainConfig:
    """``base`` (or the defaults) with the options in ``given`` (keyed like ``OPTIONS``) applied."""
    from grasp_affordance.runs import TrainConfig, config_from_dict, config_to_dict

    data = config_to_dict(base if base is not None else TrainConfig())
    for option, value in given.items():
        field, _, _ = OPTIONS[option]
        if field.startswith("td3."):
            data["td3"][field.removeprefix("td3.")] = value
        else:
            data[field] = value
    return config_from_dict(TrainConfig, data)


def run(args: argparse.Namespace) -> int:
    from grasp_affordance.plots import figure_run
    from grasp_affordance.runs import CONFIG_FILE, format_table, load_candidates, stored_config, train

    given = {option: getattr(args, option) for option in OPTIONS if getattr(args, option) is not None}
    out, resume = args.out, args.resume
    if not given and out is None and not resume and args.rerun is None:
        given, out = dict(DEFAULT_RUN), DEFAULT_OUT
        resume = (Path(out) / CONFIG_FILE).is_file()
        print(f"no arguments: the default run ({', '.join(f'{k}={v}' for k, v in given.items())}) into {out}")
    if resume and out is None:
        raise InputError("--resume needs --out RUN_DIR, the run to continue")
    config = build_config(given, stored_config(out) if resume else None)
    out = out or f"runs/{config.name}"
    hooks = RerunHook(args.rerun, load_candidates(config)) if args.rerun else None
    result = train(config, out, resume=resume, hooks=hooks, progress=not args.no_progress)
    rows = [{"metric": k, "value": v} for k, v in result.summary.items()]
    print(format_table(rows))
    figure = figure_run(
        result.run.path, result.run.path / "training.png", window=max(1, config.episodes // 10)
    )
    print(f"run directory: {result.run.path}\nplot: {figure}")
    if args.rerun:
        print(f"rerun recording: {args.rerun}")
    return 0


class RerunHook:
    """A ``TrainHooks`` that logs a run to a rerun ``.rrd`` file (written atomically when the run ends or is interrupted).

    Timeline ``episode``: ``initiation/grasps`` (points at every start's grasp position, coloured from red,
    probability 0, to green, probability 1), ``episode/*`` scalars and ``eval/*`` scalars. Every
    ``rollout_every`` episodes, ``rollout/eef_path`` (the grip site's path) and ``rollout/joints/j<i>`` (arm
    joint angles over the timeline ``step``).
    """

    def __init__(
        self, path: str | os.PathLike[str], candidates: CandidateSet, rollout_every: int = 10
    ) -> None:
        import rerun as rr

        from grasp_affordance.atomic import atomic_path

        if not str(path).endswith(".rrd"):
            raise InputError(f"--rerun expects a .rrd file name, got {str(path)!r}")
        if rollout_every < 1:
            raise InputError(f"rollout_every must be at least 1, got {rollout_every}")
        self.rr = rr
        self.rollout_every = rollout_every
        self.positions = candidates.T_world_grasp[:, :3, 3]
        self._exit = contextlib.ExitStack()
        tmp = self._exit.enter_context(atomic_path(path))
        self.rec = rr.RecordingStream("grasp_affordance_train")
        self.rec.save(tmp)
        self.rec.log("initiation/grasp_index", rr.AnyValues(grasp_index=candidates.grasp_index), static=True)

    def _colors(self, p: Any) -> Any:
        import numpy as np

        p = np.clip(np.asarray(p, dtype=np.float64), 0.0, 1.0)
        return np.stack([255 * (1 - p), 255 * p, np.full_like(p, 40)], axis=1).astype(np.uint8)

    def on_episode(self, event: EpisodeEvent) -> None:
        rr, rec = self.rr, self.rec
        rec.set_time("episode", sequence=event.episode)
        rec.log(
            "initiation/grasps",
            rr.Points3D(self.positions, colors=self._colors(event.probabilities), radii=0.004),
        )
        for key in ("success", "return", "length", "score", "probability", "object_qpos_max"):
            rec.log(f"episode/{key}", rr.Scalars(float(event.row[key])))

    def on_evaluation(self, event: EvaluationEvent) -> None:
        self.rec.set_time("episode", sequence=event.episode)
        for key in ("accuracy", "true_size", "predicted_size", "success_rate"):
            self.rec.log(f"eval/{key}", self.rr.Scalars(float(event.row[key])))

    def on_rollout(self, event: RolloutEvent) -> None:
        if event.episode % self.rollout_every:
            return
        import numpy as np

        from grasp_affordance.envs import OBSERVATION_LAYOUT, arm_qpos_from_obs

        rr, rec = self.rr, self.rec
        traj = event.trajectory
        states = np.concatenate([traj.observations[:1], traj.next_observations])
        rec.set_time("episode", sequence=event.episode)
        eef = states[:, OBSERVATION_LAYOUT["eef_pos"]]
        color = (40, 200, 40) if traj.success else (220, 60, 60)
        rec.log("rollout/eef_path", rr.LineStrips3D([eef], colors=[color], radii=0.002))
        q = arm_qpos_from_obs(states)
        steps = rr.TimeColumn("step", sequence=np.arange(len(states)))
        for j in range(q.shape[1]):
            rec.send_columns(
                f"rollout/joints/j{j + 1}", indexes=[steps], columns=rr.Scalars.columns(scalars=q[:, j])
            )

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
        self._exit.close()
