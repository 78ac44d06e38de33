"""Whole-process training throughput against an earlier commit, measured side by side in one benchmark run.

The workload is one ``grasp-affordance train`` process, start-up to exit: LEVER, the ``random`` learner, 60
episodes, evaluation cut to one start (the earlier code always evaluates after the last episode). The earlier
commit's package is exported from this checkout's git history into a temporary folder and run there with the
same Python and libraries; the current code runs with ``--updates worker``, once with an empty start cache
(``cold``) and once with the cache that run left (``warm``), and once ``--updates inline`` (warm). The figure
of each is agent steps over the process's wall time. Target: at least 2.5 times the earlier commit, checked for
the warm run (a machine that has trained on the set before) and for the cold one (its first run: the compiled
model and the 250 start observations are made from scratch).
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import grasp_affordance
from grasp_affordance.errors import InputError

BASELINE_COMMIT = "a99cc0b"
"""The commit the throughput issue measured (73 steps/s, one core busy)."""
TARGET_RATIO = 2.5
"""The current code's whole-process steps per second over the baseline's."""


@dataclass(frozen=True)
class ProcessRun:
    """One training process, timed from launch to exit."""

    label: str
    """What ran."""
    wall_s: float
    """Launch to exit [s]."""
    steps: int
    """Agent steps it trained."""
    startup_s: float | None
    """Its own report of the start-up, where the code reports one [s]."""

    @property
    def steps_per_s(self) -> float:
        """Agent steps per wall-clock second, start-up included."""
        return self.steps / self.wall_s


@dataclass(frozen=True)
class WorkloadResult:
    """The baseline and the current code on the same workload."""

    task: str
    """Task of the workload."""
    episodes: int
    """Episodes per run."""
    baseline_commit: str
    """Commit of the baseline."""
    runs: tuple[ProcessRun, ...]
    """Baseline first, then the current code's runs."""

    @property
    def ratio(self) -> float:
        """Warm-cache worker run over the baseline, in steps per second."""
        return self.runs[2].steps_per_s / self.runs[0].steps_per_s

    @property
    def cold_ratio(self) -> float:
        """Cold-cache worker run over the baseline, in steps per second."""
        return self.runs[1].steps_per_s / self.runs[0].steps_per_s

    def as_dict(self) -> dict[str, Any]:
        """The figures as a plain dict."""
        return {**asdict(self), "ratio": self.ratio, "cold_ratio": self.cold_ratio}

    def format(self) -> str:
        """The figures and the target check as text."""
        lines = [
            f"workload: {self.task}, random learner, {self.episodes} episodes, one whole process each "
            f"(start-up included)"
        ]
        for r in self.runs:
            start = "" if r.startup_s is None else f", start-up {r.startup_s:5.2f} s"
            lines.append(
                f"  {r.label:34s} {r.steps:6d} steps in {r.wall_s:6.1f} s = {r.steps_per_s:6.1f} steps/s{start}"
            )
        for name, ratio in (("warm", self.ratio), ("cold", self.cold_ratio)):
            met = "met" if ratio >= TARGET_RATIO else "NOT met"
            lines.append(f"  current ({name}) >= {TARGET_RATIO}x {self.baseline_commit}: {ratio:.2f}x, {met}")
        return "\n".join(lines)


def _export(commit: str, into: Path) -> None:
    root = Path(grasp_affordance.__file__).resolve().parents[1]
    try:
        archive = subprocess.run(
            ["git", "-C", str(root), "archive", "--format=tar", commit, "grasp_affordance", "candidates"],
            check=True,
            capture_output=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        detail = exc.stderr.decode().strip() if isinstance(exc, subprocess.CalledProcessError) else str(exc)
        raise InputError(
            f"cannot export commit {commit!r} from {str(root)!r} ({detail or 'no git'}); the workload benchmark "
            "needs a git clone of grasp-affordance that holds it"
        ) from None
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")


def _train(label: str, cwd: Path, args: list[str], out: Path, cache: Path) -> ProcessRun:
    env = dict(os.environ, PYTHONPATH=str(cwd), XDG_CACHE_HOME=str(cache))
    command = [sys.executable, "-m", "grasp_affordance", "train", *args, "--out", str(out), "--no-progress"]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise InputError(f"the {label} run failed (exit code {done.returncode}): {tail[0]}")
    summary = json.loads((out / "summary.json").read_text())
    return ProcessRun(label, wall, int(summary["total_steps"]), summary.get("startup_s"))


def run_workload_benchmark(
    episodes: int = 60, task: str = "lever", baseline: str = BASELINE_COMMIT, seed: int = 0
) -> WorkloadResult:
    """Train the workload with the ``baseline`` commit and with the current code, one process each."""
    if episodes < 1:
        raise InputError(f"episodes must be >= 1, got {episodes}")
    workload = [
        *("--task", task, "--learner", "random", "--optimism", "none", "--seed", str(seed)),
        *("--episodes", str(episodes), "--eval-every", str(episodes), "--eval-starts", "1"),
    ]
    here = Path(grasp_affordance.__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="ga-workload-") as tmp:
        root = Path(tmp)
        old = root / "baseline"
        _export(baseline, old)
        cache = root / "cache"
        runs = (
            _train(f"commit {baseline}", old, workload, root / "run_baseline", root / "cache_baseline"),
            _train(
                "current, worker, cold start cache",
                here,
                [*workload, "--updates", "worker"],
                root / "cold",
                cache,
            ),
            _train(
                "current, worker, warm start cache",
                here,
                [*workload, "--updates", "worker"],
                root / "warm",
                cache,
            ),
            _train(
                "current, inline, warm start cache",
                here,
                [*workload, "--updates", "inline"],
                root / "inl",
                cache,
            ),
        )
    return WorkloadResult(task, episodes, baseline, runs)


__all__ = ["BASELINE_COMMIT", "TARGET_RATIO", "ProcessRun", "WorkloadResult", "run_workload_benchmark"]
