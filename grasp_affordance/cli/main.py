"""``grasp-affordance``: one command line for candidates, training, evaluation, sweeps, plots, views, benchmarks.

Each sub-command lives in its own module with ``add_arguments(parser)`` and ``run(args) -> int``; modules
import their heavy dependencies inside ``run`` so that ``--help`` stays instant. Bad input surfaces as one
line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from grasp_affordance import __version__
from grasp_affordance.cli import bench, candidates, evaluate, plot, rank, sweep, train, view
from grasp_affordance.cli.options import Command, add_commands, run_main
from grasp_affordance.cli.parser import OneLineParser

COMMANDS: dict[str, Command] = {
    "candidates": Command(
        "generate a grasp candidate set for an object", candidates.add_arguments, candidates.run
    ),
    "view": Command("write a rerun recording of a candidate set or a run", view.add_arguments, view.run),
    "train": Command("train a skill and its initiation learner", train.add_arguments, train.run),
    "eval": Command(
        "success rate, initiation accuracy and size of a run now", evaluate.add_arguments, evaluate.run
    ),
    "rank": Command(
        "rank a run's start states by learned initiation probability", rank.add_arguments, rank.run
    ),
    "sweep": Command("run a grid of tasks x learners x optimism x seeds", sweep.add_arguments, sweep.run),
    "plot": Command("draw the paper's figures from run directories", plot.add_arguments, plot.run),
    "bench": Command("speed benchmarks; they print their figures", bench.add_arguments, bench.run),
}
"""The sub-commands of ``grasp-affordance``."""


def build_parser() -> argparse.ArgumentParser:
    """The full parser."""
    parser = OneLineParser(
        prog="grasp-affordance",
        description="Learn which grasps let a manipulation skill succeed.",
    )
    parser.add_argument("--version", action="version", version=f"grasp-affordance {__version__}")
    add_commands(parser, COMMANDS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    return run_main("grasp-affordance", build_parser(), COMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
