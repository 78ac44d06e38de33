"""``python -m hrl``: accuracy runs, deep skill chaining, Figure 11, Montezuma start states, benchmarks.

Bad input surfaces as one line on stderr and exit code 2. Heavy imports happen inside the commands.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from grasp_affordance import __version__
from grasp_affordance.cli.options import Command, Option, add_commands, add_options, run_main
from grasp_affordance.cli.parser import OneLineParser
from hrl.accuracy_commands import ACCURACY_COMMANDS, accuracy_config
from hrl.cli_args import arguments, keyword_defaults
from hrl.dsc_commands import DSC_COMMANDS

STARTS: dict[str, Option] = {
    "out": Option("out", Path, "start-state file to write (.npz)", required=True),
    "x_step": Option("x_step", int, "every k-th cell of each floor is tried"),
    "max_starts": Option("max_starts", int, "start states kept, evenly spaced"),
    "seed": Option("seed", int, "the emulator's seed"),
}
"""``montezuma-starts``' options: the file, and keywords of ``generate_starts``."""
BENCH: dict[str, Option] = {
    "seconds": Option("seconds", float, "time per measurement"),
    "no_montezuma": Option("montezuma", bool, "leave out Montezuma", switch=False),
    "no_antmaze": Option("antmaze", bool, "leave out the ant maze", switch=False),
    "sweeps": Option("sweeps", int, "symbolic FourRooms sweeps timed per width (0: none)"),
    "sweep_widths": Option("sweep_widths", int, "Rainbow widths of the timed sweeps", many=True),
    "json": Option(
        "json",
        bool,
        "then the figures as one JSON object on the last line (matmul_peak_flops, rainbow_symbolic, "
        "rainbow_pixels, ivf, classifier, td3, ...: updates_per_s, flops_per_update, floor_ratio)",
        switch=True,
    ),
}
"""``bench``'s options: keywords of ``run_benchmarks``, and the JSON line."""


def _run_starts(a: argparse.Namespace) -> int:
    from grasp_affordance.atomic import check_writable
    from hrl.montezuma.starts import generate_starts

    keywords = arguments(a, STARTS)
    out = keywords.pop("out")
    check_writable(out)
    starts = generate_starts(**keywords)
    starts.save(out)
    print(f"{len(starts)} start states -> {out}")
    return 0


def _run_bench(a: argparse.Namespace) -> int:
    import json

    from hrl.bench import run_benchmarks

    keywords = arguments(a, BENCH)
    as_json = keywords.pop("json", False)
    record: dict[str, Any] = {}
    for line in run_benchmarks(**keywords, record=record):
        print(line, flush=True)
    if as_json:
        print(json.dumps(record), flush=True)
    return 0


COMMANDS: dict[str, Command] = {
    **ACCURACY_COMMANDS,
    "montezuma-starts": Command(
        "rebuild the Montezuma start-state file",
        lambda p: add_options(p, STARTS, keyword_defaults("hrl.montezuma.starts", "generate_starts")),
        _run_starts,
    ),
    **DSC_COMMANDS,
    "bench": Command(
        "env steps/s and learner updates/s: FourRooms, Montezuma (symbolic and pixels) and the ant maze",
        lambda p: add_options(p, BENCH, keyword_defaults("hrl.bench", "run_benchmarks")),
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


__all__ = ["COMMANDS", "accuracy_config", "build_parser", "main"]
