"""``run_accuracy``: an accuracy experiment written as a run directory (the same shape as every runner's), run
by the run engine (``grasp_affordance.runs.engine``) as the Experiment :class:`AccuracyRunner`.

::

    RUN/config.json                 runner "hrl-accuracy" and the full AccuracyConfig
    RUN/metrics.csv                 one row per episode: accuracy, true_size, predicted_size, per option, losses, max_rss_gib
    RUN/checkpoints/ckpt_*.pt       policy, initiation learners, random streams
    RUN/initiation/ep_*.npz         per-start decisions, scores and IVF values (``snapshot``)
    RUN/summary.json                written last, with the memory plan (replay capacities in use, GiB per part)
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from grasp_affordance.atomic import atomic_path
from grasp_affordance.learning.networks import set_torch_threads
from grasp_affordance.runs.engine import RunKind, Wrapper, run_experiment
from grasp_affordance.runs.metrics import max_rss_gib
from grasp_affordance.runs.rundir import RunDir
from hrl.accuracy.config import AccuracyConfig
from hrl.accuracy.experiment import AccuracyExperiment, SweepProgress

RUNNER = "hrl-accuracy"
"""The ``runner`` name in ``config.json``."""
ACCURACY = RunKind(RUNNER, AccuracyConfig, {"frame_replay": False})
"""The accuracy runs' entry in ``config.json``; runs written before frame replay stored their image rows whole,
and their checkpoints hold them so."""
SNAPSHOT_DIR = "initiation"
"""Run sub-folder of the initiation snapshots."""
SUMMARY_WINDOW = 10
"""The summary's ``*_last`` values average this many final episodes."""


class SweepBar:
    """A second progress bar, under the episodes', for the sweep under way: (start, option) pairs rolled out of
    the sweep's and executions admitted, then, through each update phase, the gradient steps taken of those
    due. The steps are taken inside the learners' ``update``, which reports nothing, so a thread re-reads
    :meth:`AccuracyExperiment.updates_taken` every ``interval`` seconds; it reads counters only, so the run's
    results do not depend on the bar. Pass the object as ``episode``'s ``progress``; :meth:`close` it."""

    def __init__(self, experiment: AccuracyExperiment, interval: float = 1.0) -> None:
        self.experiment = experiment
        self.bar = tqdm(total=0, unit="pair", position=1, leave=False, dynamic_ncols=True, desc="rollouts")
        self._state: SweepProgress | None = None
        self._taken_before = (0, 0)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._interval = interval
        self._ticker = threading.Thread(target=self._tick, name="sweep-bar", daemon=True)
        self._ticker.start()

    def __call__(self, state: SweepProgress) -> None:
        with self._lock:
            if state.pairs_done == 0:
                self.bar.set_description(state.phase, refresh=False)  # reset() redraws the bar
                self.bar.reset(total=state.pairs)
            if self._state is None or state.phase != self._state.phase:
                self._taken_before = self.experiment.updates_taken()
            self._state = state
            self.bar.n = state.pairs_done
            self._show()

    def _show(self) -> None:
        state = self._state
        if state is None:
            return
        postfix = {"executed": str(state.executed)}
        if state.phase != "rollouts":
            which = 0 if state.phase == "policy update" else 1
            taken = self.experiment.updates_taken()[which] - self._taken_before[which]
            postfix["updates"] = f"{taken}/{state.updates_due}"
        self.bar.set_description(state.phase, refresh=False)
        self.bar.set_postfix(postfix, refresh=True)

    def _tick(self) -> None:
        while not self._stop.wait(self._interval):
            with self._lock:
                self._show()

    def close(self) -> None:
        """Stop the thread and clear the bar."""
        self._stop.set()
        self._ticker.join()
        self.bar.close()


def snapshot_path(run: RunDir, episode: int) -> Path:
    """Where the initiation snapshot taken after ``episode`` lives."""
    return run.episode_file(SNAPSHOT_DIR, episode)


def list_snapshots(run: RunDir) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every snapshot of a run, oldest first."""
    return run.episode_files(SNAPSHOT_DIR)


def load_config(run: RunDir) -> AccuracyConfig:
    """The ``AccuracyConfig`` a run directory was written with."""
    return ACCURACY.stored(run)


class AccuracyRunner(Wrapper):
    """An :class:`AccuracyExperiment` as the run engine runs it: its rows, snapshots and summary in ``run``."""

    model: AccuracyExperiment
    stream = "run"
    """Checkpoint name of the rollouts' stream."""

    def __init__(
        self,
        cfg: AccuracyConfig,
        run: RunDir,
        log: Callable[[int, Mapping[str, float]], None] | None = None,
        progress: bool = False,
    ) -> None:
        self.cfg = cfg
        self.run = run
        self.model = AccuracyExperiment(cfg)
        self.log = log
        """Told each episode's row once it is on disk."""
        self.sweep_bar = SweepBar(self.model) if progress else None
        self._row: dict[str, float] = {}

    def run_episode(self, n: int) -> dict[str, str]:
        """One sweep and its updates: the metrics row and, when due, the snapshot after it."""
        row = {"episode": n, **self.model.episode(self.sweep_bar), "max_rss_gib": max_rss_gib()}
        self.run.metrics.append([row])
        if n == 1 or n % self.cfg.snapshot_every == 0 or n == self.cfg.episodes:
            path = snapshot_path(self.run, n)
            path.parent.mkdir(exist_ok=True)
            with atomic_path(path) as tmp, open(tmp, "wb") as f:
                np.savez_compressed(f, allow_pickle=False, **self.model.snapshot())
        self._row = row
        return {k: f"{row[k]:.2f}" for k in ("accuracy", "true_size", "predicted_size")}

    def after_episode(self, n: int) -> None:
        """Log the episode's row."""
        if self.log is not None:
            self.log(n, self._row)

    def summary(self) -> dict[str, Any]:
        """The final row, the means of the last :data:`SUMMARY_WINDOW` episodes and the memory plan."""
        cols = self.run.metrics.read_columns()
        last = {k: float(v[-1]) for k, v in cols.items() if len(v)}
        tail = {
            f"{k}_last{SUMMARY_WINDOW}": float(np.nanmean(cols[k][-SUMMARY_WINDOW:]))
            for k in ("accuracy", "true_size", "predicted_size")
            if k in cols
        }
        return {
            "name": self.cfg.name,
            "episodes": int(last.get("episode", 0)),
            "final": last,
            **tail,
            "memory": self.model.memory.as_dict(),
        }

    def close(self) -> None:
        """Stop the sweep's progress bar."""
        if self.sweep_bar is not None:
            self.sweep_bar.close()


def run_accuracy(
    cfg: AccuracyConfig,
    out: str | os.PathLike[str],
    resume: bool = False,
    log: Callable[[int, Mapping[str, float]], None] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run (or with ``resume``, continue from its last checkpoint) the experiment into ``out``; returns the
    summary.

    ``log(episode, row)`` is called after each episode's row is on disk. ``progress`` shows the episodes on a
    bar and, under it, the sweep under way (:class:`SweepBar`). Ctrl-C or SIGTERM finishes the sweep under way,
    checkpoints and raises ``KeyboardInterrupt``. A budget the buffers cannot fit is an ``InputError`` that
    leaves nothing behind."""
    set_torch_threads(cfg.torch_threads)
    return run_experiment(
        ACCURACY, cfg, out, resume, lambda run: AccuracyRunner(cfg, run, log, progress), progress
    ).summary


def run_accuracy_job(cfg: AccuracyConfig, out: Path) -> Mapping[str, Any]:
    """The sweep's run function: start the run at ``out``, or resume it from its last checkpoint."""
    return run_accuracy(cfg, out, resume=RunDir(out).exists)


__all__ = [
    "ACCURACY",
    "RUNNER",
    "SNAPSHOT_DIR",
    "AccuracyRunner",
    "SweepBar",
    "list_snapshots",
    "load_config",
    "max_rss_gib",
    "run_accuracy",
    "run_accuracy_job",
    "snapshot_path",
]
