"""The figure of a deep-skill-chaining run's chain after one episode (Figure 5, right; Figure 11's style): one
top-view panel per option of its learned initiation region over the maze, drawn from the episode's snapshot
(:class:`hrl.dsc.snapshot.Snapshot`), options named and coloured as :mod:`hrl.dsc.palette` says."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from hrl.dsc.chain_legend import (
    CANDIDATE_COLOR,
    CONTOUR_STYLES,
    EXECUTION_WIDTH,
    MAX_ENTRIES,
    PATH_GREY,
    PATH_WIDTH,
    PanelMarks,
    add_legend,
    option_rgb01,
)
from hrl.dsc.palette import option_name
from hrl.dsc.snapshot import Snapshot
from hrl.dsc.viewed_run import DSCRun, open_dsc_run

if TYPE_CHECKING:  # matplotlib loads when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

CHAIN_PANEL_IN = (4.6, 4.0)
"""Width and height [in] of one option's panel in :func:`figure_chain`."""
CHAIN_LEGEND_ROW_IN = 0.25
"""Height [in] of each row of the legend below :func:`figure_chain`'s panels."""
CHAIN_COLUMNS = 3
"""Panels per row of :func:`figure_chain`."""
CHAIN_DPI = 100
"""Resolution of :func:`figure_chain`'s PNG [dots per inch]: a panel is 460 × 400 pixels."""


@dataclass(frozen=True)
class _Raster:
    """Values at grid points as an image, NaN off the grid."""

    image: NDArray[np.float64]
    """``(ny, nx)``, row 0 at the lowest y."""
    xs: NDArray[np.float64]
    """x of each column's cell centres ``(nx,)`` [m]."""
    ys: NDArray[np.float64]
    """y of each row's cell centres ``(ny,)`` [m]."""


def _raster(grid_xy: NDArray[Any], values: NDArray[Any], spacing: float) -> _Raster | None:
    if len(grid_xy) == 0:
        return None
    lo = grid_xy.min(axis=0)
    idx = np.round((grid_xy - lo) / spacing).astype(np.int64)
    nx, ny = idx.max(axis=0) + 1
    image = np.full((ny, nx), np.nan)
    image[idx[:, 1], idx[:, 0]] = values
    return _Raster(image, lo[0] + spacing * np.arange(nx), lo[1] + spacing * np.arange(ny))


def _draw_region(fig: Figure, ax: Axes, snap: Snapshot, k: int, spacing: float, label: str) -> list[bool]:
    """Option ``k``'s probability as an image with its colour bar and threshold contours; whether each
    threshold's contour was drawn."""
    drawn = [False] * len(CONTOUR_STYLES)
    raster = _raster(snap.grid_xy, snap.probability[k], spacing)
    if raster is None:
        return drawn
    half = spacing / 2
    xs, ys, image = raster.xs, raster.ys, raster.image
    extent = (xs[0] - half, xs[-1] + half, ys[0] - half, ys[-1] + half)
    im = ax.imshow(
        image, origin="lower", extent=extent, cmap="viridis", vmin=0, vmax=1, interpolation="nearest"
    )
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label=label)
    finite = image[np.isfinite(image)]
    for i, (level, (style, line)) in enumerate(zip(snap.thresholds, CONTOUR_STYLES, strict=True)):
        # Only levels the data crosses: matplotlib warns about the others, and they would draw nothing.
        if len(xs) > 1 and len(ys) > 1 and finite.size and finite.min() < level < finite.max():
            ax.contour(xs, ys, np.ma.masked_invalid(image), levels=[level], colors=line, linestyles=style)
            drawn[i] = True
    return drawn


def _draw_panel(
    fig: Figure, ax: Axes, opened: DSCRun, snap: Snapshot, k: int, spacing: float, label: str
) -> PanelMarks:
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    contours = _draw_region(fig, ax, snap, k, spacing, label)
    boxes = opened.layout.wall_boxes()
    walls = [Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1]) for b in boxes]
    ax.add_collection(PatchCollection(walls, facecolor="0.55", edgecolor="0.45", linewidth=0.5))
    path = snap.path_xy
    ax.plot(path[:, 0], path[:, 1], color=PATH_GREY, linewidth=PATH_WIDTH, alpha=0.8)
    mine = snap.execution_option == k
    color = option_rgb01(k)
    for seg, ran in zip(snap.segments(), mine, strict=True):
        if ran:
            ax.plot(seg[:, 0], seg[:, 1], color=color, linewidth=EXECUTION_WIDTH, solid_capstyle="round")
    pursued = snap.execution_goal_xy[mine]
    ax.plot(
        pursued[:, 0],
        pursued[:, 1],
        "P",
        color=color,
        markeredgecolor="black",
        markersize=8,
        linestyle="none",
    )
    candidates = snap.subgoal_xy[snap.subgoal_option == k]
    ax.plot(candidates[:, 0], candidates[:, 1], "x", color=CANDIDATE_COLOR, markersize=4, linestyle="none")
    goal, start = snap.goal_xy, snap.true_start_xy
    ax.plot([goal[0]], [goal[1]], "*", color="gold", markeredgecolor="black", markersize=15)
    ax.plot([start[0]], [start[1]], "s", color="white", markeredgecolor="black", markersize=8)
    ax.set_xlim(boxes[:, 0].min(), boxes[:, 2].max())
    ax.set_ylim(boxes[:, 1].min(), boxes[:, 3].max())
    ax.set_aspect("equal")
    ax.tick_params(labelsize="x-small")
    parent = int(snap.parent[k])
    p = snap.probability[k]
    size = float(np.mean(p > snap.thresholds[0])) if len(p) else 0.0
    target = "the goal" if parent < 0 else option_name(parent)
    state = ", gestating" if bool(snap.gestating[k]) else ""
    reached = int(np.sum(snap.execution_success[mine]))
    ax.set_title(
        f"{option_name(k)} -> {target}{state}\nsize {size:.0%}, {reached}/{int(np.sum(mine))} executions reached",
        fontsize="small",
    )
    return PanelMarks(k, bool(np.any(mine)), len(candidates) > 0, (contours[0], contours[1]))


def _chain_grid(n_options: int) -> tuple[int, int, int]:
    cols = max(1, min(n_options, CHAIN_COLUMNS))
    return cols, math.ceil(max(n_options, 1) / cols), min(4, 2 * cols)


def chain_figure_size_in(n_options: int) -> tuple[float, float]:
    """Width and height [in] of :func:`figure_chain`'s figure for a chain of ``n_options`` options; times
    :data:`CHAIN_DPI`, the PNG's size in pixels."""
    cols, rows, legend_columns = _chain_grid(n_options)
    w, h = CHAIN_PANEL_IN
    return w * cols, h * rows + CHAIN_LEGEND_ROW_IN * math.ceil(MAX_ENTRIES / legend_columns) + 0.1


def draw_chain(opened: DSCRun, snap: Snapshot) -> Figure:
    """The figure :func:`figure_chain` writes, for the snapshot ``snap`` of the run ``opened``."""
    from matplotlib.figure import Figure

    n = snap.n_options
    cols, rows, legend_columns = _chain_grid(n)
    fig = Figure(figsize=chain_figure_size_in(n), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    spacing = snap.grid_spacing(opened.layout.cell_size_m / 4)
    label = "max over subgoals of V(s, g)" if opened.cfg.initiation == "ivf" else "initiation probability"
    marks = []
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k < n:
            marks.append(_draw_panel(fig, ax, opened, snap, k, spacing, label))
        else:
            ax.set_visible(False)
    row = opened.rows().get(snap.episode, {})
    outcome = {1.0: ", goal reached", 0.0: ", goal not reached"}.get(row.get("success", math.nan), "")
    cfg = opened.cfg
    # One panel is too narrow for the whole title on one line.
    fig.suptitle(
        f"{cfg.env}, {cfg.initiation} initiation, seed {cfg.seed}:{' ' if cols > 1 else chr(10)}"
        f"the chain after episode {snap.episode}{outcome}",
        fontsize="medium",
    )
    add_legend(fig, snap, marks, legend_columns)
    return fig


def figure_chain(
    run: str | os.PathLike[str], out: str | os.PathLike[str], episode: int | None = None
) -> Path:
    """Draw the chain after ``episode`` (default the last snapshot) as a PNG at ``out`` (written atomically);
    returns its path.

    One panel per option (top view, x and y [m]): its learned initiation probability over the grid (the
    classifier's output, or for the IVF learner the maximum over its subgoals of V(s, g)), the optimistic
    (dashed black) and pessimistic (solid white) threshold contours, its candidate subgoals, the walls, the
    goal and the true start, and the episode's path with this option's executions thick in its colour and
    their subgoals as filled crosses. The image is ``min(n, 3)`` × ``ceil(n / 3)`` panels of
    :data:`CHAIN_PANEL_IN` and a legend below (:func:`chain_figure_size_in`) at :data:`CHAIN_DPI`.
    """
    opened = open_dsc_run(run)
    snap = opened.load(max(opened.snapshots) if episode is None else int(episode))
    fig = draw_chain(opened, snap)
    target = Path(out)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=CHAIN_DPI)
    return target


__all__ = [
    "CHAIN_COLUMNS",
    "CHAIN_DPI",
    "CHAIN_LEGEND_ROW_IN",
    "CHAIN_PANEL_IN",
    "chain_figure_size_in",
    "draw_chain",
    "figure_chain",
]
