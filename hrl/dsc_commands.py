"""``python -m hrl dsc``, ``dsc-sweep`` and ``dsc-view``: robust deep skill chaining on the Ant Medium Maze
(the paper's Figure 5) and the views of a run. Heavy imports happen inside the commands."""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from grasp_affordance.cli.options import Command, Option, add_options, apply, given
from grasp_affordance.errors import InputError
from hrl.cli_args import add_output_args, keyword_defaults, run_config, run_grid

if TYPE_CHECKING:
    from grasp_affordance.runs import SweepOutcome
    from hrl.dsc.config import DSCConfig, InitiationName

INITIATIONS: tuple[InitiationName, ...] = ("binary", "ivf", "weighted")
ENV: dict[str, Option] = {"env": Option("env", str, "the task", ("antmaze-medium", "pointmaze"))}
RUN: dict[str, Option] = {
    "initiation": Option(
        "initiation", str, "initiation learner of every option", INITIATIONS, aliases=("--learner",)
    ),
    "seed": Option("seed", int, "seed of every network and random stream"),
}
"""What one ``dsc`` run is of, beside its task."""
GRID: dict[str, Option] = {
    "initiations": Option(
        "initiation", str, "initiation learners of the runs", INITIATIONS, many=True, aliases=("--learners",)
    ),
    "seeds": Option("seed", int, "the seeds", many=True),
}
"""A ``dsc-sweep``'s grid: every initiation learner x seed."""


class Grid(NamedTuple):
    """The grid of a ``dsc-sweep`` that leaves it out."""

    initiation: tuple[InitiationName, ...] = INITIATIONS
    """The initiation learners."""
    seed: tuple[int, ...] = (0, 1, 2, 3, 4)
    """The seeds."""


SETTINGS: dict[str, Option] = {
    "episodes": Option("episodes", int, "training episodes (a resumed run may raise it)"),
    "episode_steps": Option("episode_steps", int, "env steps per episode"),
    "option_horizon": Option("option_horizon", int, "steps per option execution"),
    "gestation": Option("gestation", int, "gestation period (the paper's)"),
    "tolerance": Option("tolerance_m", float, "goal tolerance [m] (the paper's; the authors' code 0.6)"),
    "goal_sampling": Option(
        "goal_sampling",
        str,
        "subgoal among the parent's positives: most reachable (paper) or in proportion (authors)",
        ("argmax", "proportional"),
    ),
    "refit": Option(
        "refit",
        str,
        "classifier refits: every option's once per episode (authors' code) or the executed option's "
        "after each execution (paper's Algorithm 2)",
        ("episode", "execution"),
    ),
    "td3_updates": Option(
        "td3_updates",
        str,
        "TD3 steps: one per stored transition, two per env step (authors' code), or one per env step "
        "(Table 2)",
        ("transition", "step"),
    ),
    "ant": Option(
        "antmaze",
        str,
        "antmaze-medium's ant: D4RL's, ±30 N·m (the authors'), or gymnasium's as it comes, ±150 N·m "
        "(flips under random actions)",
        ("d4rl", "gymnasium"),
        default="d4rl",
    ),
    "checkpoint_every": Option("checkpoint_every", int, "episodes between checkpoints"),
}
"""The ``DSCConfig`` settings of ``dsc`` and ``dsc-sweep`` beside the task, learner and seed."""


def _defaults() -> dict[str, DSCConfig]:
    """Each task's default run, which the other options show their defaults from."""
    from hrl.dsc.config import DSC_ENVS, DSCConfig, env_defaults

    return {env: DSCConfig(env=env, **env_defaults(env)) for env in DSC_ENVS}


def _dsc_args(p: argparse.ArgumentParser, grid: bool = False) -> None:
    # A sweep takes lists where a single run takes one initiation learner and seed.
    # --env's default is the config's own: the labelled defaults would show each task as its own.
    add_options(p, ENV, keyword_defaults("hrl.dsc.config", "DSCConfig"))
    if grid:
        add_options(p, GRID, Grid)
    else:
        add_options(p, RUN, _defaults)
    add_options(p, SETTINGS, _defaults)
    add_output_args(p, grid, "episode")


def dsc_config(a: argparse.Namespace, choices: Mapping[str, Any] | None = None) -> DSCConfig:
    """The ``DSCConfig`` the ``dsc`` command's arguments describe: the run on ``--env`` of the given :data:`RUN`
    options, or of ``choices`` in their place (by their names), with the given settings."""
    from hrl.dsc.config import DSCConfig, env_defaults

    env = a.env or DSCConfig.env
    settings = {**(given(a, RUN) if choices is None else choices), **given(a, SETTINGS)}
    if "ant" in settings:
        # The whole ant config anew: the robot sets its own time step and contacts unless they are given.
        settings["ant"] = {"robot": settings["ant"]}
    return apply(DSCConfig(env=env, **env_defaults(env)), settings, {**RUN, **SETTINGS})


def run_dsc_command(a: argparse.Namespace, given: set[str]) -> int:
    """``python -m hrl dsc``; ``given``: the options the command line spelled out."""
    from grasp_affordance.runs import format_table
    from hrl.dsc.episode import EpisodeResult
    from hrl.dsc.runner import DSC, run_dsc

    cfg = run_config(a, given, DSC, dsc_config)

    def log(episode: int, row: Mapping[str, float], result: EpisodeResult) -> None:
        evaluation = "" if row["eval_success"] != row["eval_success"] else f"  eval {row['eval_success']:.0f}"
        print(
            f"episode {episode}: success {row['success']:.0f}  steps {row['steps']:.0f}  "
            f"options {row['options']:.0f}{evaluation}  ({row['wall_s']:.0f} s)",
            flush=True,
        )

    progress = not a.no_progress
    summary = run_dsc(cfg, a.out, resume=bool(a.resume), log=None if progress else log, progress=progress)
    print(format_table([{"run": summary.pop("name"), **summary}]))
    print(f"-> {a.out}  (figure: grasp-affordance plot {a.out} --out {a.out}/plots)")
    return 0


def _outcome_table(outcomes: Sequence[SweepOutcome]) -> str:
    """One row per run: status, episodes, final evaluation success, options, minutes."""
    from grasp_affordance.runs import format_table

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
    return format_table(rows)


def run_dsc_sweep_command(a: argparse.Namespace) -> int:
    """``python -m hrl dsc-sweep``."""
    from grasp_affordance.runs import SweepJob
    from hrl.dsc.runner import run_dsc_job

    initiations, seeds = a.initiations or Grid().initiation, a.seeds or Grid().seed
    # The grid's first run stands for the settings every run shares; each job sets its own learner and seed.
    base = dsc_config(a, {"initiation": initiations[0], "seed": seeds[0]})
    jobs = []
    # Seeds outermost, as the manipulation sweep: a campaign stopped part-way has every learner at its first seeds.
    for seed in dict.fromkeys(seeds):
        for initiation in dict.fromkeys(initiations):
            cfg = replace(base, initiation=initiation, seed=seed)
            keys = {"env": cfg.env, "initiation": initiation, "seed": seed}
            jobs.append(SweepJob(cfg.name, cfg, Path(a.out) / cfg.name, keys))
    return run_grid(a, run_dsc_job, jobs, _outcome_table, "figure 5")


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


VIEW: dict[str, Option] = {
    "rrd": Option("rrd", Path, "rerun recording to write", default="RUN/dsc.rrd unless only --png is given"),
    "png": Option(
        "png", Path, "chain figure to write", default="RUN/dsc_chain.png unless only --rrd is given"
    ),
    "episode": Option("episode", int, "episode the figure shows", default="the last snapshot"),
    "every": Option(
        "every",
        int,
        "record every K-th episode, plus the first and last",
        default="at most 200 episodes",
        metavar="K",
    ),
}
"""``dsc-view``'s options (each default is the view's own choice, not a config's)."""


def _dsc_view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path, metavar="RUN", help="run directory of `python -m hrl dsc`")
    add_options(p, VIEW, lambda: None)


DSC_COMMANDS: dict[str, Command] = {
    "dsc": Command(
        "robust deep skill chaining on the Ant Medium Maze (Figure 5)", _dsc_args, run_dsc_command, True
    ),
    "dsc-sweep": Command(
        "a grid of initiation learners x seeds of DSC (pool or Ray)",
        lambda p: _dsc_args(p, grid=True),
        run_dsc_sweep_command,
    ),
    "dsc-view": Command(
        "a DSC run's chain as a rerun recording and a figure per option", _dsc_view_args, run_dsc_view_command
    ),
}
"""``dsc``, ``dsc-sweep`` and ``dsc-view``, sub-commands of ``python -m hrl``."""


__all__ = ["DSC_COMMANDS", "dsc_config"]
