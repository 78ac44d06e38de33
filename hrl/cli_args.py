"""Command-line options every hrl runner shares: where a run (or a sweep of runs) goes and how it is run."""

from __future__ import annotations

import argparse
from pathlib import Path

from grasp_affordance.cli.sweep import add_running


def add_output_args(p: argparse.ArgumentParser, grid: bool, unit: str) -> None:
    """``--out`` and, for a sweep (``grid``), the pool or Ray options; for one run ``--resume`` and
    ``--no-progress`` (``unit``: what one progress line stands for, e.g. "episode")."""
    if grid:
        add_running(p)
        return
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run at --out from its last checkpoint, with its stored settings",
    )
    p.add_argument("--no-progress", action="store_true", help=f"a line per {unit} instead of a progress bar")


__all__ = ["add_output_args"]
