"""The figure of a deep-skill-chaining run's chain after one episode (Figure 5, right; Figure 11's style): one
top-view panel per option of its learned initiation region over the maze, drawn from the episode's snapshot
(:class:`hrl.dsc.snapshot.Snapshot`), options named and coloured as :mod:`hrl.dsc.viewed_run` says, and a
legend that lists only the marks some panel drew, in the colours they were drawn in."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from grasp_affordance.atomic import atomic_path
from hrl.dsc.snapshot import Snapshot
from hrl.dsc.viewed_run import DSCRun, open_dsc_run, option_name, option_rgb

if TYPE_CHECKING:  # matplotlib loads when a figure is drawn
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.typing import LineStyleType

CHAIN_PANEL_IN = (4.6, 4.0)
"""Width and height [in] of one option's panel in :func:`figure_chain`."""
CHAIN_DPI = 100
"""Resolution of :func:`figure_chain`'s PNG [dots per inch]: a panel is 460 × 400 pixels."""
MAX_ENTRIES = 8
"""The most entries :func:`legend_entries` makes (the figure leaves room for this many)."""

# Styles of the marks, shared by the panels and the legend (which draws markers at its own size), widths in
# [pt]; and the name, line style and colour of each threshold's contour.
_PATH: dict[str, Any] = {"color": "0.35", "linewidth": 0.8}
_EXECUTION: dict[str, Any] = {"linewidth": 2.6}
_PURSUED: dict[str, Any] = {"marker": "P", "markeredgecolor": "black", "linestyle": "none"}
_CANDIDATE: dict[str, Any] = {"marker": "x", "color": "magenta", "linestyle": "none"}
_GOAL: dict[str, Any] = {"marker": "*", "color": "gold", "markeredgecolor": "black", "linestyle": "none"}
_START: dict[str, Any] = {"marker": "s", "color": "white", "markeredgecolor": "black", "linestyle": "none"}
_CONTOURS: tuple[tuple[str, LineStyleType, str], ...] = (
    ("optimistic", "--", "black"),
    ("pessimistic", "-", "white"),
)


def option_rgb01(index: int) -> tuple[float, float, float]:
    """:func:`hrl.dsc.viewed_run.option_rgb` as matplotlib's 0-1 floats."""
    r, g, b = option_rgb(index)
    return r / 255, g / 255, b / 255


@dataclass(frozen=True)
class PanelMarks:
    """What one option's panel drew besides the marks every panel has (region, walls, goal, true start)."""

    option: int
    """The panel's option."""
    executed: bool
    """The option ran in the episode: its executions thick in its colour and the subgoals they pursued."""
    candidates: bool
    """The option has candidate subgoals."""
    contours: tuple[bool, bool]
    """Whether the optimistic and the pessimistic threshold's contour were drawn (the region crosses it)."""


def legend_entries(snap: Snapshot, panels: list[PanelMarks]) -> dict[str, Artist | tuple[Artist, ...]]:
    """Label and mark (a tuple: its marks side by side) of each kind of mark some panel of ``snap``'s figure
    drew (``panels``): the episode's path, the executions and the subgoals they pursued in the colour of every
    option that ran, the candidate subgoals, the goal, the true start and each threshold's contour."""
    from matplotlib.lines import Line2D

    ran = [option_rgb01(m.option) for m in panels if m.executed]
    entries: dict[str, Artist | tuple[Artist, ...]] = {}
    if len(snap.path_xy) > 1:
        entries["episode path"] = Line2D([], [], **_PATH)
    if ran:
        entries["the option's executions"] = tuple(Line2D([], [], color=c, **_EXECUTION) for c in ran)
        entries["subgoals they pursued"] = tuple(Line2D([], [], color=c, **_PURSUED) for c in ran)
    if any(m.candidates for m in panels):
        entries["candidate subgoals"] = Line2D([], [], **_CANDIDATE)
    entries["goal"] = Line2D([], [], markersize=12, **_GOAL)
    entries["true start"] = Line2D([], [], **_START)
    for i, (name, style, color) in enumerate(_CONTOURS):
        if any(m.contours[i] for m in panels):
            entries[f"{name} {float(snap.thresholds[i]):g}"] = Line2D([], [], color=color, linestyle=style)
    return entries


def _draw_region(fig: Figure, ax: Axes, snap: Snapshot, k: int, spacing: float, label: str) -> list[bool]:
    """Option ``k``'s probability as an image with its colour bar and threshold contours; whether each
    threshold's contour was drawn."""
    grid = snap.grid_xy
    if len(grid) == 0:
        return [False, False]
    lo = grid.min(axis=0)
    idx = np.round((grid - lo) / spacing).astype(np.int64)
    nx, ny = idx.max(axis=0) + 1
    image = np.full((ny, nx), np.nan)  # row 0 at the lowest y, NaN off the grid
    image[idx[:, 1], idx[:, 0]] = snap.probability[k]
    xs, ys = lo[0] + spacing * np.arange(nx), lo[1] + spacing * np.arange(ny)  # cell centres [m]
    half = spacing / 2
    extent = (xs[0] - half, xs[-1] + half, ys[0] - half, ys[-1] + half)
    im = ax.imshow(
        image, origin="lower", extent=extent, cmap="viridis", vmin=0, vmax=1, interpolation="nearest"
    )
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label=label)
    finite = image[np.isfinite(image)]
    drawn = [False, False]
    for i, (level, (_, style, line)) in enumerate(zip(snap.thresholds, _CONTOURS, strict=True)):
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
    ax.plot(snap.path_xy[:, 0], snap.path_xy[:, 1], alpha=0.8, **_PATH)
    mine = snap.execution_option == k
    color = option_rgb01(k)
    for seg, ran in zip(snap.segments(), mine, strict=True):
        if ran:
            ax.plot(seg[:, 0], seg[:, 1], color=color, solid_capstyle="round", **_EXECUTION)
    pursued = snap.execution_goal_xy[mine]
    ax.plot(pursued[:, 0], pursued[:, 1], color=color, markersize=8, **_PURSUED)
    candidates = snap.subgoal_xy[snap.subgoal_option == k]
    ax.plot(candidates[:, 0], candidates[:, 1], markersize=4, **_CANDIDATE)
    goal, start = snap.goal_xy, snap.true_start_xy
    ax.plot([goal[0]], [goal[1]], markersize=15, **_GOAL)
    ax.plot([start[0]], [start[1]], markersize=8, **_START)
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
    # Three panels per row; columns of the legend: two per panel column, at most four.
    cols = max(1, min(n_options, 3))
    return cols, math.ceil(max(n_options, 1) / cols), min(4, 2 * cols)


def chain_figure_size_in(n_options: int) -> tuple[float, float]:
    """Width and height [in] of :func:`figure_chain`'s figure for a chain of ``n_options`` options; times
    :data:`CHAIN_DPI`, the PNG's size in pixels."""
    cols, rows, legend_columns = _chain_grid(n_options)
    w, h = CHAIN_PANEL_IN
    legend_rows = math.ceil(MAX_ENTRIES / legend_columns)
    return w * cols, h * rows + 0.25 * legend_rows + 0.1  # a legend row is 0.25 in high


def draw_chain(opened: DSCRun, snap: Snapshot) -> Figure:
    """The figure :func:`figure_chain` writes, for the snapshot ``snap`` of the run ``opened``."""
    from matplotlib.figure import Figure
    from matplotlib.legend_handler import HandlerTuple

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
    entries = legend_entries(snap, marks)
    fig.legend(
        handles=list(entries.values()),
        labels=list(entries),
        # Each mark of a tuple as wide as it needs, side by side.
        handler_map={tuple: HandlerTuple(ndivide=None, pad=0.2)},
        loc="outside lower center",
        ncol=legend_columns,
        fontsize="small",
        facecolor="0.7",
    )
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
    "CHAIN_DPI",
    "CHAIN_PANEL_IN",
    "MAX_ENTRIES",
    "PanelMarks",
    "chain_figure_size_in",
    "draw_chain",
    "figure_chain",
    "legend_entries",
    "option_rgb01",
]
