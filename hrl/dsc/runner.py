"""``run_dsc``: a robust-DSC run written as a run directory (the same shape as every runner's), run by the run
engine (``grasp_affordance.runs.engine``) as the Experiment :class:`DSCRunner`.

::

    RUN/config.json            runner "hrl-dsc" and the full DSCConfig
    RUN/metrics.csv            one row per episode: start, success, steps, options, each option's initiation-set
                               size, evaluation success (every eval_every episodes), learning metrics, and on
                               the ant the fraction of steps with its torso upside down
    RUN/episodes/ep_*.npz      per episode: the agent's xy path, its executions (option, subgoal, outcome), each
                               option's probability over an xy grid and its subgoals (the views read these)
    RUN/checkpoints/ckpt_*.pt  policy, replay, IVF, options, random streams
    RUN/summary.json           written last
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning.networks import set_torch_threads
from grasp_affordance.runs.engine import RunKind, Wrapper, run_experiment
from grasp_affordance.runs.metrics import max_rss_gib
from grasp_affordance.runs.rundir import RunDir
from hrl.antmaze import AntMazeTask, GoalTask, PointMazeTask, upside_down
from hrl.dsc.chain import SkillChain
from hrl.dsc.config import DSCConfig
from hrl.dsc.episode import EpisodeResult, run_episode
from hrl.dsc.regions import free_grid_xy, grid_states, initiation_sizes, region_probabilities
from hrl.dsc.snapshot import Snapshot

RUNNER = "hrl-dsc"
"""The ``runner`` name in ``config.json``."""
DSC = RunKind(RUNNER, DSCConfig, {"refit": "execution", "antmaze": {"robot": "gymnasium"}})
"""The DSC runs' entry in ``config.json``; runs written before the per-episode refit refitted the executed
option after each execution, on gymnasium's ant."""
SNAPSHOT_DIR = "episodes"
"""Run sub-folder of the per-episode snapshots."""
SUMMARY_EVALS = 10
"""The summary's success is the mean of this many final evaluations."""

EpisodeLog = Callable[[int, Mapping[str, float], EpisodeResult], None]
"""``log(episode, row, result)``, called once the episode's row is on disk."""


def make_task(cfg: DSCConfig) -> GoalTask:
    """The task ``cfg.env`` names."""
    if cfg.env == "antmaze-medium":
        return AntMazeTask(cfg.antmaze)
    return PointMazeTask(cfg.pointmaze)


def snapshot_file(run: RunDir, episode: int) -> Path:
    """Where the snapshot taken after ``episode`` lives (:meth:`DSCExperiment.snapshot`)."""
    return run.episode_file(SNAPSHOT_DIR, episode)


def list_snapshots(run: RunDir) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every snapshot of a run, oldest first."""
    return run.episode_files(SNAPSHOT_DIR)


def load_config(run: RunDir) -> DSCConfig:
    """The ``DSCConfig`` a run directory was written with."""
    return DSC.stored(run)


class DSCExperiment:
    """A task, a skill chain, the start-state stream and the grid the initiation sets are measured on."""

    def __init__(self, cfg: DSCConfig) -> None:
        self.cfg = cfg
        self.task = make_task(cfg)
        self.rng = np.random.default_rng([cfg.seed, 1])
        """Draws the training starts and the start noise."""
        self.chain = SkillChain(cfg, self.task.state_dim, self.task.action_dim, self.task.goal_xy, cfg.seed)
        self.true_start = self.task.reset(np.random.default_rng([cfg.seed, 2]))
        """A state at the true start: the chain grows until some option admits it; grids are built from it."""
        self.grid = grid_states(free_grid_xy(self.task.layout, cfg.size_grid_m), self.true_start)
        """States over the maze's free space ``(M, D)`` (``true_start`` moved to each grid point)."""
        self.total_steps = 0
        """Env steps of training episodes so far."""
        self.wall_s = 0.0
        """Seconds spent in episodes so far (over all resumes)."""

    def start(self, n: int) -> Any:
        """Episode ``n``'s start: the true start every ``true_start_every``-th episode, else a free xy."""
        if n % self.cfg.true_start_every == 0:
            return self.task.reset(self.rng)
        margin = (
            self.cfg.antmaze if self.cfg.env == "antmaze-medium" else self.cfg.pointmaze
        ).teleport_margin_m
        xy = self.task.layout.sample_free_xy(self.rng, margin)
        return self.task.reset_at(xy, self.rng)

    def episode(self, n: int) -> tuple[dict[str, float], EpisodeResult, dict[str, NDArray[Any]]]:
        """Train episode ``n`` (and evaluate after it when due): its metrics row, its result and the snapshot
        of the chain after it (:meth:`snapshot`)."""
        began = time.perf_counter()
        state = self.start(n)
        result = run_episode(self.task, self.chain, state, self.true_start, learn=True)
        self.total_steps += result.steps
        row: dict[str, float] = {
            "episode": n,
            "start_x": float(state[0]),
            "start_y": float(state[1]),
            "true_start": float(n % self.cfg.true_start_every == 0),
            "success": float(result.success),
            "steps": float(result.steps),
            "executions": float(len(result.executions)),
            "options": float(len(self.chain.options)),
        }
        if self.cfg.env == "antmaze-medium":
            row["upside_down"] = _upside_down_fraction(result)
        snapshot = self.snapshot(result)
        row.update(initiation_sizes(self.chain, snapshot["probability"]))
        row["eval_success"] = float("nan")
        if n % self.cfg.eval_every == 0:
            evaluation = run_episode(self.task, self.chain, self.task.reset(self.rng), self.true_start, False)
            row["eval_success"] = float(evaluation.success)
            row["eval_steps"] = float(evaluation.steps)
        row.update(result.metrics)
        self.wall_s += time.perf_counter() - began
        row |= {
            "total_steps": float(self.total_steps),
            "replay_size": float(len(self.chain.replay)),
            "wall_s": self.wall_s,
            "max_rss_gib": max_rss_gib(),
        }
        return row, result, snapshot

    def snapshot(self, result: EpisodeResult) -> dict[str, NDArray[Any]]:
        """The episode's path and executions, and every option's probability over the grid and subgoals:
        what the views draw, as named arrays."""
        chain = self.chain
        subgoals = [chain.subgoals(o) for o in chain.options]
        return {
            "path_xy": result.path_xy(),
            "execution_option": np.array([e.option for e in result.executions], dtype=np.int64),
            "execution_goal_xy": np.array([e.goal_xy for e in result.executions]).reshape(-1, 2),
            "execution_success": np.array([e.success for e in result.executions], dtype=bool),
            "execution_bounds": np.cumsum([0] + [len(e) for e in result.executions]).astype(np.int64),
            "grid_xy": self.grid[:, :2].astype(np.float64),
            "probability": region_probabilities(chain, self.grid),
            "gestating": np.array([o.gestating for o in chain.options], dtype=bool),
            "parent": np.array([-1 if o.parent is None else o.parent for o in chain.options], dtype=np.int64),
            "subgoal_xy": np.concatenate(subgoals).reshape(-1, 2),
            "subgoal_option": np.concatenate(
                [
                    np.full(len(g), o.index, dtype=np.int64)
                    for o, g in zip(chain.options, subgoals, strict=True)
                ]
            ),
            "thresholds": np.array([self.cfg.optimistic_threshold, self.cfg.pessimistic_threshold]),
            "goal_xy": chain.goal_xy.copy(),
            "true_start_xy": self.true_start[:2].astype(np.float64),
        }

    def state_dict(self) -> dict[str, Any]:
        """The chain and the counters (the run engine adds :attr:`rng` with the process-wide streams)."""
        return {"chain": self.chain.state_dict(), "total_steps": self.total_steps, "wall_s": self.wall_s}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.chain.load_state_dict(state["chain"])
        self.total_steps = int(state["total_steps"])
        self.wall_s = float(state["wall_s"])


def _upside_down_fraction(result: EpisodeResult) -> float:
    """The fraction of an ant episode's steps that left its torso upside down (an ant on its back rarely
    rights itself, so a high fraction means an episode lost to a flip)."""
    return float(np.mean(upside_down(np.concatenate([e.states[1:] for e in result.executions]))))


class DSCRunner(Wrapper):
    """A :class:`DSCExperiment` as the run engine runs it: its rows, snapshots and summary in ``run``."""

    model: DSCExperiment
    stream = "starts"
    """Checkpoint name of the training starts' stream."""

    def __init__(self, cfg: DSCConfig, run: RunDir, log: EpisodeLog | None = None) -> None:
        self.cfg = cfg
        self.run = run
        self.model = DSCExperiment(cfg)
        self.log = log
        """Told each episode's row and result once they are on disk."""
        self._last: tuple[dict[str, float], EpisodeResult] | None = None

    def run_episode(self, n: int) -> dict[str, str]:
        """Train episode ``n``: its metrics row and the snapshot after it."""
        row, result, snapshot = self.model.episode(n)
        self.run.metrics.append([row])
        Snapshot.from_arrays(n, snapshot).save(snapshot_file(self.run, n))
        self._last = row, result
        return {"options": f"{row['options']:.0f}", "success": f"{row['success']:.0f}"}

    def after_episode(self, n: int) -> None:
        """Log the episode."""
        if self.log is not None and self._last is not None:
            self.log(n, *self._last)

    def summary(self) -> dict[str, Any]:
        """Episodes, the mean of the last :data:`SUMMARY_EVALS` evaluations, training success, options, speed."""
        cols = self.run.metrics.read_columns()
        evals = cols.get("eval_success", np.zeros(0))
        evals = evals[~np.isnan(evals)]
        steps = cols.get("total_steps", np.zeros(1))
        wall = cols.get("wall_s", np.ones(1))
        last_evals = float(np.mean(evals[-SUMMARY_EVALS:])) if len(evals) else None
        return {
            "name": self.cfg.name,
            "episodes": int(cols["episode"][-1]) if len(cols.get("episode", [])) else 0,
            f"eval_success_last{SUMMARY_EVALS}": last_evals,
            "train_success": float(np.mean(cols["success"])) if len(cols.get("success", [])) else None,
            "options": int(cols["options"][-1]) if len(cols.get("options", [])) else 0,
            "total_steps": int(steps[-1]),
            "env_steps_per_s": float(steps[-1] / max(wall[-1], 1e-9)),
        }

    def close(self) -> None:
        """Close the task."""
        self.model.task.close()


def run_dsc(
    cfg: DSCConfig,
    out: str | os.PathLike[str],
    resume: bool = False,
    log: EpisodeLog | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run (or with ``resume``, continue from its last checkpoint) robust DSC into ``out``; returns the summary.
    Ctrl-C or SIGTERM finishes the episode under way, checkpoints and raises ``KeyboardInterrupt``."""
    set_torch_threads(cfg.torch_threads)
    return run_experiment(DSC, cfg, out, resume, lambda run: DSCRunner(cfg, run, log), progress).summary


def run_dsc_job(cfg: DSCConfig, out: Path) -> Mapping[str, Any]:
    """The sweep's run function: start the run at ``out``, or resume it from its last checkpoint."""
    return run_dsc(cfg, out, resume=RunDir(out).exists)


__all__ = [
    "DSC",
    "RUNNER",
    "SNAPSHOT_DIR",
    "DSCExperiment",
    "DSCRunner",
    "EpisodeLog",
    "list_snapshots",
    "load_config",
    "make_task",
    "run_dsc",
    "run_dsc_job",
    "snapshot_file",
]
