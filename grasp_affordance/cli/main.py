"""``grasp-affordance``: one command line for candidates, training, evaluation, sweeps, plots, views, benchmarks.

Each sub-command lives in its own module with ``add_arguments(parser)`` and ``run(args) -> int``; modules
import their heavy dependencies inside ``run`` so that ``--help`` stays instant. Bad input surfaces as one
line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from grasp_affordance import __version__
from grasp_affordance.cli.options import Command, add_commands, run_main
from grasp_affordance.cli.parser import OneLineParser

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "candidates": ("grasp_affordance.cli.candidates", "generate a grasp candidate set for an object"),
    "view": ("grasp_affordance.cli.view", "write a rerun recording of a candidate set or a run"),
    "train": ("grasp_affordance.cli.train", "train a skill and its initiation learner"),
    "eval": ("grasp_affordance.cli.evaluate", "success rate, initiation accuracy and size of a run now"),
    "rank": ("grasp_affordance.cli.rank", "rank a run's start states by learned initiation probability"),
    "sweep": ("grasp_affordance.cli.sweep", "run a grid of tasks x learners x optimism x seeds"),
    "plot": ("grasp_affordance.cli.plot", "draw the paper's figures from run directories"),
    "bench": ("grasp_affordance.cli.bench", "speed benchmarks; they print their figures"),
}


def _commands() -> dict[str, Command]:
    commands = {}
    for name, (module_name, help_text) in COMMANDS.items():
        module = importlib.import_module(module_name)
        commands[name] = Command(help_text, module.add_arguments, module.run)
    return commands


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Command]]:
    """The full parser and the commands by name."""
    parser = OneLineParser(
        prog="grasp-affordance",
        description="Learn which grasps let a manipulation skill succeed.",
    )
    parser.add_argument("--version", action="version", version=f"grasp-affordance {__version__}")
    commands = _commands()
    add_commands(parser, commands)
    return parser, commands


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser, commands = build_parser()
    return run_main("grasp-affordance", parser, commands, argv)


if __name__ == "__main__":
    sys.exit(main())
