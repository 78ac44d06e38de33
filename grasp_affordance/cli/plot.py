"""``grasp-affordance plot RUNS... --out DIR``: Figures 3, 8 and 10 of the paper from run directories."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``plot``."""
    parser.add_argument("runs", metavar="RUNS", nargs="+", help="run directories or folders of runs (sweeps)")
    parser.add_argument("--out", required=True, help="folder for the PNG files")
    parser.add_argument("--window", type=int, default=50, help="episodes in the success-rate moving average")


def run(args: argparse.Namespace) -> int:
    from grasp_affordance.plots import load_runs, write_figures

    runs = load_runs(args.runs)
    for path in write_figures(runs, args.out, window=args.window):
        print(path)
    print(f"from {len(runs)} runs")
    return 0
