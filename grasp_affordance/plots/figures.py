"""The paper's figures from run directories: success rate (Fig. 3), initiation accuracy and size (Fig. 8) and the
optimism ablation (Fig. 10) for the manipulation runs; other packages' runners register theirs
(:mod:`grasp_affordance.plots.registry`).

Reading and grouping are generic: runs are grouped by keys of their ``config.json`` (dotted for nested
configs) and any column of ``metrics.csv`` or ``eval.csv`` can be drawn as mean ± standard error over the
runs of a group, so ``hrl`` draws its figures with the same functions. Matplotlib is used through ``Figure``
objects with the Agg canvas, never pyplot, so nothing global changes and no display is needed.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.runs.rundir import find_runs, flatten

Table = Literal["metrics", "evals"]

_INITIATION_PANELS: list[tuple[Table, str, str]] = [
    ("evals", "accuracy", "initiation accuracy"),
    ("evals", "true_size", "true initiation-set size (fraction)"),
]


@dataclass(frozen=True)
class RunData:
    """What a figure needs from one run directory."""

    path: Path
    """The run directory."""
    config: dict[str, Any]
    """The flattened configuration (``task``, ``learner``, ``td3.batch_size``, ...) and ``runner``, the
    runner that wrote it."""
    metrics: dict[str, NDArray[np.float64]]
    """Numeric columns of ``metrics.csv``."""
    evals: dict[str, NDArray[np.float64]]
    """Numeric columns of ``eval.csv``."""
    damaged: int = 0
    """Rows and cells of the two tables passed over because they were damaged."""


@dataclass(frozen=True)
class Curve:
    """Mean ± standard error of one column over a group of runs, on the x values they all share."""

    x: NDArray[np.float64]
    """Shared x values (episodes), ``(K,)``."""
    mean: NDArray[np.float64]
    """Mean over runs, ``(K,)``."""
    se: NDArray[np.float64]
    """Standard error of the mean over runs (0 for a single run), ``(K,)``."""
    n_runs: int
    """How many runs went into it."""


def load_runs(paths: Iterable[str | os.PathLike[str]]) -> list[RunData]:
    """Every run at or below ``paths`` (sweep folders expand to their runs)."""
    runs = []
    for run in find_runs(paths):
        config = dict(flatten(run.config()), runner=run.runner)
        metrics, evals = run.metrics, run.evals
        columns = metrics.read_columns(), evals.read_columns()
        runs.append(RunData(run.path, config, *columns, damaged=metrics.skipped + evals.skipped))
    if not runs:
        raise InputError("no run directories found (a run directory holds config.json)")
    return runs


def group_runs(runs: Sequence[RunData], keys: Sequence[str]) -> dict[tuple[Any, ...], list[RunData]]:
    """Runs grouped by the values of ``keys`` (a missing key groups as ``None``), groups in sorted order."""
    groups: dict[tuple[Any, ...], list[RunData]] = {}
    for run in runs:
        groups.setdefault(tuple(run.config.get(k) for k in keys), []).append(run)
    return dict(sorted(groups.items(), key=lambda kv: tuple(str(v) for v in kv[0])))


REPLICATE_KEYS = ("seed", "candidates", "episodes")
"""Settings in which the runs one line averages may differ: the seed and what it draws (the paper protocol's
per-seed candidate set), and the budget (the line ends where the shortest run does)."""


def line_groups(runs: Sequence[RunData], keys: Sequence[str]) -> dict[str, list[RunData]]:
    """Runs grouped by the values of ``keys``, one line each, labelled by those values. Runs that agree on
    ``keys`` but differ in another setting (other than :data:`REPLICATE_KEYS`) are split into lines of their
    own, labelled with the settings that differ (``binary, none, clip_targets=True``): a mean over runs of
    different settings would be a curve of neither."""
    lines: dict[str, list[RunData]] = {}
    fixed = set(keys) | set(REPLICATE_KEYS)
    for values, group in group_runs(runs, keys).items():
        names = sorted({k for r in group for k in r.config} - fixed)
        differ: list[str] = []
        partitions: set[tuple[int, ...]] = set()
        for k in names:
            seen: dict[str, int] = {}
            partition = tuple(seen.setdefault(repr(r.config.get(k)), len(seen)) for r in group)
            # A setting that splits the runs as one named before it does (a value derived from it, as the
            # target range is from clip_targets) adds nothing to the label.
            if len(seen) > 1 and partition not in partitions:
                differ.append(k)
                partitions.add(partition)
        label = ", ".join(map(str, values))
        split: dict[str, list[RunData]] = {}
        for run in group:
            extra = ", ".join(f"{k}={run.config.get(k)}" for k in differ)
            split.setdefault(f"{label}, {extra}" if extra else label, []).append(run)
        lines.update(sorted(split.items()))
    return lines


def _trailing_mean(y: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    # The mean over the last `window` values (fewer at the start), so early episodes are not dropped.
    csum = np.concatenate([[0.0], np.cumsum(y)])
    idx = np.arange(1, len(y) + 1)
    lo = np.maximum(0, idx - window)
    return (csum[idx] - csum[lo]) / (idx - lo)


def mean_curve(
    runs: Sequence[RunData], table: Table, column: str, x: str = "episode", window: int = 1
) -> Curve:
    """``column`` of ``table`` averaged over ``runs`` after a trailing mean over ``window`` rows per run."""
    if window < 1:
        raise InputError(f"window must be at least 1 row, got {window}")
    series = []
    for run in runs:
        cols = getattr(run, table)
        if column not in cols or x not in cols:
            raise InputError(f"run {str(run.path)!r} has no {column!r} / {x!r} columns in its {table} table")
        keep = ~np.isnan(cols[column])
        series.append((cols[x][keep], _trailing_mean(cols[column][keep], window)))
    shared = functools.reduce(np.intersect1d, [xs for xs, _ in series])
    ys = np.stack([y[np.searchsorted(xs, shared)] for xs, y in series])  # (runs, K)
    n = len(runs)
    mean = ys.mean(axis=0)
    se = ys.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(mean)
    return Curve(shared.astype(np.float64), mean, se, n)


def curve_label(label: str, n_runs: int) -> str:
    """A curve's legend label: its line's label and how many runs it averages."""
    return f"{label} (n={n_runs})"


def draw_curve(ax: Axes, curve: Curve, label: str) -> None:
    """``curve`` on ``ax``: its mean as a line labelled ``label (n=…)`` and ± its standard error as a band."""
    (line,) = ax.plot(curve.x, curve.mean, label=curve_label(label, curve.n_runs))
    ax.fill_between(curve.x, curve.mean - curve.se, curve.mean + curve.se, color=line.get_color(), alpha=0.2)


_SHORT_LABELS = 34
"""Legend labels up to this many characters sit inside the axes; longer ones (lines split by a setting) below."""


def legend_room(labels: Sequence[str]) -> float:
    """Height a legend of ``labels`` takes below its axes [in]; 0 when the labels are short enough to go inside."""
    if max(map(len, labels), default=0) <= _SHORT_LABELS:
        return 0.0
    return 0.3 + 0.15 * len(labels)


def lines_room(panels: Iterable[Mapping[str, Sequence[RunData]]]) -> float:
    """The most ``legend_room`` any of ``panels`` (each one's ``line_groups``) needs [in]."""
    return max(legend_room([curve_label(k, len(v)) for k, v in lines.items()]) for lines in panels)


def legend(ax: Axes, **kwargs: Any) -> None:
    """The axes' legend: inside them while its labels are short, below them (under the x label) once a label
    names settings (the lines ``line_groups`` splits), where it covers no curve. A figure with legends below
    makes each panel ``legend_room`` taller so that the axes keep their size."""
    labels = ax.get_legend_handles_labels()[1]
    if legend_room(labels) == 0.0:
        ax.legend(fontsize="small", **kwargs)
    else:
        ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.2), **kwargs)


def save_figure(fig: Figure, path: Path) -> Path:
    """``fig`` laid out tightly, written as a PNG to ``path`` (atomically); returns ``path``."""
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def figure_grid(
    runs: Sequence[RunData],
    out: str | os.PathLike[str],
    panels: Sequence[tuple[Table, str, str]],
    col_key: str,
    line_keys: Sequence[str],
    row_key: str | None = None,
    window: int = 1,
    title: str = "",
    ylim: tuple[float, float] | None = (-0.02, 1.02),
) -> Path:
    """A grid of axes written as a PNG to ``out``: one column per value of ``col_key``; one row per
    ``(table, column, y label)`` of ``panels`` (for each value of ``row_key`` when given); one line, mean ±
    standard error, per value of ``line_keys`` (and of any other setting its runs differ in: ``line_groups``).
    ``window`` smooths ``metrics`` columns (trailing mean); ``ylim`` fixes the y range (rates by default;
    ``None`` lets matplotlib choose)."""
    rows = group_runs(runs, [row_key]) if row_key else {(): list(runs)}
    cols = sorted({r.config.get(col_key) for r in runs}, key=str)
    lines_at = {
        (r, c): line_groups([run for run in row_runs if run.config.get(col_key) == col_value], line_keys)
        for r, row_runs in enumerate(rows.values())
        for c, col_value in enumerate(cols)
    }
    room = lines_room(lines_at.values())
    fig = Figure(figsize=(4.2 * len(cols), (3.2 + room) * len(panels) * len(rows)))
    axes = fig.subplots(len(panels) * len(rows), len(cols), squeeze=False)
    for r, row_values in enumerate(rows):
        for p, (table, column, ylabel) in enumerate(panels):
            for c, col_value in enumerate(cols):
                ax = axes[r * len(panels) + p][c]
                smooth = window if table == "metrics" else 1
                for label, lines in lines_at[r, c].items():
                    draw_curve(ax, mean_curve(lines, table, column, window=smooth), label)
                where = [f"{row_key} = {row_values[0]}"] if row_key else []
                ax.set_title(", ".join([*where, f"{col_key} = {col_value}"]), fontsize="medium")
                ax.set_ylabel(ylabel)
                ax.set_xlabel("episode")
                if ylim is not None:
                    ax.set_ylim(*ylim)
                ax.grid(alpha=0.3)
                if lines_at[r, c]:
                    legend(ax)
    if title:
        fig.suptitle(title)
    return save_figure(fig, Path(out))


def figure_success(runs: Sequence[RunData], out: str | os.PathLike[str], window: int = 50) -> Path:
    """Figure 3: training success rate vs episodes, one panel per task, one line per learner (and bonus)."""
    panels: list[tuple[Table, str, str]] = [("metrics", "success", f"success rate (last {window} episodes)")]
    return figure_grid(
        runs, out, panels, "task", ["learner", "optimism"], window=window, title="Task success rate"
    )


def figure_initiation(runs: Sequence[RunData], out: str | os.PathLike[str]) -> Path:
    """Figure 8: initiation-set accuracy (top) and true initiation-set size (bottom) from ``eval.csv``."""
    return figure_grid(
        runs, out, _INITIATION_PANELS, "task", ["learner", "optimism"], title="Initiation sets"
    )


def figure_optimism(runs: Sequence[RunData], out: str | os.PathLike[str], window: int = 50) -> Path:
    """Figure 10: success rate with vs without the optimism bonus, one row per task, one panel per learner."""
    panels: list[tuple[Table, str, str]] = [("metrics", "success", "success rate")]
    return figure_grid(
        runs, out, panels, "learner", ["optimism"], row_key="task", window=window, title="Optimism ablation"
    )


def figure_run(run_dir: str | os.PathLike[str], out: str | os.PathLike[str], window: int = 10) -> Path:
    """One run's curves in one PNG: training success rate, initiation accuracy and true size."""
    success: tuple[Table, str, str] = ("metrics", "success", f"success rate (last {window} episodes)")
    panels = [success, *_INITIATION_PANELS]
    runs = load_runs([run_dir])
    return figure_grid(
        runs, out, panels, "task", ["learner", "optimism"], window=window, title=Path(run_dir).name
    )


def write_manipulation_figures(runs: Sequence[RunData], out_dir: Path, window: int) -> list[Path]:
    """Figures 3, 8 and 10 of manipulation runs into ``out_dir`` (``fig3_success.png``, ``fig8_initiation.png``
    when every run has evaluations of its initiation set, ``fig10_optimism.png``), success rates smoothed over
    ``window`` episodes."""
    written = [figure_success(runs, out_dir / "fig3_success.png", window)]
    if all("accuracy" in r.evals for r in runs):
        written.append(figure_initiation(runs, out_dir / "fig8_initiation.png"))
    written.append(figure_optimism(runs, out_dir / "fig10_optimism.png", window))
    return written


__all__ = [
    "Curve",
    "RunData",
    "Table",
    "draw_curve",
    "figure_grid",
    "figure_initiation",
    "figure_optimism",
    "figure_run",
    "figure_success",
    "group_runs",
    "load_runs",
    "mean_curve",
    "save_figure",
    "write_manipulation_figures",
]
