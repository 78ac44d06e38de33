"""``python -m hrl accuracy``, ``sweep`` and ``fig11``: Algorithm 1's accuracy runs on FourRooms and Montezuma
(the paper's Figure 2), a grid of them, and the Figure 11 view of a run. Heavy imports happen inside the
commands."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from grasp_affordance.cli.options import LABEL, Command, Option, add_options, apply, given
from grasp_affordance.errors import InputError
from hrl.cli_args import add_output_args, arguments, keyword_defaults, run_config, run_grid

if TYPE_CHECKING:
    from hrl.accuracy.config import AccuracyConfig

METHODS = ("binary", "ivf", "weighted")
OPTIMISMS = ("none", "competence")
FIGURE_2 = "the paper's Figure 2: competence for ivf and weighted in Montezuma, none otherwise"

ENV: dict[str, Option] = {"env": Option("env", str, "the domain", ("fourrooms", "montezuma"))}
RUN: dict[str, Option] = {
    "learner": Option("method", str, "the initiation learner", METHODS, aliases=("--method",)),
    "optimism": Option("optimism", str, "the optimism bonus", OPTIMISMS, default=FIGURE_2),
    "seed": Option("seed", int, "seed of every network and random stream"),
}
"""What one ``accuracy`` run is of, beside its domain."""
GRID: dict[str, Option] = {
    "learners": Option("method", str, "the initiation learners", METHODS, many=True, aliases=("--methods",)),
    "optimism": Option("optimism", str, "the optimism bonuses", OPTIMISMS, many=True, default=FIGURE_2),
    "seeds": Option("seed", int, "the seeds", many=True),
}
"""A ``sweep``'s grid: every valid learner x optimism x seed."""


class Grid(NamedTuple):
    """The grid of a ``sweep`` that leaves it out."""

    method: tuple[str, ...] = METHODS
    """The initiation learners."""
    seed: tuple[int, ...] = (0, 1, 2)
    """The seeds."""


SETTINGS: dict[str, Option] = {
    "obs": Option(f"{LABEL}.obs", str, "the observations", ("symbolic", "pixels")),
    "episodes": Option(
        "episodes",
        int,
        "sweeps over starts x options (a resumed run may raise it; the authors ran the default)",
    ),
    "horizon": Option(
        f"{LABEL}.horizon",
        int,
        "option horizon, the steps one option execution may take",
        aliases=("--max-episode-steps",),
    ),
    "start_stride": Option("fourrooms.start_stride", int, "FourRooms: every k-th empty cell is a start"),
    "max_starts": Option("montezuma.max_starts", int, "Montezuma: the first N start states", default="all"),
    "keep_goal_tile": Option(
        "fourrooms.keep_goal_tile", bool, "FourRooms: keep MiniGrid's episode-ending Goal tile", switch=True
    ),
    # Beside their fields, accuracy_config gives symbolic states an MLP encoder of the policy's width and
    # lowers the IVF's floor of steps per sweep to a cap below it.
    "policy_width": Option(
        "rainbow.hidden", int, "Rainbow's hidden width: its symbolic encoder and its two streams"
    ),
    "ivf_updates": Option("initiation.ivf.max_updates", int, "cap on IVF steps per sweep"),
    "policy_updates": Option("rainbow.max_updates", int, "cap on Rainbow steps per sweep", default="none"),
    "policy_lr": Option("rainbow.lr", float, "Rainbow learning rate (Table 4)"),
    "ivf_gamma": Option("initiation.ivf.gamma", float, "IVF discount (the paper's timescale is 1)"),
    "threshold": Option(
        "initiation.ivf.threshold", float, "IVF initiation threshold T (the authors' Montezuma runs 0.4)"
    ),
    "gestation": Option("initiation.gestation_period", int, "gestation period (authors' code 10)"),
    "ivf_readout": Option(
        "initiation.ivf.discrete_readout",
        str,
        "V = Q(s, pi(s)) (paper) or max_a Q (authors' code)",
        ("policy", "max"),
    ),
    "classifier_examples": Option(
        "initiation.classifier.examples",
        str,
        "classifier examples: s_1..s_T of each trajectory (authors' code) or s_0 only",
        ("next_states", "start"),
    ),
    "no_hindsight": Option(
        "hindsight", bool, "no final-state relabelled copies (the authors used them)", switch=False
    ),
    "end_on_life_loss": Option(
        "montezuma.end_on_life_loss", bool, "Montezuma: a lost life ends the rollout", switch=True
    ),
    "checkpoint_every": Option("checkpoint_every", int, "sweeps between checkpoints"),
    "snapshot_every": Option("snapshot_every", int, "sweeps between initiation snapshots (Figure 11's)"),
    "memory_budget_gib": Option(
        "memory_budget_gib",
        float,
        "memory for replay buffers, classifier examples, rollouts and the checkpoint copy [GiB]; pixel replay "
        "capacities are sized to fit it",
    ),
}
"""The ``AccuracyConfig`` settings of ``accuracy`` and ``sweep`` (a field under ``fourrooms`` or ``montezuma``
belongs to that domain only)."""


def _defaults() -> dict[str, AccuracyConfig]:
    """The paper's IVF run of each domain, which the other options show their defaults from."""
    from hrl.accuracy.config import ENVS, AccuracyConfig

    return {env: AccuracyConfig.paper(env, "ivf") for env in ENVS}


def _accuracy_args(p: argparse.ArgumentParser, grid: bool = False) -> None:
    # A sweep takes lists where a single run takes one method, optimism setting and seed.
    # --env's default is the config's own: the labelled defaults would show each domain as its own.
    add_options(p, ENV, keyword_defaults("hrl.accuracy.config", "AccuracyConfig"))
    if grid:
        add_options(p, GRID, Grid)
    else:
        add_options(p, RUN, _defaults)
    add_output_args(p, grid, "sweep")
    add_options(p, SETTINGS, _defaults)


def accuracy_config(a: argparse.Namespace, choices: Mapping[str, Any] | None = None) -> AccuracyConfig:
    """The ``AccuracyConfig`` the ``accuracy`` command's arguments describe: the paper's run on ``--env`` of the
    given :data:`RUN` options, or of ``choices`` in their place (by their names), with the given settings."""
    from grasp_affordance.learning.networks import EncoderConfig
    from hrl.accuracy.config import ENVS, AccuracyConfig

    env = a.env or AccuracyConfig.env
    values = {**(given(a, RUN) if choices is None else choices), **given(a, SETTINGS)}
    options = {**RUN, **SETTINGS}
    # One domain's setting on the other's run would change a config that run never reads.
    for name in values:
        domain = options[name].field.partition(".")[0]
        if domain in ENVS and domain != env:
            raise InputError(f"--{name.replace('_', '-')} is an option of --env {domain}, not of {env}")
    # The learner and its optimism together: the paper's optimism follows the learner, and a binary learner
    # refuses Montezuma's competence bonus.
    base = AccuracyConfig.paper(env, values.get("learner", AccuracyConfig.method), values.get("optimism"))
    if "ivf_updates" in values:
        # A cap below the IVF's floor of steps per sweep lowers the floor to it (first: no floor above a cap).
        ivf = base.initiation.ivf
        ivf = replace(ivf, min_updates=min(ivf.min_updates, values["ivf_updates"]))
        base = replace(base, initiation=replace(base.initiation, ivf=ivf))
    cfg = apply(base, values, options, label=env)
    if "policy_width" in values and getattr(cfg, env).obs != "pixels":
        # Images keep their Nature CNN; a symbolic state's encoder is one hidden layer of the same width.
        encoder = EncoderConfig(kind="mlp", hidden=(cfg.rainbow.hidden,))
        cfg = replace(cfg, rainbow=replace(cfg.rainbow, encoder=encoder))
    return cfg


def _run_accuracy(a: argparse.Namespace, given: set[str]) -> int:
    from grasp_affordance.runs import format_table
    from hrl.accuracy.runner import ACCURACY, SUMMARY_WINDOW, run_accuracy

    cfg = run_config(a, given, ACCURACY, accuracy_config)

    def log(episode: int, row: Mapping[str, float]) -> None:
        print(
            f"episode {episode}: accuracy {row['accuracy']:.3f}  true size {row['true_size']:.3f}  "
            f"predicted size {row['predicted_size']:.3f}  ({row['rollout_seconds'] + row['update_seconds']:.1f} s, "
            f"peak RSS {row['max_rss_gib']:.2f} GiB)",
            flush=True,
        )

    progress = not a.no_progress
    summary = run_accuracy(
        cfg, a.out, resume=bool(a.resume), log=None if progress else log, progress=progress
    )
    final = summary["final"]
    row = {"run": summary["name"], "episodes": summary["episodes"]}
    row.update({k: final[k] for k in ("accuracy", "true_size", "predicted_size") if k in final})
    row.update({k: v for k, v in summary.items() if k.endswith(f"_last{SUMMARY_WINDOW}")})
    print(format_table([row]))
    memory = summary["memory"]
    print(f"memory plan: {memory['total_gib']:.2f} of {memory['budget_gib']:.1f} GiB -> {a.out}")
    return 0


def _run_sweep(a: argparse.Namespace) -> int:
    from hrl.accuracy.runner import run_accuracy_job
    from hrl.sweep import accuracy_grid, outcome_table

    methods, seeds = a.learners or Grid().method, a.seeds or Grid().seed
    # The grid's first run stands for the settings every run shares; accuracy_grid sets each its own.
    base = accuracy_config(a, {"learner": methods[0], "seed": seeds[0]})
    jobs = accuracy_grid(base, methods, a.optimism, seeds, a.out)
    return run_grid(a, run_accuracy_job, jobs, outcome_table, "figures")


FIG11: dict[str, Option] = {
    "out": Option("out", Path, "PNG", default="RUN/fig11.png"),
    "option": Option("option", int, "option index (3: the (14, 14) room)"),
    "episodes": Option(
        "episodes",
        int,
        "two snapshot episodes",
        many=True,
        default="the first and the last",
        metavar="EPISODE",
    ),
}
"""``fig11``'s options: keywords of ``write_fig11``."""


def _fig11_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path)
    add_options(p, FIG11, keyword_defaults("hrl.accuracy.fig11", "write_fig11"))


def _run_fig11(a: argparse.Namespace) -> int:
    from grasp_affordance.atomic import check_writable
    from hrl.accuracy.fig11 import write_fig11

    keywords = arguments(a, FIG11)
    if len(keywords.get("episodes", (None, None))) != 2:
        raise InputError(f"--episodes takes two snapshot episodes, got {len(keywords['episodes'])}")
    check_writable(a.out or Path(a.run) / "fig11.png")
    print(write_fig11(a.run, **keywords))
    return 0


ACCURACY_COMMANDS: dict[str, Command] = {
    "accuracy": Command(
        "Algorithm 1: accuracy and true size of learned initiation sets", _accuracy_args, _run_accuracy, True
    ),
    "sweep": Command(
        "a grid of methods x optimism x seeds of Algorithm 1 (pool or Ray)",
        lambda p: _accuracy_args(p, grid=True),
        _run_sweep,
    ),
    "fig11": Command("Figure 11: initiation set and IVF over the FourRooms grid", _fig11_args, _run_fig11),
}
"""``accuracy``, ``sweep`` and ``fig11``, sub-commands of ``python -m hrl``."""


__all__ = ["ACCURACY_COMMANDS", "accuracy_config"]
