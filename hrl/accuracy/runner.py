"""``run_accuracy``: an accuracy experiment written as a run directory (the same shape as every runner's).

::

    RUN/config.json                 runner "hrl-accuracy" and the full AccuracyConfig
    RUN/metrics.csv                 one row per episode: accuracy, true_size, predicted_size, per option, losses, max_rss_gib
    RUN/checkpoints/ckpt_*.pt       policy, initiation learners, random streams
    RUN/initiation/ep_*.npz         per-start decisions, scores and IVF values (``snapshot``)
    RUN/summary.json                written last, with the memory plan (replay capacities in use, GiB per part)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from grasp_affordance.atomic import atomic_path
from grasp_affordance.learning.networks import set_torch_threads
from grasp_affordance.runs.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from grasp_affordance.runs.loop import run_episodes
from grasp_affordance.runs.rundir import RunDir
from hrl.accuracy.config import AccuracyConfig
from hrl.accuracy.experiment import AccuracyExperiment
from hrl.run_dir import episode_file, episode_files, held_run, load_run_config, max_rss_gib

RUNNER = "hrl-accuracy"
"""The ``runner`` name in ``config.json``."""
SNAPSHOT_DIR = "initiation"
"""Run sub-folder of the initiation snapshots."""
SUMMARY_WINDOW = 10
"""The summary's ``*_last`` values average this many final episodes."""


def snapshot_path(run: RunDir, episode: int) -> Path:
    """Where the initiation snapshot taken after ``episode`` lives."""
    return episode_file(run, SNAPSHOT_DIR, episode)


def list_snapshots(run: RunDir) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every snapshot of a run, oldest first."""
    return episode_files(run, SNAPSHOT_DIR)


def load_config(run: RunDir) -> AccuracyConfig:
    """The ``AccuracyConfig`` a run directory was written with."""
    return load_run_config(run, RUNNER, AccuracyConfig)


def _summary(run: RunDir, cfg: AccuracyConfig) -> dict[str, Any]:
    cols = run.metrics.read_columns()
    last = {k: float(v[-1]) for k, v in cols.items() if len(v)}
    tail = {
        f"{k}_last{SUMMARY_WINDOW}": float(np.nanmean(cols[k][-SUMMARY_WINDOW:]))
        for k in ("accuracy", "true_size", "predicted_size")
        if k in cols
    }
    return {"name": cfg.name, "episodes": int(last.get("episode", 0)), "final": last, **tail}


def run_accuracy(
    cfg: AccuracyConfig,
    out: str | os.PathLike[str],
    resume: bool = False,
    log: Callable[[int, Mapping[str, float]], None] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run (or with ``resume``, continue from its last checkpoint) the experiment into ``out``.

    ``log(episode, row)`` is called after each episode's row is on disk. Ctrl-C or SIGTERM finishes the
    sweep under way, checkpoints and raises ``KeyboardInterrupt`` (:func:`grasp_affordance.runs.run_episodes`).
    Returns the summary.
    """
    set_torch_threads(cfg.torch_threads)
    # Built first: a budget the buffers cannot fit is an InputError before anything is written.
    experiment = AccuracyExperiment(cfg)
    with held_run(cfg, Path(out), resume, RUNNER) as run:
        return _run(experiment, run, cfg, resume, log, progress)


def _run(
    experiment: AccuracyExperiment,
    run: RunDir,
    cfg: AccuracyConfig,
    resume: bool,
    log: Callable[[int, Mapping[str, float]], None] | None,
    progress: bool,
) -> dict[str, Any]:
    done = 0
    found = latest_checkpoint(run.checkpoints) if resume else None
    if found is not None:
        done, path = found
        experiment.load_state_dict(load_checkpoint(path))
    run.metrics.truncate(done)
    run.clear_summary()

    def episode(n: int) -> dict[str, str]:
        row: dict[str, float] = {"episode": n, **experiment.episode(), "max_rss_gib": max_rss_gib()}
        run.metrics.append([row])
        if n == 1 or n % cfg.snapshot_every == 0 or n == cfg.episodes:
            path = snapshot_path(run, n)
            path.parent.mkdir(exist_ok=True)
            with atomic_path(path) as tmp, open(tmp, "wb") as f:
                np.savez_compressed(f, allow_pickle=False, **experiment.snapshot())
        if log is not None:
            log(n, row)
        return {k: f"{row[k]:.2f}" for k in ("accuracy", "true_size", "predicted_size")}

    def save(n: int) -> None:
        save_checkpoint(run.checkpoints, n, experiment.state_dict(), cfg.keep_checkpoints)

    run_episodes(done, cfg.episodes, episode, save, cfg.checkpoint_every, progress=progress)
    summary = {**_summary(run, cfg), "memory": experiment.memory.as_dict()}
    run.write_summary(summary)
    return summary


def run_accuracy_job(cfg: AccuracyConfig, out: Path) -> Mapping[str, Any]:
    """The sweep's run function: start the run at ``out``, or resume it from its last checkpoint."""
    return run_accuracy(cfg, out, resume=True)


__all__ = [
    "RUNNER",
    "SNAPSHOT_DIR",
    "list_snapshots",
    "load_config",
    "max_rss_gib",
    "run_accuracy",
    "run_accuracy_job",
    "snapshot_path",
]
