"""Command-line pieces every hrl runner shares: where a run (or a sweep of runs) goes and how it is run, the
configuration a run command runs, a sweep's report; and the given options of a command whose options are a
function's keywords, as its keyword arguments."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from importlib import import_module
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, TypeVar

from grasp_affordance.cli.options import Option, Options, add_options, given, signature_defaults
from grasp_affordance.cli.sweep import add_running, sweep_config

if TYPE_CHECKING:
    from grasp_affordance.runs import RunConfig, RunFunction, RunKind, SweepJob, SweepOutcome

C = TypeVar("C", bound="RunConfig")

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
SETTINGS_FREE = frozenset({"out", "resume", "episodes", "no_progress"})
"""A run command's options that are not run settings: a resumed run may be given them."""


def keyword_defaults(module: str, name: str) -> Callable[[], SimpleNamespace]:
    """The keyword defaults of the function or config class ``module.name`` (:func:`signature_defaults`),
    imported only when ``--help`` shows them, so that it stays instant."""
    return lambda: signature_defaults(getattr(import_module(module), name))


def add_output_args(p: argparse.ArgumentParser, grid: bool, unit: str) -> None:
    """``--out`` and, for a sweep (``grid``), the pool or Ray options; for one run ``--resume`` and
    ``--no-progress`` (``unit``: what one progress line stands for, e.g. "episode")."""
    if grid:
        add_running(p)
        return
    progress = OUTPUT["no_progress"]
    options = {**OUTPUT, "no_progress": progress._replace(help=progress.help.format(unit=unit))}
    add_options(p, options, lambda: None)  # each required, a switch or saying its own default


def run_config(
    a: argparse.Namespace, given: set[str], kind: RunKind[C], config: Callable[[argparse.Namespace], C]
) -> C:
    """The configuration a run command runs: ``config(a)``, or with ``--resume`` the stored one of the run at
    ``--out`` (a missing run is an error), ``--episodes`` applied; the run settings among ``given``, the
    options the command line spelled out, must be the stored ones."""
    if not a.resume:
        return config(a)
    spelled = (lambda: config(a)) if given - SETTINGS_FREE else None
    return kind.resumed(a.out, spelled, a.episodes)


def run_grid(
    a: argparse.Namespace,
    run: RunFunction,
    jobs: Sequence[SweepJob],
    table: Callable[[Sequence[SweepOutcome]], str],
    figures: str,
) -> int:
    """Run a sweep's ``jobs`` with ``run`` on the pool or Ray of ``a``, a line per run as it ends, then
    ``table`` of the outcomes and the command that draws ``figures``; the exit code is 1 if a run failed."""
    from grasp_affordance.runs import run_sweep

    def report(o: SweepOutcome) -> None:
        print(f"[{o.status}] {o.job.name}" + (f": {o.error}" if o.error else ""), flush=True)

    outcomes = run_sweep(run, jobs, sweep_config(a, len(jobs)), on_outcome=report)
    print(table(outcomes))
    print(f"{figures}: grasp-affordance plot {a.out} --out {a.out}/plots")
    return 1 if any(o.status == "failed" for o in outcomes) else 0


def arguments(args: argparse.Namespace, options: Options) -> dict[str, Any]:
    """The keyword arguments the given options of ``options`` stand for (by field; several values as a
    tuple): what is left out keeps the function's default."""
    values = given(args, options).items()
    return {options[name].field: tuple(v) if isinstance(v, list) else v for name, v in values}


__all__ = ["add_output_args", "arguments", "keyword_defaults", "run_config", "run_grid"]
