"""Command-line options every hrl runner shares: where a run (or a sweep of runs) goes and how it is run; and
the given options of a command whose options are a function's keywords, as its keyword arguments."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from grasp_affordance.cli.options import Option, Options, add_options, given
from grasp_affordance.cli.sweep import add_running

OUTPUT: dict[str, Option] = {
    "out": Option("out", Path, "run directory", required=True),
    "resume": Option(
        "resume",
        bool,
        "continue the run at --out from its last checkpoint, with its stored settings",
        switch=True,
    ),
    "no_progress": Option("no_progress", bool, "a line per {unit} instead of a progress bar", switch=True),
}
"""Where one run goes and how it reports (``{unit}``: what one progress line stands for)."""


def no_config() -> None:
    """The defaults of a table whose options show none of a config's: each is required, a switch or says its
    own default."""


def add_output_args(p: argparse.ArgumentParser, grid: bool, unit: str) -> None:
    """``--out`` and, for a sweep (``grid``), the pool or Ray options; for one run ``--resume`` and
    ``--no-progress`` (``unit``: what one progress line stands for, e.g. "episode")."""
    if grid:
        add_running(p)
        return
    progress = OUTPUT["no_progress"]
    options = {**OUTPUT, "no_progress": progress._replace(help=progress.help.format(unit=unit))}
    add_options(p, options, no_config)


def arguments(args: argparse.Namespace, options: Options) -> dict[str, Any]:
    """The keyword arguments the given options of ``options`` stand for (by field; several values as a
    tuple): what is left out keeps the function's default."""
    values = given(args, options).items()
    return {options[name].field: tuple(v) if isinstance(v, list) else v for name, v in values}


__all__ = ["OUTPUT", "add_output_args", "arguments", "no_config"]
