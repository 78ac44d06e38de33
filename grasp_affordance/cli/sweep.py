"""``grasp-affordance sweep``: a grid of tasks × learners × optimism × seeds, on a process pool or on Ray.

Each run goes to ``OUT/<task>_<learner>_<optimism>_s<seed>``; finished runs (``summary.json``) are skipped,
unfinished ones resumed, failed ones retried. The sweep ends with a table per run and one per grid cell
(mean ± standard error over seeds); the exit code is 1 if a run failed on every attempt.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from grasp_affordance.cli.parser import count_or_all, on_off
from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import (
    EVAL_POLICY_NAMES,
    LEARNER_NAMES,
    OPTIMISM_NAMES,
    PROTOCOL_NAMES,
    TASK_NAMES,
    TIP_FORCE_MODES,
)

if TYPE_CHECKING:
    from grasp_affordance.runs import SweepJob, SweepOutcome, Value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``sweep``."""
    parser.add_argument(
        "--tasks", nargs="+", default=None, choices=TASK_NAMES, help="(default: door; not with --candidates)"
    )
    parser.add_argument(
        "--learners", nargs="+", default=list(LEARNER_NAMES), choices=LEARNER_NAMES, help="(default: all)"
    )
    parser.add_argument(
        "--optimism",
        nargs="+",
        default=["none", "count"],
        choices=(*OPTIMISM_NAMES, "default"),
        help="(default: none count); default: each learner's own (none for random and binary, count for ivf and "
        "weighted: Figure 3's grid)",
    )
    parser.add_argument(
        "--protocol",
        choices=PROTOCOL_NAMES,
        default="project",
        help="the settings the runs start from (default project); paper: the paper's and the authors' code's, "
        "with one candidate set per task and seed made into OUT/candidates (see train --help)",
    )
    parser.add_argument(
        "--eval-policy", choices=EVAL_POLICY_NAMES, default=None, help="(default: the protocol's)"
    )
    parser.add_argument(
        "--tip-forces", choices=TIP_FORCE_MODES, default=None, help="(default: the protocol's)"
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3])
    parser.add_argument("--episodes", type=int, default=5000)
    parser.add_argument("--eval-every", type=int, default=None, help="default: the TrainConfig default")
    parser.add_argument(
        "--eval-starts",
        type=count_or_all,
        default=None,
        help="evaluation subset size (default 50), or 'all' for the paper's evaluation over every start",
    )
    parser.add_argument(
        "--clip-targets",
        type=on_off,
        default=None,
        help="off: the paper's unclipped TD3 targets (default: clipped to the returns the progress reward can give)",
    )
    parser.add_argument("--max-episode-steps", type=int, default=None, help="horizon override (smoke runs)")
    parser.add_argument("--candidates-dir", default=None, help="folder with <task>.npz (default: shipped)")
    parser.add_argument(
        "--candidates",
        default=None,
        metavar="FILE",
        help="sweep one candidate set instead of --tasks: its built-in task, or the task of its own object",
    )
    parser.add_argument("--out", required=True, help="folder of the sweep's runs")
    parser.add_argument("--workers", type=int, default=1, help="runs at once on the local process pool")
    parser.add_argument("--ray", default=None, metavar="auto|ADDRESS|local", help="run on Ray instead")
    parser.add_argument("--retries", type=int, default=1, help="extra attempts per failed run")


def run(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from grasp_affordance.runs import SweepConfig, format_table, run_sweep, train_job

    jobs = _jobs(args)
    cfg = SweepConfig(workers=args.workers, ray_address=args.ray, retries=args.retries)
    where = f"Ray ({args.ray})" if args.ray else f"{min(args.workers, len(jobs))} local worker(s)"
    print(f"{len(jobs)} runs into {args.out} on {where}")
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
    from pathlib import Path

    from grasp_affordance.runs import SweepJob, protocol_config, train_grid, with_paper_candidates

    overrides = {
        "episodes": args.episodes,
        "eval_every": args.eval_every,
        "eval_starts": args.eval_starts,
        "max_episode_steps": args.max_episode_steps,
        "clip_targets": args.clip_targets,
        "eval_policy": args.eval_policy,
        "tip_forces": args.tip_forces,
    }
    given: dict[str, Any] = {k: None if v == "all" else v for k, v in overrides.items() if v is not None}
    tasks = args.tasks or ["door"]
    if args.candidates is not None:
        if args.tasks is not None or args.candidates_dir is not None:
            raise InputError(
                "--candidates sweeps one set's own task: give it without --tasks and --candidates-dir"
            )
        from grasp_affordance.envs import task_of_candidates
        from grasp_affordance.grasps.candidates import CandidateSet

        tasks = [task_of_candidates(CandidateSet.load(args.candidates).metadata)]
        given["candidates"] = args.candidates
    base = dataclasses.replace(protocol_config(args.protocol), **given)
    configs = train_grid(base, tasks, args.learners, args.optimism, args.seeds)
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
    grid: list[dict[str, Value | None]] = []
    for (task, learner, optimism), values in sorted(cells.items()):
        v = np.asarray(values)
        se = float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
        grid.append(
            {
                "task": task,
                "learner": learner,
                "optimism": optimism,
                "seeds": len(v),
                "success_last_100": float(v.mean()),
                "se": se,
            }
        )
    return grid
