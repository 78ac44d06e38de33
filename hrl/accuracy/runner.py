"""``run_accuracy``: an accuracy experiment written as a run directory (the same shape as every runner's).

::

    RUN/config.json                 runner "hrl-accuracy" and the full AccuracyConfig
    RUN/metrics.csv                 one row per episode: accuracy, true_size, predicted_size, per option, losses, max_rss_gib
    RUN/checkpoints/ckpt_*.pt       policy, initiation learners, random streams
    RUN/initiation/ep_*.npz         per-start decisions, scores and IVF values (``snapshot``)
    RUN/summary.json                written last, with the memory plan (replay capacities in use, GiB per part)
"""

from __future__ import annotations

import contextlib
import os
import resource
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.learning.networks import set_torch_threads
from grasp_affordance.runs.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from grasp_affordance.runs.config import config_from_dict, config_to_dict
from grasp_affordance.runs.loop import run_episodes
from grasp_affordance.runs.rundir import RunDir
from hrl.accuracy.config import AccuracyConfig
from hrl.accuracy.experiment import AccuracyExperiment

RUNNER = "hrl-accuracy"
"""The ``runner`` name in ``config.json``."""
SNAPSHOT_DIR = "initiation"
"""Run sub-folder of the initiation snapshots."""
SUMMARY_WINDOW = 10
"""The summary's ``*_last`` values average this many final episodes."""


def snapshot_path(run: RunDir, episode: int) -> Path:
    """Where the initiation snapshot taken after ``episode`` lives."""
    return run.cache(SNAPSHOT_DIR) / f"ep_{episode:07d}.npz"


def list_snapshots(run: RunDir) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every snapshot of a run, oldest first."""
    folder = run.cache(SNAPSHOT_DIR)
    if not folder.is_dir():
        return []
    return sorted((int(p.stem.split("_")[1]), p) for p in folder.glob("ep_*.npz"))


def max_rss_gib() -> float:
    """Peak resident memory of this process so far [GiB] (Linux reports ``ru_maxrss`` in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / float(1 << 20)


def load_config(run: RunDir) -> AccuracyConfig:
    """The ``AccuracyConfig`` a run directory was written with."""
    if run.runner != RUNNER:
        raise InputError(f"{str(run.path)!r} was written by runner {run.runner!r}, not {RUNNER!r}")
    return config_from_dict(AccuracyConfig, run.config())


def _open(cfg: AccuracyConfig, out: Path, resume: bool) -> RunDir:
    if not (resume and (out / "config.json").is_file()):
        return RunDir.create(out, RUNNER, config_to_dict(cfg))
    run = RunDir.open(out)
    stored = load_config(run)
    diff = run.differences(config_to_dict(cfg), ignore=("episodes",))
    if diff:
        raise InputError(f"--resume with settings that differ from the stored run: {', '.join(diff)}")
    latest = latest_checkpoint(run.checkpoints)
    if latest is not None and cfg.episodes < latest[0]:
        raise InputError(
            f"the run has done {latest[0]} episodes (its last checkpoint); episodes must be at least that, "
            f"got {cfg.episodes}"
        )
    if cfg.episodes != stored.episodes:
        run.write_config(RUNNER, config_to_dict(cfg))
    return run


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
    out = Path(out)
    with contextlib.ExitStack() as held:
        # The run is held (RunDir.lock) before anything in it changes, so a second process is refused.
        existing = resume and (out / "config.json").is_file()
        if existing:
            held.enter_context(RunDir.open(out).lock())
        run = _open(cfg, out, resume)
        if not existing:
            held.enter_context(run.lock())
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
