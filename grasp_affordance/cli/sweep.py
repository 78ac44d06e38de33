"""``grasp-affordance sweep``: a grid of tasks × learners × optimism × seeds, on a process pool or on Ray.

Each run goes to ``OUT/<task>_<learner>_<optimism>_s<seed>``; finished runs (``summary.json``) are skipped,
unfinished ones resumed, failed ones retried. The sweep ends with a table per run and one per grid cell
(mean ± standard error over seeds); the exit code is 1 if a run failed on every attempt.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from grasp_affordance.cli.train import count_or_all
from grasp_affordance.vocabulary import LEARNER_NAMES, OPTIMISM_NAMES, TASK_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``sweep``."""
    parser.add_argument("--tasks", nargs="+", default=["door"], choices=TASK_NAMES, help="(default: door)")
    parser.add_argument(
        "--learners", nargs="+", default=list(LEARNER_NAMES), choices=LEARNER_NAMES, help="(default: all)"
    )
    parser.add_argument(
        "--optimism",
        nargs="+",
        default=["none", "count"],
        choices=OPTIMISM_NAMES,
        help="(default: none count)",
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
    parser.add_argument("--max-episode-steps", type=int, default=None, help="horizon override (smoke runs)")
    parser.add_argument("--candidates-dir", default=None, help="folder with <task>.npz (default: shipped)")
    parser.add_argument("--out", required=True, help="folder of the sweep's runs")
    parser.add_argument("--workers", type=int, default=1, help="runs at once on the local process pool")
    parser.add_argument("--ray", default=None, metavar="auto|ADDRESS|local", help="run on Ray instead")
    parser.add_argument("--retries", type=int, default=1, help="extra attempts per failed run")


def run(args: argparse.Namespace) -> int:
    import dataclasses
    from pathlib import Path

    import numpy as np
    from tqdm.auto import tqdm

    from grasp_affordance.runs import (
        SweepConfig,
        SweepJob,
        SweepOutcome,
        TrainConfig,
        Value,
        format_table,
        run_sweep,
        train_grid,
        train_job,
    )

    overrides = {
        "episodes": args.episodes,
        "eval_every": args.eval_every,
        "eval_starts": args.eval_starts,
        "max_episode_steps": args.max_episode_steps,
    }
    given: dict[str, Any] = {k: None if v == "all" else v for k, v in overrides.items() if v is not None}
    base = dataclasses.replace(TrainConfig(), **given)
    configs = train_grid(base, args.tasks, args.learners, args.optimism, args.seeds)
    if args.candidates_dir:
        configs = [
            dataclasses.replace(c, candidates=str(Path(args.candidates_dir) / f"{c.task}.npz"))
            for c in configs
        ]
    cfg = SweepConfig(workers=args.workers, ray_address=args.ray, retries=args.retries)
    out = Path(args.out)
    jobs = [
        SweepJob(c.name, c, out / c.name, {"task": c.task, "learner": c.learner, "optimism": c.optimism})
        for c in configs
    ]
    where = f"Ray ({args.ray})" if args.ray else f"{min(args.workers, len(jobs))} local worker(s)"
    print(f"{len(jobs)} runs into {out} on {where}")

    # disable=None: no bar when stderr is not a terminal (a cluster log), only the per-run lines.
    with tqdm(total=len(jobs), unit="run", desc="sweep", disable=None, file=sys.stderr) as bar:

        def report(o: SweepOutcome) -> None:
            bar.write(f"[{o.status}] {o.job.name}" + (f": {o.error}" if o.error else ""), file=sys.stdout)
            bar.update(1)

        outcomes = run_sweep(train_job, jobs, cfg, on_outcome=report)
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
    print(format_table(rows))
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
    if grid:
        print(format_table(grid))
    failed = [o.job.name for o in outcomes if o.status == "failed"]
    if failed:
        print(f"{len(failed)} run(s) failed: {', '.join(failed)}")
    return 1 if failed else 0
