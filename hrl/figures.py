"""``hrl``'s figures of its runs for ``grasp-affordance plot``, which finds them through the entry points of
``pyproject.toml`` (group ``grasp_affordance.figures``, one per runner): Figures 2 and 9 from accuracy runs
(Algorithm 1) and Figure 5 (left) from deep-skill-chaining runs, drawn with grasp_affordance's curve
functions."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from grasp_affordance.errors import InputError
from grasp_affordance.plots.figures import (
    RunData,
    Table,
    draw_curve,
    figure_grid,
    legend,
    line_groups,
    lines_room,
    mean_curve,
    save_figure,
)

DSC_WINDOW = 20
"""Evaluations in Figure 5's moving average (the authors' ``plot.py``: 20 points, one every 10 episodes)."""

_ACCURACY_PANELS: list[tuple[Table, str, str]] = [
    ("metrics", "accuracy", "initiation accuracy"),
    ("metrics", "true_size", "true initiation-set size"),
    ("metrics", "predicted_size", "predicted initiation-set size"),
]


def figure_accuracy(runs: Sequence[RunData], out: str | os.PathLike[str], window: int = 1) -> Path:
    """Figure 2: initiation accuracy and true (and predicted) size per episode of Algorithm 1, one panel per
    domain, one line per method (and bonus)."""
    return figure_grid(
        runs,
        out,
        _ACCURACY_PANELS,
        "env",
        ["method", "optimism"],
        window=window,
        title="Initiation-set quality",
    )


def figure_accuracy_optimism(runs: Sequence[RunData], out: str | os.PathLike[str], window: int = 1) -> Path:
    """Figure 9: the competence-progress ablation of Algorithm 1, one row per domain, one panel per method."""
    return figure_grid(
        runs,
        out,
        _ACCURACY_PANELS,
        "method",
        ["optimism"],
        row_key="env",
        window=window,
        title="Optimism ablation",
    )


def write_accuracy_figures(runs: Sequence[RunData], out_dir: Path, window: int) -> list[Path]:
    """Figures 2 and 9 of accuracy runs (``fig2_accuracy.png``, ``fig9_optimism.png``), smoothed over
    ``window`` episodes, at most a tenth of the shortest run."""
    shortest = min(len(r.metrics.get("episode", ())) for r in runs)
    smooth = max(1, min(window, shortest // 10))
    return [
        figure_accuracy(runs, out_dir / "fig2_accuracy.png", smooth),
        figure_accuracy_optimism(runs, out_dir / "fig9_optimism.png", smooth),
    ]


def figure_dsc(runs: Sequence[RunData], out: str | os.PathLike[str], window: int = DSC_WINDOW) -> Path:
    """Figure 5 (left): evaluation success of robust DSC against training episodes (top; the rows of
    ``metrics.csv`` that hold an evaluation, each run's series a trailing mean over ``window`` evaluations) and
    the number of options in the chain (bottom, unsmoothed), one panel column per env, one line per initiation
    learner, mean ± standard error over seeds."""
    if window < 1:
        raise InputError(f"window must be at least 1 evaluation, got {window}")
    envs = sorted({r.config.get("env") for r in runs}, key=str)
    panels: list[tuple[str, int, str, tuple[float, float] | None]] = [
        ("eval_success", window, f"evaluation success (mean of last {window})", (-0.02, 1.02)),
        ("options", 1, "options in the chain", None),
    ]
    lines_at = [line_groups([r for r in runs if r.config.get("env") == env], ["initiation"]) for env in envs]
    room = lines_room(lines_at)
    fig = Figure(figsize=(5.2 * len(envs), (3.4 + room) * len(panels)))
    axes = fig.subplots(len(panels), len(envs), squeeze=False)
    for c, env in enumerate(envs):
        for p, (column, smooth, ylabel, ylim) in enumerate(panels):
            ax = axes[p][c]
            for label, lines in lines_at[c].items():
                draw_curve(ax, mean_curve(lines, "metrics", column, window=smooth), label)
            ax.set_title(str(env), fontsize="medium")
            ax.set_xlabel("episode")
            ax.set_ylabel(ylabel)
            if ylim is not None:
                ax.set_ylim(*ylim)
            else:  # a count of options
                ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(alpha=0.3)
            legend(ax, title="initiation", title_fontsize="small")
    fig.suptitle("Robust deep skill chaining")
    return save_figure(fig, Path(out))


def write_dsc_figures(runs: Sequence[RunData], out_dir: Path, window: int) -> list[Path]:
    """Figure 5 (left) of DSC runs (``fig5_dsc.png``), smoothed over :data:`DSC_WINDOW` evaluations, at most a
    tenth of the shortest run's; runs without an evaluation yet are left out. ``window`` (over episodes) does
    not apply: the curves are over evaluations."""
    evaluated = {id(r): int(np.sum(~np.isnan(r.metrics.get("eval_success", np.zeros(0))))) for r in runs}
    ready = [r for r in runs if evaluated[id(r)]]
    if not ready:
        return []
    smooth = max(1, min(DSC_WINDOW, min(evaluated[id(r)] for r in ready) // 10))
    return [figure_dsc(ready, out_dir / "fig5_dsc.png", smooth)]


__all__ = [
    "DSC_WINDOW",
    "figure_accuracy",
    "figure_accuracy_optimism",
    "figure_dsc",
    "write_accuracy_figures",
    "write_dsc_figures",
]
