"""``grasp-affordance sweep``: a grid of tasks × learners × optimism × seeds, on a process pool or on Ray.

Each run goes to ``OUT/<task>_<learner>_<optimism>_s<seed>``; finished runs (``summary.json``) are skipped,
unfinished ones resumed, failed ones retried. The sweep ends with a table per run and one per grid cell
(mean ± standard error over seeds); the exit code is 1 if a run failed on every attempt.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.cli.train import OPTIONS
from grasp_affordance.cli.train import _defaults as _train_defaults
from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import LEARNER_NAMES, OPTIMISM_NAMES, TASK_NAMES

if TYPE_CHECKING:
    from grasp_affordance.runs import SweepConfig, SweepJob, SweepOutcome, Value


SETTINGS: dict[str, Option] = {
    name: OPTIONS[name]
    for name in (
        "protocol",
        "eval_policy",
        "tip_forces",
        "episodes",
        "eval_every",
        "eval_starts",
        "clip_targets",
        "max_episode_steps",
    )
}
"""The run settings a sweep sets on every run of its grid, as ``train`` does on one."""


class Grid(NamedTuple):
    """A sweep's grid: every ``task × learner × optimism × seed`` that is a valid run; the defaults."""

    task: tuple[str, ...] = ("door",)
    """The tasks."""
    learner: tuple[str, ...] = LEARNER_NAMES
    """The initiation learners."""
    optimism: tuple[str, ...] = ("none", "count")
    """The optimism bonuses."""
    seed: tuple[int, ...] = (0, 1, 2, 3)
    """The seeds."""


GRID: dict[str, Option] = {
    "tasks": Option("task", str, "the tasks, not with --candidates", TASK_NAMES, many=True),
    "learners": Option("learner", str, "the initiation learners", LEARNER_NAMES, many=True),
    "optimism": Option(
        "optimism",
        str,
        "the optimism bonuses; default: each learner's own (none for random and binary, count for ivf and "
        "weighted: Figure 3's grid)",
        (*OPTIMISM_NAMES, "default"),
        many=True,
    ),
    "seeds": Option("seed", int, "the seeds", many=True),
}
RUNNING: dict[str, Option] = {
    "workers": Option("workers", int, "runs at once on the local process pool"),
    "ray": Option(
        "ray_address", str, "run on Ray instead", default="the process pool", metavar="auto|ADDRESS|local"
    ),
    "retries": Option("retries", int, "extra attempts per failed run"),
}
"""Where and how a sweep runs (``SweepConfig``); ``python -m hrl``'s sweeps take the same."""
OUTPUT: dict[str, Option] = {"out": Option("out", Path, "folder of the sweep's runs", required=True)}
"""Where a sweep's run directories go."""
INPUTS: dict[str, Option] = {
    "candidates_dir": Option("candidates_dir", str, "folder with <task>.npz", default="the shipped sets"),
    "candidates": Option(
        "candidates",
        str,
        "sweep one candidate set instead of --tasks: its built-in task, or the task of its own object",
        default="none",
        metavar="FILE",
    ),
}
"""The candidate sets a sweep's runs start from."""


def _sweep_defaults() -> SweepConfig:
    from grasp_affordance.runs import SweepConfig

    return SweepConfig()


def add_running(parser: argparse.ArgumentParser) -> None:
    """``--out``, the folder of a sweep's run directories, and the options of :data:`RUNNING`."""
    add_options(parser, OUTPUT, lambda: None)
    add_options(parser, RUNNING, _sweep_defaults)


def sweep_config(args: argparse.Namespace, runs: int) -> SweepConfig:
    """The ``SweepConfig`` of the :data:`RUNNING` options in ``args``, announced for a sweep of ``runs``."""
    cfg = apply(_sweep_defaults(), given(args, RUNNING), RUNNING)
    where = f"Ray ({cfg.ray_address})" if cfg.ray_address else f"{min(cfg.workers, runs)} local worker(s)"
    print(f"{runs} runs into {args.out} on {where}")
    return cfg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``sweep``."""
    add_options(parser, GRID, Grid)
    add_options(parser, SETTINGS, _train_defaults)
    add_options(parser, INPUTS, lambda: None)
    add_running(parser)


def run(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from grasp_affordance.runs import format_table, run_sweep, train_job

    jobs = _jobs(args)
    cfg = sweep_config(args, len(jobs))
    # disable=None: no bar when stderr is not a terminal (a cluster log), only the per-run lines.
    with tqdm(total=len(jobs), unit="run", desc="sweep", disable=None, file=sys.stderr) as bar:

        def report(o: SweepOutcome) -> None:
            bar.write(f"[{o.status}] {o.job.name}" + (f": {o.error}" if o.error else ""), file=sys.stdout)
            bar.update(1)

        outcomes = run_sweep(train_job, jobs, cfg, on_outcome=report)
    print(format_table(_run_rows(outcomes)))
    grid = _grid_rows(outcomes)
    if grid:
        print(format_table(grid))
    failed = [o.job.name for o in outcomes if o.status == "failed"]
    if failed:
        print(f"{len(failed)} run(s) failed: {', '.join(failed)}")
    return 1 if failed else 0


def _jobs(args: argparse.Namespace) -> list[SweepJob]:
    """One job per valid run of the grid the arguments describe."""
    import dataclasses

    from grasp_affordance.runs import SweepJob, protocol_config, train_grid, with_paper_candidates

    grid = {name: getattr(args, name) or list(getattr(Grid(), option.field)) for name, option in GRID.items()}
    settings = given(args, SETTINGS)
    if args.candidates is not None:
        if args.tasks is not None or args.candidates_dir is not None:
            raise InputError(
                "--candidates sweeps one set's own task: give it without --tasks and --candidates-dir"
            )
        from grasp_affordance.envs import task_of_candidates
        from grasp_affordance.grasps.candidates import CandidateSet

        grid["tasks"] = [task_of_candidates(CandidateSet.load(args.candidates).metadata)]
        settings["candidates"] = args.candidates
    # One run per core: each updates on one torch thread.
    base = apply(protocol_config(settings.pop("protocol", "project")), {**settings, "threads": 1}, OPTIONS)
    configs = train_grid(base, grid["tasks"], grid["learners"], grid["optimism"], grid["seeds"])
    if args.candidates_dir:
        configs = [
            dataclasses.replace(c, candidates=str(Path(args.candidates_dir) / f"{c.task}.npz"))
            for c in configs
        ]
    out = Path(args.out)
    # Under the paper protocol each task and seed has its own start states, shared by the seed's learners.
    configs = [with_paper_candidates(c, out / "candidates") for c in configs]
    keys = ("task", "learner", "optimism")
    return [SweepJob(c.name, c, out / c.name, {k: getattr(c, k) for k in keys}) for c in configs]


def _run_rows(outcomes: Sequence[SweepOutcome]) -> list[dict[str, Value | None]]:
    """One table row per run: its status and headline numbers."""
    rows: list[dict[str, Value | None]] = []
    for o in outcomes:
        s = o.summary or {}
        rows.append(
            {
                "run": o.job.name,
                "status": o.status,
                "attempts": o.attempts,
                "success_rate": s.get("success_rate"),
                "last_100": s.get("success_rate_last_100"),
                "accuracy": s.get("eval_accuracy"),
                "true_size": s.get("eval_true_size"),
                "minutes": o.seconds / 60,
            }
        )
    return rows


def _grid_rows(outcomes: Sequence[SweepOutcome]) -> list[dict[str, Value | None]]:
    """One row per grid cell: the success over the last 100 episodes, mean ± standard error over seeds."""
    import numpy as np

    cells: dict[tuple[str, str, str], list[float]] = {}
    for o in outcomes:
        if o.summary is not None:
            key = (o.job.keys["task"], o.job.keys["learner"], o.job.keys["optimism"])
            cells.setdefault(key, []).append(float(o.summary["success_rate_last_100"]))
    return [
        {
            "task": task,
            "learner": learner,
            "optimism": optimism,
            "seeds": len(v),
            "success_last_100": float(np.mean(v)),
            "se": float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0,
        }
        for (task, learner, optimism), v in sorted(cells.items())
    ]
