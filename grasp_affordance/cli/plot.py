"""``grasp-affordance plot RUNS... --out DIR``: the paper's figures from run directories: 3, 8 and 10 of
manipulation runs, and those other packages register for their runners (``hrl``: 2 and 9 of accuracy runs, 5 of
DSC runs; :mod:`grasp_affordance.plots.registry`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class PlotConfig:
    """How ``plot`` draws."""

    window: int = 50
    """Episodes in the success-rate moving average."""

    def __post_init__(self) -> None:
        if not (isinstance(self.window, int) and self.window >= 1):
            raise InputError(f"window must be at least 1, got {self.window!r}")


OPTIONS: dict[str, Option] = {
    "window": Option("window", int, "episodes in the success-rate moving average"),
}
"""The options of ``plot`` over its ``PlotConfig``."""
OUTPUT: dict[str, Option] = {"out": Option("out", str, "folder for the PNG files", required=True)}
"""Where ``plot`` writes."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``plot``."""
    parser.add_argument("runs", metavar="RUNS", nargs="+", help="run directories or folders of runs (sweeps)")
    add_options(parser, OPTIONS, PlotConfig)
    add_options(parser, OUTPUT, lambda: None)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from grasp_affordance.atomic import check_writable
    from grasp_affordance.plots import load_runs, write_figures

    cfg = apply(PlotConfig(), given(args, OPTIONS), OPTIONS)
    check_writable(Path(args.out) / "figure.png")
    runs = load_runs(args.runs)
    for run in runs:
        if run.damaged:
            print(
                f"grasp-affordance plot: warning: {run.damaged} damaged rows or cells skipped in {run.path}",
                file=sys.stderr,
            )
    for path in write_figures(runs, args.out, window=cfg.window):
        print(path)
    print(f"from {len(runs)} runs")
    return 0
