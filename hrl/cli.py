"""``python -m hrl``: accuracy runs, deep skill chaining, Figure 11, Montezuma start states, benchmarks.

Bad input surfaces as one line on stderr and exit code 2. Heavy imports happen inside the commands.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from grasp_affordance import __version__
from grasp_affordance.cli.options import Command, Option, add_commands, add_options, apply, given, run_main
from grasp_affordance.cli.parser import OneLineParser
from grasp_affordance.cli.sweep import sweep_config
from grasp_affordance.learning.networks import EncoderConfig
from hrl.cli_args import add_output_args
from hrl.dsc_commands import DSC_COMMANDS

if TYPE_CHECKING:
    from hrl.accuracy.config import AccuracyConfig

SETTINGS_FREE = frozenset({"out", "resume", "episodes", "no_progress"})
"""``accuracy`` options that are not run settings: a resumed run may be given them."""
DEFAULT_EPISODES = 1001
"""Sweeps of a new run when ``--episodes`` is left out (the authors ran 1001)."""
SETTINGS: dict[str, Option] = {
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
}
"""The ``AccuracyConfig`` settings an ``accuracy`` run or sweep sets on the paper's configuration directly."""


def _defaults() -> AccuracyConfig:
    from hrl.accuracy.config import AccuracyConfig

    return AccuracyConfig.paper("fourrooms", "ivf")


def _accuracy_args(p: argparse.ArgumentParser, grid: bool = False) -> None:
    # A sweep takes lists where a single run takes one method, optimism setting and seed.
    many: dict[str, Any] = {"nargs": "+"} if grid else {}
    p.add_argument("--env", choices=("fourrooms", "montezuma"), default="fourrooms")
    p.add_argument(
        *(("--learners", "--methods") if grid else ("--learner", "--method")),
        dest="method",
        choices=("binary", "ivf", "weighted"),
        default=["binary", "ivf", "weighted"] if grid else "ivf",
        **many,
    )
    p.add_argument(
        "--optimism",
        choices=("none", "competence"),
        default=None,
        help="default: the paper's Figure 2 (competence for ivf and weighted in Montezuma, none otherwise)",
        **many,
    )
    p.add_argument(
        "--obs",
        choices=("symbolic", "pixels"),
        default=None,
        help="default: symbolic in FourRooms, pixels in Montezuma",
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="sweeps over starts x options (default 1001, the authors'; a resumed run keeps its own)",
    )
    p.add_argument(
        "--seeds" if grid else "--seed", dest="seed", type=int, default=[0, 1, 2] if grid else 0, **many
    )
    add_output_args(p, grid, "sweep")
    p.add_argument(
        "--horizon",
        "--max-episode-steps",
        dest="horizon",
        type=int,
        default=None,
        help="option horizon, the steps one option execution may take (default: 50 FourRooms, 200 Montezuma)",
    )
    p.add_argument("--start-stride", type=int, default=1, help="FourRooms: every k-th empty cell is a start")
    p.add_argument("--max-starts", type=int, default=None, help="Montezuma: the first N start states")
    p.add_argument(
        "--keep-goal-tile", action="store_true", help="FourRooms: keep MiniGrid's episode-ending Goal tile"
    )
    p.add_argument(
        "--policy-width",
        type=int,
        default=None,
        help="Rainbow's hidden width: its symbolic encoder and its two streams (default 256)",
    )
    p.add_argument("--ivf-updates", type=int, default=None, help="cap on IVF steps per sweep (default 1250)")
    add_options(p, SETTINGS, _defaults)
    p.add_argument(
        "--no-hindsight", action="store_true", help="no final-state relabelled copies (the authors used them)"
    )
    p.add_argument("--end-on-life-loss", action="store_true", help="Montezuma: a lost life ends the rollout")
    p.add_argument("--checkpoint-every", type=int, default=10)
    p.add_argument("--snapshot-every", type=int, default=10)
    p.add_argument(
        "--memory-budget-gib",
        type=float,
        default=8.0,
        help="memory for replay buffers, classifier examples, rollouts and the checkpoint copy [GiB]; pixel "
        "replay capacities are sized to fit it (default 8)",
    )


def accuracy_config(a: argparse.Namespace) -> AccuracyConfig:
    """The ``AccuracyConfig`` the ``accuracy`` command's arguments describe."""
    from hrl.accuracy.config import AccuracyConfig

    cfg = AccuracyConfig.paper(
        a.env,
        a.method,
        a.optimism,
        seed=a.seed,
        episodes=DEFAULT_EPISODES if a.episodes is None else a.episodes,
        checkpoint_every=a.checkpoint_every,
        snapshot_every=a.snapshot_every,
        memory_budget_gib=a.memory_budget_gib,
    )
    if a.env == "fourrooms":
        fr = replace(
            cfg.fourrooms,
            obs=a.obs or "symbolic",
            start_stride=a.start_stride,
            keep_goal_tile=a.keep_goal_tile,
        )
        cfg = replace(cfg, fourrooms=fr if a.horizon is None else replace(fr, horizon=a.horizon))
    else:
        mz = replace(
            cfg.montezuma, obs=a.obs or "pixels", max_starts=a.max_starts, end_on_life_loss=a.end_on_life_loss
        )
        cfg = replace(cfg, montezuma=mz if a.horizon is None else replace(mz, horizon=a.horizon))
    cfg = apply(cfg, given(a, SETTINGS), SETTINGS)
    rb = cfg.rainbow
    if a.policy_width is not None:
        images = (cfg.fourrooms.obs if a.env == "fourrooms" else cfg.montezuma.obs) == "pixels"
        # Images keep their Nature CNN; a symbolic state's encoder is one hidden layer of the same width.
        encoder = None if images else EncoderConfig(kind="mlp", hidden=(a.policy_width,))
        rb = replace(rb, hidden=a.policy_width, encoder=encoder)
    init = cfg.initiation
    ivf = init.ivf
    if a.ivf_updates is not None:
        ivf = replace(ivf, max_updates=a.ivf_updates, min_updates=min(ivf.min_updates, a.ivf_updates))
    return replace(cfg, rainbow=rb, initiation=replace(init, ivf=ivf), hindsight=not a.no_hindsight)


def resumed_config(a: argparse.Namespace, given: set[str]) -> AccuracyConfig:
    """The configuration ``accuracy --resume`` continues: the stored one, ``--episodes`` applied.

    A missing run is an error (a fresh run starts without ``--resume``); settings given on the command line must
    be the stored ones.
    """
    from hrl.accuracy.runner import ACCURACY

    spelled = (lambda: accuracy_config(a)) if given - SETTINGS_FREE else None
    return ACCURACY.resumed(a.out, spelled, a.episodes)


def _run_accuracy(a: argparse.Namespace, given: set[str]) -> int:
    from grasp_affordance.runs import format_table
    from hrl.accuracy.runner import SUMMARY_WINDOW, run_accuracy

    cfg = resumed_config(a, given) if a.resume else accuracy_config(a)

    def log(episode: int, row: Mapping[str, float]) -> None:
        print(
            f"episode {episode}: accuracy {row['accuracy']:.3f}  true size {row['true_size']:.3f}  "
            f"predicted size {row['predicted_size']:.3f}  ({row['rollout_seconds'] + row['update_seconds']:.1f} s, "
            f"peak RSS {row['max_rss_gib']:.2f} GiB)",
            flush=True,
        )

    progress = not a.no_progress
    summary = run_accuracy(cfg, a.out, resume=a.resume, log=None if progress else log, progress=progress)
    final = summary["final"]
    row = {"run": summary["name"], "episodes": summary["episodes"]}
    row.update({k: final[k] for k in ("accuracy", "true_size", "predicted_size") if k in final})
    row.update({k: v for k, v in summary.items() if k.endswith(f"_last{SUMMARY_WINDOW}")})
    print(format_table([row]))
    memory = summary["memory"]
    print(f"memory plan: {memory['total_gib']:.2f} of {memory['budget_gib']:.1f} GiB -> {a.out}")
    return 0


def _run_sweep(a: argparse.Namespace) -> int:
    from grasp_affordance.runs import SweepOutcome
    from hrl.sweep import accuracy_grid, outcome_table, run_accuracy_sweep

    first = argparse.Namespace(**{**vars(a), "method": a.method[0], "optimism": None, "seed": a.seed[0]})
    jobs = accuracy_grid(accuracy_config(first), a.method, a.optimism, a.seed, a.out)
    cfg = sweep_config(a, len(jobs))

    def report(o: SweepOutcome) -> None:
        print(f"[{o.status}] {o.job.name}" + (f": {o.error}" if o.error else ""), flush=True)

    outcomes = run_accuracy_sweep(jobs, cfg, report)
    print(outcome_table(outcomes))
    print(f"figures: grasp-affordance plot {a.out} --out {a.out}/plots")
    failed = [o.job.name for o in outcomes if o.status == "failed"]
    return 1 if failed else 0


def _run_fig11(a: argparse.Namespace) -> int:
    from grasp_affordance.atomic import check_writable
    from hrl.accuracy.fig11 import write_fig11

    check_writable(a.out or Path(a.run) / "fig11.png")
    path = write_fig11(a.run, a.out, option=a.option, episodes=a.episodes)
    print(path)
    return 0


def _run_starts(a: argparse.Namespace) -> int:
    from grasp_affordance.atomic import check_writable
    from hrl.montezuma.starts import generate_starts

    check_writable(a.out)
    starts = generate_starts(x_step=a.x_step, max_starts=a.max_starts, seed=a.seed)
    starts.save(a.out)
    print(f"{len(starts)} start states -> {a.out}")
    return 0


def _run_bench(a: argparse.Namespace) -> int:
    import json

    from hrl.bench import run_benchmarks

    record: dict[str, Any] = {}
    lines = run_benchmarks(
        a.seconds,
        montezuma=not a.no_montezuma,
        antmaze=not a.no_antmaze,
        sweeps=a.sweeps,
        sweep_widths=tuple(a.sweep_widths),
        record=record,
    )
    for line in lines:
        print(line, flush=True)
    if a.json:
        print(json.dumps(record), flush=True)
    return 0


def _fig11_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path)
    p.add_argument("--out", type=Path, default=None, help="PNG (default RUN/fig11.png)")
    p.add_argument("--option", type=int, default=3, help="option index (3: the (14, 14) room)")
    p.add_argument(
        "--episodes", type=int, nargs=2, default=None, help="two snapshot episodes (default first, last)"
    )


def _starts_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--x-step", type=int, default=2)
    p.add_argument("--max-starts", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)


def _bench_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    p.add_argument("--no-montezuma", action="store_true")
    p.add_argument("--no-antmaze", action="store_true")
    p.add_argument(
        "--sweeps", type=int, default=3, help="symbolic FourRooms sweeps timed per width (0: none)"
    )
    p.add_argument(
        "--sweep-widths", type=int, nargs="+", default=[256, 64], help="Rainbow widths of the timed sweeps"
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="then the figures as one JSON object on the last line (matmul_peak_flops, rainbow_symbolic, "
        "rainbow_pixels, ivf, classifier, td3, ...: updates_per_s, flops_per_update, floor_ratio)",
    )


COMMANDS: dict[str, Command] = {
    "accuracy": Command(
        "Algorithm 1: accuracy and true size of learned initiation sets", _accuracy_args, _run_accuracy, True
    ),
    "sweep": Command(
        "a grid of methods x optimism x seeds of Algorithm 1 (pool or Ray)",
        lambda p: _accuracy_args(p, grid=True),
        _run_sweep,
    ),
    "fig11": Command("Figure 11: initiation set and IVF over the FourRooms grid", _fig11_args, _run_fig11),
    "montezuma-starts": Command("rebuild the Montezuma start-state file", _starts_args, _run_starts),
    **DSC_COMMANDS,
    "bench": Command(
        "env steps/s and learner updates/s: FourRooms, Montezuma (symbolic and pixels) and the ant maze",
        _bench_args,
        _run_bench,
    ),
}
"""The sub-commands of ``python -m hrl``."""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m hrl``."""
    parser = OneLineParser(
        prog="python -m hrl", description="Initiation-set accuracy experiments and deep skill chaining."
    )
    parser.add_argument("--version", action="version", version=f"hrl (grasp-affordance {__version__})")
    add_commands(parser, COMMANDS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    return run_main("hrl", build_parser(), COMMANDS, argv)


__all__ = ["accuracy_config", "build_parser", "main"]
