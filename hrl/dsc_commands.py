"""``python -m hrl dsc``, ``dsc-sweep`` and ``dsc-view``: robust deep skill chaining on the Ant Medium Maze
(the paper's Figure 5) and the views of a run. Heavy imports happen inside the commands."""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from grasp_affordance.cli.parser import explicit_options
from grasp_affordance.errors import InputError
from hrl.cli_args import add_output_args

if TYPE_CHECKING:
    from hrl.dsc.config import DSCConfig

SETTINGS_FREE = frozenset({"out", "resume", "episodes", "no_progress"})
"""``dsc`` options that are not run settings: a resumed run may be given them."""
DEFAULT_EPISODES = 2000
"""Episodes of a new run when ``--episodes`` is left out (the paper's 2000)."""
INITIATIONS = ("binary", "ivf", "weighted")


def _dsc_args(p: argparse.ArgumentParser, grid: bool = False) -> None:
    many: dict[str, Any] = {"nargs": "+"} if grid else {}
    p.add_argument("--env", choices=("antmaze-medium", "pointmaze"), default="antmaze-medium")
    p.add_argument(
        *(("--initiations", "--learners") if grid else ("--initiation", "--learner")),
        dest="initiation",
        choices=INITIATIONS,
        default=list(INITIATIONS) if grid else "weighted",
        help="initiation learner of every option",
        **many,
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help=f"training episodes (default {DEFAULT_EPISODES}, the paper's; a resumed run keeps its own)",
    )
    p.add_argument(
        "--seeds" if grid else "--seed", dest="seed", type=int, default=[0, 1, 2, 3, 4] if grid else 0, **many
    )
    p.add_argument(
        "--episode-steps", type=int, default=None, help="env steps per episode (default 1000; pointmaze 100)"
    )
    p.add_argument(
        "--option-horizon",
        type=int,
        default=None,
        help="steps per option execution (default 200; pointmaze 10)",
    )
    p.add_argument("--gestation", type=int, default=None, help="gestation period (default 5, the paper's)")
    p.add_argument(
        "--tolerance",
        type=float,
        default=None,
        help="goal tolerance [m] (default 0.5, the paper's; the authors' code 0.6)",
    )
    p.add_argument(
        "--goal-sampling",
        choices=("argmax", "proportional"),
        default=None,
        help="subgoal among the parent's positives: most reachable (paper, default) or in proportion (authors)",
    )
    p.add_argument(
        "--refit",
        choices=("episode", "execution"),
        default=None,
        help="classifier refits: every option's once per episode (authors' code, default) or the executed "
        "option's after each execution (paper's Algorithm 2)",
    )
    p.add_argument(
        "--td3-updates",
        choices=("transition", "step"),
        default=None,
        help="TD3 steps: one per stored transition, two per env step (authors' code, default), or one per "
        "env step (Table 2)",
    )
    p.add_argument(
        "--ant",
        choices=("d4rl", "gymnasium"),
        default=None,
        help="antmaze-medium's ant: D4RL's, ±30 N·m (the authors', default), or gymnasium's as it comes, "
        "±150 N·m (flips under random actions)",
    )
    p.add_argument(
        "--checkpoint-every", type=int, default=None, help="episodes between checkpoints (default 10)"
    )
    add_output_args(p, grid, "episode")


def dsc_config(a: argparse.Namespace) -> DSCConfig:
    """The ``DSCConfig`` the command's arguments describe (``initiation`` and ``seed`` must be single)."""
    from hrl.antmaze import AntMazeConfig
    from hrl.dsc.config import DSCConfig, env_defaults

    settings: dict[str, Any] = {"env": a.env, "initiation": a.initiation, "seed": a.seed}
    settings["episodes"] = DEFAULT_EPISODES if a.episodes is None else a.episodes
    settings.update(env_defaults(a.env))
    given = {
        "episode_steps": a.episode_steps,
        "option_horizon": a.option_horizon,
        "gestation": a.gestation,
        "tolerance_m": a.tolerance,
        "goal_sampling": a.goal_sampling,
        "refit": a.refit,
        "td3_updates": a.td3_updates,
        "antmaze": None if a.ant is None else AntMazeConfig(robot=a.ant),
        "checkpoint_every": a.checkpoint_every,
    }
    settings.update({k: v for k, v in given.items() if v is not None})
    return DSCConfig(**settings)


def resumed_dsc_config(a: argparse.Namespace, given: set[str]) -> DSCConfig:
    """The stored configuration of the run at ``--out``, ``--episodes`` applied; settings given on the command
    line must be the stored ones."""
    from hrl.dsc.runner import DSC

    spelled = (lambda: dsc_config(a)) if given - SETTINGS_FREE else None
    return DSC.resumed(a.out, spelled, a.episodes)


def run_dsc_command(a: argparse.Namespace, argv: Sequence[str]) -> int:
    """``python -m hrl dsc``."""
    from grasp_affordance.runs import format_table
    from hrl.dsc.episode import EpisodeResult
    from hrl.dsc.runner import run_dsc

    given = explicit_options(_dsc_args, argv[1:])
    cfg = resumed_dsc_config(a, given) if a.resume else dsc_config(a)

    def log(episode: int, row: Mapping[str, float], result: EpisodeResult) -> None:
        evaluation = "" if row["eval_success"] != row["eval_success"] else f"  eval {row['eval_success']:.0f}"
        print(
            f"episode {episode}: success {row['success']:.0f}  steps {row['steps']:.0f}  "
            f"options {row['options']:.0f}{evaluation}  ({row['wall_s']:.0f} s)",
            flush=True,
        )

    progress = not a.no_progress
    summary = run_dsc(cfg, a.out, resume=a.resume, log=None if progress else log, progress=progress)
    print(format_table([{"run": summary.pop("name"), **summary}]))
    print(f"-> {a.out}  (figure: grasp-affordance plot {a.out} --out {a.out}/plots)")
    return 0


def run_dsc_sweep_command(a: argparse.Namespace) -> int:
    """``python -m hrl dsc-sweep``."""
    from grasp_affordance.runs import SweepConfig, SweepJob, SweepOutcome, format_table, run_sweep
    from hrl.dsc.runner import run_dsc_job

    base = dsc_config(argparse.Namespace(**{**vars(a), "initiation": a.initiation[0], "seed": a.seed[0]}))
    jobs = []
    for initiation in dict.fromkeys(a.initiation):
        for seed in dict.fromkeys(a.seed):
            cfg = replace(base, initiation=initiation, seed=seed)
            keys = {"env": cfg.env, "initiation": initiation, "seed": seed}
            jobs.append(SweepJob(cfg.name, cfg, Path(a.out) / cfg.name, keys))
    where = f"Ray ({a.ray})" if a.ray else f"{min(a.workers, len(jobs))} local worker(s)"
    print(f"{len(jobs)} runs into {a.out} on {where}")

    def report(o: SweepOutcome) -> None:
        print(f"[{o.status}] {o.job.name}" + (f": {o.error}" if o.error else ""), flush=True)

    outcomes = run_sweep(
        run_dsc_job, jobs, SweepConfig(workers=a.workers, ray_address=a.ray, retries=a.retries), report
    )
    rows = [
        {
            "run": o.job.name,
            "status": o.status,
            "episodes": (o.summary or {}).get("episodes"),
            "eval_success": (o.summary or {}).get("eval_success_last10"),
            "options": (o.summary or {}).get("options"),
            "minutes": o.seconds / 60,
        }
        for o in outcomes
    ]
    print(format_table(rows))
    print(f"figure 5: grasp-affordance plot {a.out} --out {a.out}/plots")
    return 1 if any(o.status == "failed" for o in outcomes) else 0


def run_dsc_view_command(a: argparse.Namespace) -> int:
    """``python -m hrl dsc-view``: the run's rerun recording and/or its chain figure (both, into the run
    directory, when neither ``--rrd`` nor ``--png`` is given)."""
    from grasp_affordance.atomic import check_writable
    from hrl.dsc.chain_figure import figure_chain
    from hrl.dsc.view import record_dsc
    from hrl.dsc.viewed_run import open_dsc_run

    rrd, png = a.rrd, a.png
    if rrd is None and png is None:
        rrd, png = a.run / "dsc.rrd", a.run / "dsc_chain.png"
    # Every check before any work, so that a bad argument leaves no half of the output behind.
    opened = open_dsc_run(a.run)  # a wrong run is reported as such, not as an unwritable file inside it
    if a.every is not None and a.every < 1:
        raise InputError(f"--every must be at least 1 episode, got {a.every}")
    if png is not None and a.episode is not None and a.episode not in opened.snapshots:
        opened.load(a.episode)  # its message lists the episodes that have snapshots
    if rrd is not None and rrd.suffix != ".rrd":
        raise InputError(f"--rrd expects a .rrd file name, got {str(rrd)!r}")
    for target in (rrd, png):
        if target is not None:
            check_writable(target)
    if png is not None:
        print(f"chain figure -> {figure_chain(a.run, png, episode=a.episode)}", flush=True)
    if rrd is not None:
        print(f"recording -> {record_dsc(a.run, rrd, every=a.every)}  (open with: rerun {rrd})")
    return 0


def add_dsc_commands(sub: Any) -> None:
    """Register ``dsc``, ``dsc-sweep`` and ``dsc-view`` on the ``python -m hrl`` sub-parsers."""
    p = sub.add_parser("dsc", help="robust deep skill chaining on the Ant Medium Maze (Figure 5)")
    _dsc_args(p)
    p.set_defaults(func=run_dsc_command, wants_argv=True)
    p = sub.add_parser("dsc-sweep", help="a grid of initiation learners x seeds of DSC (pool or Ray)")
    _dsc_args(p, grid=True)
    p.set_defaults(func=run_dsc_sweep_command)
    p = sub.add_parser("dsc-view", help="a DSC run's chain as a rerun recording and a figure per option")
    p.add_argument("run", type=Path, metavar="RUN", help="run directory of `python -m hrl dsc`")
    p.add_argument("--rrd", type=Path, default=None, help="rerun recording to write (default RUN/dsc.rrd)")
    p.add_argument("--png", type=Path, default=None, help="chain figure to write (default RUN/dsc_chain.png)")
    p.add_argument(
        "--episode", type=int, default=None, help="episode the figure shows (default the last snapshot)"
    )
    p.add_argument(
        "--every",
        type=int,
        default=None,
        help="record every K-th episode, plus the first and last (default: at most 200 episodes)",
    )
    p.set_defaults(func=run_dsc_view_command)


__all__ = ["add_dsc_commands", "dsc_config", "resumed_dsc_config"]
