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
from typing import Protocol, cast

from grasp_affordance import __version__
from grasp_affordance.cli.parser import OneLineParser
from grasp_affordance.errors import GraspAffordanceError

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


class _Command(Protocol):
    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


def _commands() -> dict[str, tuple[_Command, str]]:
    return {
        name: (cast(_Command, importlib.import_module(module_name)), help_text)
        for name, (module_name, help_text) in COMMANDS.items()
    }


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, _Command]]:
    """The full parser and the command objects by name."""
    parser = OneLineParser(
        prog="grasp-affordance",
        description="Learn which grasps let a manipulation skill succeed.",
    )
    parser.add_argument("--version", action="version", version=f"grasp-affordance {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands: dict[str, _Command] = {}
    for name, (command, help_text) in _commands().items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        command.add_arguments(p)
        commands[name] = command
    return parser, commands


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser, commands = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage error already printed as one line
        return stop.code if isinstance(stop.code, int) else 2
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return commands[args.command].run(args)
    except GraspAffordanceError as exc:
        print(f"grasp-affordance {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # A file system refusal found only while writing (a full disk, a folder made read-only meanwhile).
        where = f" {exc.filename!r}" if exc.filename else ""
        print(
            f"grasp-affordance {args.command}: error: cannot access{where}: {exc.strerror or exc}",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        print(f"grasp-affordance {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
