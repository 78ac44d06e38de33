"""Which figures ``grasp-affordance plot`` draws for the runs of each runner.

A package whose runners write run directories registers a figure writer per runner as an entry point of the
group :data:`FIGURES_GROUP`, named as the runner (the ``runner`` of ``config.json``), in its
``pyproject.toml``::

    [project.entry-points."grasp_affordance.figures"]
    hrl-dsc = "hrl.figures:write_dsc_figures"

so this package draws them without importing that package by name (it must not import ``hrl``). An entry point
is loaded only when runs of its runner are plotted. Runs of a runner without one are manipulation runs
(Figures 3, 8 and 10), as those of ``bench`` and of runs that name no runner are.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol

from grasp_affordance.plots.figures import RunData, write_manipulation_figures

FIGURES_GROUP = "grasp_affordance.figures"
"""Entry-point group of the figure writers: each entry's name is a runner, its object a :class:`FigureWriter`."""


class FigureWriter(Protocol):
    """Draws the figures of the runs of one runner."""

    def __call__(self, runs: Sequence[RunData], out_dir: Path, window: int) -> list[Path]:
        """Write the figures ``runs`` give (at least one run, all of the writer's runner) as PNG files into
        ``out_dir`` and return their paths. ``window`` is ``plot --window``, the episodes of a moving average
        over training episodes; a writer whose curves are over something else may pass it over."""
        ...


def figure_writer(runner: str) -> FigureWriter:
    """The writer registered for ``runner`` under :data:`FIGURES_GROUP`, else the manipulation figures'."""
    found = entry_points(group=FIGURES_GROUP, name=runner)
    if not found:
        return write_manipulation_figures
    # Two installed packages claiming one runner would be a packaging error; the first is as good as any.
    writer: FigureWriter = next(iter(found)).load()
    return writer


def write_figures(runs: Sequence[RunData], out_dir: str | os.PathLike[str], window: int = 50) -> list[Path]:
    """Every figure ``runs`` give, into ``out_dir``: each runner's runs drawn by its :func:`figure_writer`
    (runs of runners that share one, as every runner without an entry point shares the manipulation figures',
    drawn together), the manipulation figures first and the others by runner name. ``window`` goes to every
    writer (:class:`FigureWriter`)."""
    groups: dict[FigureWriter, list[RunData]] = {write_manipulation_figures: []}
    for runner in sorted({str(r.config.get("runner", "")) for r in runs}):
        mine = [r for r in runs if str(r.config.get("runner", "")) == runner]
        groups.setdefault(figure_writer(runner), []).extend(mine)
    return [path for writer, mine in groups.items() if mine for path in writer(mine, Path(out_dir), window)]


__all__ = ["FIGURES_GROUP", "FigureWriter", "figure_writer", "write_figures"]
