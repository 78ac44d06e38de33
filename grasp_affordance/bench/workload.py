"""Whole training processes, start-up to exit, at one torch thread and at the default one per core, alternated.

The workload is one ``grasp-affordance train`` process: LEVER, the ``random`` learner, ``episodes`` episodes,
evaluation cut to one start. An untimed one-episode run first fills the start cache and the compiled model,
so every timed run starts warm. Then ``rounds`` rounds run each mode of :data:`MODES` once; the order rotates
by one mode each round, so that no mode always follows the same one (the machine may be shared). The figure
of a run is agent steps over the process's wall time; each mode's figure is the median over the rounds, and
each pair of modes is compared round by round, so that the spread of those ratios shows the noise.

Beside them, the floor of the workload on this machine: its TD3 updates (one per step after the first
``learning_starts`` steps) times one update's matrix-product FLOPs
(:func:`grasp_affordance.bench.td3.td3_update_flops`) at the machine's best product rate
(:func:`grasp_affordance.bench.td3.matmul_rate`), plus its steps times the raw physics of an env step
(:func:`grasp_affordance.bench.env.physics_ms`), all measured in the same run. No implementation trains the
workload faster than that; start-up, evaluation and Python come on top.
"""

from __future__ import annotations

import itertools
import json
import os
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from grasp_affordance.bench import BenchResult, timed
from grasp_affordance.bench.env import physics_ms
from grasp_affordance.bench.td3 import matmul_rate, td3_update_flops
from grasp_affordance.envs import default_candidates_path
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.learning import TD3, TD3Config

MODES: dict[str, tuple[str, ...]] = {"1 thread": ("--threads", "1"), "default": ()}
"""Label -> the ``train`` options of each mode compared: one torch thread (a sweep's runs), and the default (one
per core). The worker process that ran the updates beside the loop measured no faster than the default
(``docs/bench.md``) and was removed."""
OBS_DIM, ACT_DIM = 51, 13
"""The robot tasks' observation and action sizes (the networks whose products the floor counts)."""


@dataclass(frozen=True)
class ProcessRun:
    """One training process, timed from launch to exit."""

    mode: str
    """The mode (a key of :data:`MODES`)."""
    round: int
    """The round it ran in (from 0)."""
    wall_s: float
    """Launch to exit [s]."""
    steps: int
    """Agent steps it trained."""
    startup_s: float | None
    """Its own report of the start-up [s]."""

    @property
    def steps_per_s(self) -> float:
        """Agent steps per wall-clock second, start-up included."""
        return self.steps / self.wall_s


@dataclass(frozen=True)
class WorkloadResult(BenchResult):
    """Every mode's runs, and the workload's floor on this machine."""

    DERIVED = ("medians", "floor_s")

    task: str
    """Task of the workload."""
    episodes: int
    """Episodes per run."""
    runs: tuple[ProcessRun, ...]
    """Every timed run, in the order they ran."""
    flops_per_update: float
    """Matrix-product FLOPs of one TD3 update."""
    matmul_peak_flops: float
    """The machine's best float32 product rate in this run [FLOP/s]."""
    physics_ms: float
    """Raw physics of one env step [ms]."""
    learning_starts: int
    """Steps before the first update."""
    cores: int
    """CPU cores this process may run on."""

    def rates(self, mode: str) -> list[float]:
        """``mode``'s steps per second, round by round."""
        return [r.steps_per_s for r in sorted(self.runs, key=lambda r: r.round) if r.mode == mode]

    def median(self, mode: str) -> float:
        """``mode``'s median steps per second over the rounds."""
        return statistics.median(self.rates(mode))

    @property
    def medians(self) -> dict[str, float]:
        """Each mode's :meth:`median`."""
        return {mode: self.median(mode) for mode in MODES}

    def ratios(self, mode: str, other: str) -> list[float]:
        """``mode``'s steps per second over ``other``'s, round by round."""
        return [a / b for a, b in zip(self.rates(mode), self.rates(other), strict=True)]

    @property
    def floor_s(self) -> float:
        """Products plus physics of the median run's steps [s]."""
        steps = statistics.median(r.steps for r in self.runs)
        updates = max(0.0, steps - self.learning_starts)
        return updates * self.flops_per_update / self.matmul_peak_flops + steps * self.physics_ms / 1e3

    def format(self) -> str:
        """Each run, each mode's median, the round-by-round ratios and the floor, as text."""
        lines = [
            f"workload: {self.task}, random learner, {self.episodes} episodes, one whole process each "
            f"(start-up included), {len(self.runs) // len(MODES)} rounds, {self.cores} core(s)"
        ]
        for r in self.runs:
            start = "" if r.startup_s is None else f", start-up {r.startup_s:5.2f} s"
            lines.append(
                f"  round {r.round}  {r.mode:18s} {r.steps:6d} steps in {r.wall_s:6.1f} s = "
                f"{r.steps_per_s:6.1f} steps/s{start}"
            )
        for mode in MODES:
            rates = ", ".join(f"{v:.1f}" for v in self.rates(mode))
            lines.append(f"  median {mode:18s} {self.median(mode):6.1f} steps/s ({rates})")
        for mode, other in itertools.combinations(MODES, 2):
            ratios = self.ratios(mode, other)
            lines.append(
                f"  {mode} / {other}: median {statistics.median(ratios):.3f}x, rounds "
                + ", ".join(f"{v:.3f}" for v in ratios)
            )
        steps = statistics.median(r.steps for r in self.runs)
        lines.append(
            f"  floor: {max(0.0, steps - self.learning_starts):.0f} updates x {self.flops_per_update / 1e6:.1f} "
            f"MFLOP at {self.matmul_peak_flops / 1e9:.1f} GFLOP/s + {steps:.0f} steps x {self.physics_ms:.2f} ms "
            f"physics = {self.floor_s:.1f} s, {steps / self.floor_s:.1f} steps/s at most"
        )
        return "\n".join(lines)


def _train(mode: str, round_: int, args: list[str], out: Path, cache: Path) -> ProcessRun:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    command = [sys.executable, "-m", "grasp_affordance", "train", *args, "--out", str(out), "--no-progress"]
    done, wall = timed(lambda: subprocess.run(command, env=env, capture_output=True, text=True))
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise InputError(f"the {mode} run failed (exit code {done.returncode}): {tail[0]}")
    summary = json.loads((out / "summary.json").read_text())
    run = ProcessRun(mode, round_, wall, int(summary["total_steps"]), summary.get("startup_s"))
    # Each run as it ends: a run cut short (the machine lent for minutes) still leaves its figures.
    print(f"  ran round {round_} {mode}: {run.steps_per_s:.1f} steps/s", file=sys.stderr, flush=True)
    return run


def run_workload_benchmark(
    episodes: int = 60, task: str = "lever", seed: int = 0, rounds: int = 3
) -> WorkloadResult:
    """Train the workload once per mode and round, alternated, and measure its floor."""
    for name, value in (("episodes", episodes), ("rounds", rounds)):
        if value < 1:
            raise InputError(f"{name} must be >= 1, got {value}")

    def workload(n: int) -> list[str]:
        return [
            *("--task", task, "--learner", "random", "--optimism", "none", "--seed", str(seed)),
            *("--episodes", str(n), "--eval-every", str(n), "--eval-starts", "1"),
        ]

    modes = list(MODES)
    runs: list[ProcessRun] = []
    with tempfile.TemporaryDirectory(prefix="ga-workload-") as tmp:
        root, cache = Path(tmp), Path(tmp) / "cache"
        _train("warm-up", -1, workload(1), root / "warm", cache)
        for round_ in range(rounds):
            for mode in modes[round_ % len(modes) :] + modes[: round_ % len(modes)]:
                out = root / f"r{round_}_{modes.index(mode)}"
                runs.append(_train(mode, round_, [*workload(episodes), *MODES[mode]], out, cache))
    cfg = TD3Config()
    peak, _ = matmul_rate(1.0)
    physics = physics_ms(task, CandidateSet.load(default_candidates_path(task)), seed)
    return WorkloadResult(
        task=task,
        episodes=episodes,
        runs=tuple(runs),
        flops_per_update=td3_update_flops(TD3(OBS_DIM, ACT_DIM, cfg), cfg.batch_size),
        matmul_peak_flops=peak,
        physics_ms=physics,
        learning_starts=cfg.learning_starts,
        cores=len(os.sched_getaffinity(0)),
    )


__all__ = ["MODES", "ProcessRun", "WorkloadResult", "run_workload_benchmark"]
