"""Views of a deep-skill-chaining run from its per-episode snapshots (``RUN/episodes/ep_*.npz``): a rerun
recording of the chain as it grows, and a Figure-11-style PNG of every option's initiation region.

Everything is in the maze's gym frame: ``x``, ``y`` [m] as the snapshots store them, ``z`` up with the floor at
``z = 0`` (the recording is 3-D so the viewer's 3-D view shows the maze from any angle; the PNG is a top view).
Option ``k`` of the chain is named ``goal`` for ``k = 0`` and ``option<k>`` otherwise, as in ``metrics.csv``;
execution option −1 is the global option.

Recording entities (timeline ``episode`` unless static)::

    world/maze/walls                  static: every wall block as a box, a quarter of a cell high
    world/goal, world/true_start      static: the task goal and the true start
    world/path                        the episode's xy path, one strip per execution, coloured by its option
    world/executions/subgoals         the subgoal each execution pursued, coloured by its option
    world/chain/<option>/initiation   the option's learned initiation probability at the snapshot's grid points,
                                      red (0) -> yellow -> green (1); points in the optimistic region are larger
    world/chain/<option>/subgoals     the option's candidate subgoals, in the option's colour
    episode/success, episode/steps, episode/options, episode/size/<option>, eval/success   scalars
"""

from __future__ import annotations

import math
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.runs.rundir import RunDir
from hrl.antmaze import MazeLayout
from hrl.dsc.config import DSCConfig
from hrl.dsc.option import GLOBAL
from hrl.dsc.runner import RUNNER, list_snapshots, load_config

if TYPE_CHECKING:  # rerun, MuJoCo (through the viz package) and matplotlib load when a view is drawn
    import rerun as rr
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

WORLD = "world"
"""Root entity of the recording's 3-D scene (``grasp_affordance.viz.WORLD``)."""
EPISODE_TIMELINE = "episode"
"""Sequence timeline of training episodes (``grasp_affordance.viz.EPISODE_TIMELINE``)."""

RECORDING_APP = "hrl_dsc"
"""Application id of the recordings :func:`record_dsc` writes."""
MAX_LOGGED_EPISODES = 200
"""Episodes a recording holds by default at most (plus the first and last): a 2000-episode run is strided."""
CHAIN_PANEL_IN = (4.6, 4.0)
"""Width and height [in] of one option's panel in :func:`figure_chain`."""
CHAIN_LEGEND_ROW_IN = 0.25
"""Height [in] of each row of the legend below :func:`figure_chain`'s panels."""
CHAIN_COLUMNS = 3
"""Panels per row of :func:`figure_chain`."""
CHAIN_DPI = 100
"""Resolution of :func:`figure_chain`'s PNG [dots per inch]: a panel is 460 × 400 pixels."""
OPTION_RGB: tuple[tuple[int, int, int], ...] = (
    (214, 39, 40),
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
)
"""Colours of chain options 0, 1, 2, ... (cycled); matplotlib's tab10 without its grey, which is the global
option's (:data:`GLOBAL_RGB`)."""
GLOBAL_RGB = (127, 127, 127)
"""Colour of the global option's executions."""
WALL_RGBA = (120, 120, 120, 255)
"""Colour of the wall blocks."""

_WALL_HEIGHT_CELLS = 0.25
"""Wall height [cells]: low, so that a view from above the maze at an angle still sees the floor behind a wall."""
_PATH_Z_CELLS = 0.1
"""Path and subgoals float this far above the floor [cells] so that the initiation points below stay visible."""
_REGION_Z_CELLS = 0.01
"""Height step [cells] between options' initiation layers, so that shown together they do not z-fight."""
_LEGEND_ENTRIES = 8
"""Entries of :func:`figure_chain`'s legend (its height depends on how many rows they take)."""
_SNAPSHOT_KEYS = (
    "path_xy",
    "execution_option",
    "execution_goal_xy",
    "execution_success",
    "execution_bounds",
    "grid_xy",
    "probability",
    "gestating",
    "parent",
    "subgoal_xy",
    "subgoal_option",
    "thresholds",
    "goal_xy",
    "true_start_xy",
)


def option_name(index: int) -> str:
    """``goal``, ``option<k>`` or ``global`` (for :data:`GLOBAL`), as the chain names option ``index``."""
    return "global" if index == GLOBAL else "goal" if index == 0 else f"option{index}"


def option_rgb(index: int) -> tuple[int, int, int]:
    """Colour (RGB 0-255) of option ``index`` in both views."""
    return GLOBAL_RGB if index == GLOBAL else OPTION_RGB[index % len(OPTION_RGB)]


@dataclass(frozen=True)
class Snapshot:
    """One episode's snapshot: its path and executions and every option's region after it (shapes as
    :meth:`hrl.dsc.runner.DSCExperiment.snapshot` writes them; ``E`` executions, ``M`` grid points)."""

    episode: int
    arrays: dict[str, NDArray[Any]]

    def __getitem__(self, key: str) -> NDArray[Any]:
        return self.arrays[key]

    @property
    def n_options(self) -> int:
        """Options of the chain after the episode."""
        return int(self.arrays["probability"].shape[0])

    def segments(self) -> list[NDArray[np.float64]]:
        """The path of each execution ``(T_i + 1, 2)`` [m]: consecutive ones share their end/start point."""
        path, bounds = self.arrays["path_xy"], self.arrays["execution_bounds"]
        return [path[bounds[i] : bounds[i + 1] + 1] for i in range(len(bounds) - 1)]


@dataclass(frozen=True)
class DSCRun:
    """A DSC run directory opened for viewing."""

    run: RunDir
    cfg: DSCConfig
    snapshots: dict[int, Path]
    """Snapshot file of each episode that has one."""

    @property
    def layout(self) -> MazeLayout:
        """The maze the run's agent moved in."""
        return MazeLayout.medium() if self.cfg.env == "antmaze-medium" else self.cfg.pointmaze.layout

    def rows(self) -> dict[int, dict[str, float]]:
        """``metrics.csv`` by episode (numeric cells; NaN where empty)."""
        cols = self.run.metrics.read_columns()
        episodes = cols.get("episode", np.zeros(0))
        return {int(e): {k: float(v[i]) for k, v in cols.items()} for i, e in enumerate(episodes)}

    def load(self, episode: int) -> Snapshot:
        """The snapshot after ``episode``; ``InputError`` when there is none or it is unreadable."""
        if episode not in self.snapshots:
            raise InputError(
                f"run {str(self.run.path)!r} has no snapshot of episode {episode}; available: "
                f"{describe_episodes(sorted(self.snapshots))}"
            )
        path = self.snapshots[episode]
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k]) for k in data.files}
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise InputError(f"snapshot {str(path)!r} is not a readable .npz file ({exc})") from None
        missing = [k for k in _SNAPSHOT_KEYS if k not in arrays]
        if missing:
            raise InputError(
                f"snapshot {str(path)!r} lacks {', '.join(missing)}; it needs every array of "
                "DSCExperiment.snapshot (re-run the episode with this version)"
            )
        return Snapshot(episode, arrays)


def describe_episodes(episodes: Sequence[int]) -> str:
    """``"episodes 1..12"`` for a contiguous list, else the list or its first and last few (for messages)."""
    if not episodes:
        return "none"
    if list(episodes) == list(range(episodes[0], episodes[-1] + 1)):
        return f"episodes {episodes[0]}..{episodes[-1]}"
    if len(episodes) <= 8:
        return "episodes " + ", ".join(map(str, episodes))
    head, tail = ", ".join(map(str, episodes[:3])), ", ".join(map(str, episodes[-3:]))
    return f"{len(episodes)} episodes: {head}, ..., {tail}"


def open_dsc_run(run: str | os.PathLike[str]) -> DSCRun:
    """The DSC run at ``run`` with at least one snapshot; ``InputError`` (one line) for a missing folder, a
    run of another runner, or a run without snapshots."""
    path = Path(run)
    if not (path / "config.json").is_file():
        raise InputError(
            f"{str(path)!r} is not a run directory (no config.json); give the --out folder of `python -m hrl dsc`"
        )
    opened = RunDir.open(path)
    if opened.runner != RUNNER:
        raise InputError(
            f"{str(path)!r} was written by runner {opened.runner!r}; DSC views read runs of "
            f"`python -m hrl dsc` (runner {RUNNER!r})"
        )
    snapshots = dict(list_snapshots(opened))
    if not snapshots:
        raise InputError(
            f"run {str(path)!r} has no episode snapshots (episodes/ep_*.npz) yet; wait for an episode"
        )
    return DSCRun(opened, load_config(opened), snapshots)


def strided_episodes(
    available: Sequence[int], every: int | None = None, limit: int = MAX_LOGGED_EPISODES
) -> list[int]:
    """Every ``every``-th episode of ``available`` (the multiples of ``every``, so evaluations at multiples of
    ``eval_every`` line up), plus the first and the last; ``every=None`` picks the smallest stride that keeps
    at most ``limit`` (+ 2) episodes."""
    found = sorted(set(available))
    if not found:
        return []
    if every is None:
        every = max(1, math.ceil(len(found) / limit))
    if every < 1:
        raise InputError(f"every must be at least 1 episode, got {every}")
    return sorted({found[0], found[-1], *(e for e in found if e % every == 0)})


def _xyz(xy: NDArray[Any], z: float) -> NDArray[np.float32]:
    xy = np.asarray(xy, dtype=np.float32).reshape(-1, 2)
    return np.concatenate([xy, np.full((len(xy), 1), z, dtype=np.float32)], axis=1)


def _grid_spacing(grid_xy: NDArray[Any], fallback: float) -> float:
    steps = [np.diff(np.unique(np.round(grid_xy[:, a], 6))) for a in (0, 1)]
    positive = np.concatenate(steps)
    positive = positive[positive > 1e-6]
    return float(positive.min()) if len(positive) else fallback


def _log_static(rec: rr.RecordingStream, layout: MazeLayout, first: Snapshot) -> None:
    import rerun as rr

    s = layout.cell_size_m
    boxes = layout.wall_boxes()
    height = _WALL_HEIGHT_CELLS * s
    centers = np.column_stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2])
    half = np.column_stack([(boxes[:, 2] - boxes[:, 0]) / 2, (boxes[:, 3] - boxes[:, 1]) / 2])
    rec.log(
        f"{WORLD}/maze/walls",
        rr.Boxes3D(
            centers=_xyz(centers, height / 2),
            half_sizes=_xyz(half, height / 2),
            colors=WALL_RGBA,
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
    )
    z = _PATH_Z_CELLS * s
    for name, xy, rgb in (
        ("goal", first["goal_xy"], (230, 180, 0)),
        ("true_start", first["true_start_xy"], (0, 0, 0)),
    ):
        rec.log(
            f"{WORLD}/{name}",
            rr.Points3D(_xyz(xy, z), radii=0.12 * s, colors=rgb, labels=name.replace("_", " ")),
            static=True,
        )


def _log_episode(
    rec: rr.RecordingStream, layout: MazeLayout, snap: Snapshot, row: dict[str, float] | None
) -> list[str]:
    import rerun as rr

    from grasp_affordance.viz import probability_colors

    s = layout.cell_size_m
    z = _PATH_Z_CELLS * s
    rec.set_time(EPISODE_TIMELINE, sequence=snap.episode)
    options = [int(k) for k in snap["execution_option"]]
    success = snap["execution_success"].astype(bool)
    rec.log(
        f"{WORLD}/path",
        rr.LineStrips3D(
            [_xyz(seg, z) for seg in snap.segments()],
            colors=[option_rgb(k) for k in options],
            radii=0.015 * s,
            labels=[option_name(k) for k in options],
        ),
    )
    rec.log(
        f"{WORLD}/executions/subgoals",
        rr.Points3D(
            _xyz(snap["execution_goal_xy"], z),
            colors=[option_rgb(k) for k in options],
            radii=np.where(success, 0.07, 0.05) * s,
            labels=[
                f"{option_name(k)} {'reached' if ok else 'missed'}"
                for k, ok in zip(options, success, strict=True)
            ],
            show_labels=False,
        ),
    )
    grid = snap["grid_xy"]
    radius = 0.3 * _grid_spacing(grid, s / 4)
    optimistic = float(snap["thresholds"][0])
    names = []
    for k in range(snap.n_options):
        name = option_name(k)
        names.append(name)
        p = snap["probability"][k]
        rec.log(
            f"{WORLD}/chain/{name}/initiation",
            rr.Points3D(
                _xyz(grid, _REGION_Z_CELLS * s * (k + 1)),
                colors=probability_colors(p),
                radii=np.where(p > optimistic, radius, 0.5 * radius),
            ),
        )
        # Logged even when empty, so the previous episode's subgoals do not linger in the view.
        mine = snap["subgoal_xy"][snap["subgoal_option"] == k]
        rec.log(
            f"{WORLD}/chain/{name}/subgoals",
            rr.Points3D(_xyz(mine, z), colors=option_rgb(k), radii=0.04 * s),
        )
        rec.log(f"episode/size/{name}", rr.Scalars(float(np.mean(p > optimistic)) if len(p) else 0.0))
    rec.log("episode/options", rr.Scalars(float(snap.n_options)))
    if row is not None:
        for key in ("success", "steps"):
            if key in row and not math.isnan(row[key]):
                rec.log(f"episode/{key}", rr.Scalars(row[key]))
        if not math.isnan(row.get("eval_success", math.nan)):
            rec.log("eval/success", rr.Scalars(row["eval_success"]))
    return names


def record_dsc(
    run: str | os.PathLike[str],
    rrd: str | os.PathLike[str],
    episodes: Sequence[int] | None = None,
    every: int | None = None,
) -> Path:
    """Write a rerun recording of the DSC run at ``run`` to ``rrd`` (an ``.rrd`` file, written atomically) and
    return its path; the entities are listed in this module's docstring.

    ``episodes`` names the snapshots to log (each must exist); by default every ``every``-th episode plus the
    first and the last (:func:`strided_episodes`), and without ``every`` a stride that keeps at most
    :data:`MAX_LOGGED_EPISODES` of them, so a 2000-episode run logs every 10th.
    """
    import rerun as rr

    from grasp_affordance.viz import close_recording, open_recording

    target = Path(rrd)
    if target.suffix != ".rrd":
        raise InputError(f"rerun recordings end in .rrd, got {str(target)!r}")
    opened = open_dsc_run(run)
    if episodes is not None and every is not None:
        raise InputError("give the episodes to log or a stride (every), not both")
    chosen = strided_episodes(list(opened.snapshots), every) if episodes is None else sorted(set(episodes))
    if not chosen:
        raise InputError(f"no episodes to log; available: {describe_episodes(sorted(opened.snapshots))}")
    missing = [e for e in chosen if e not in opened.snapshots]
    if missing:  # before anything is written
        opened.load(missing[0])
    first = opened.load(chosen[0])
    rows = opened.rows()
    layout = opened.layout
    with atomic_path(target) as tmp:
        rec = open_recording(RECORDING_APP, out=tmp)
        try:
            _log_static(rec, layout, first)
            shown: set[str] = set()
            for e in chosen:
                names = set(_log_episode(rec, layout, opened.load(e), rows.get(e)))
                for gone in shown - names:  # an option the chain no longer has leaves the view
                    rec.log(f"{WORLD}/chain/{gone}", rr.Clear(recursive=True))
                shown = names
        finally:
            close_recording(rec)
    return target


def _raster(
    grid_xy: NDArray[Any], values: NDArray[Any], spacing: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """``values`` at grid points as an image ``(ny, nx)`` (NaN off the grid) with its cell-centre x and y."""
    if len(grid_xy) == 0:
        return None
    lo = grid_xy.min(axis=0)
    idx = np.round((grid_xy - lo) / spacing).astype(np.int64)
    nx, ny = idx.max(axis=0) + 1
    image = np.full((ny, nx), np.nan)
    image[idx[:, 1], idx[:, 0]] = values
    return image, lo[0] + spacing * np.arange(nx), lo[1] + spacing * np.arange(ny)


def _rgb(index: int) -> tuple[float, float, float]:
    r, g, b = option_rgb(index)
    return r / 255, g / 255, b / 255


def _draw_panel(
    fig: Figure, ax: Axes, opened: DSCRun, snap: Snapshot, k: int, raster_spacing: float, label: str
) -> None:
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    layout = opened.layout
    boxes = layout.wall_boxes()
    thresholds = [float(t) for t in snap["thresholds"]]
    p = snap["probability"][k]
    raster = _raster(snap["grid_xy"], p, raster_spacing)
    if raster is not None:
        image, xs, ys = raster
        half = raster_spacing / 2
        extent = (xs[0] - half, xs[-1] + half, ys[0] - half, ys[-1] + half)
        im = ax.imshow(
            image, origin="lower", extent=extent, cmap="viridis", vmin=0, vmax=1, interpolation="nearest"
        )
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label=label)
        finite = image[np.isfinite(image)]
        # Only levels the data crosses: matplotlib warns about the others, and they would draw nothing.
        for level, style, line in zip(thresholds, ("--", "-"), ("black", "white"), strict=True):
            if len(xs) > 1 and len(ys) > 1 and finite.size and finite.min() < level < finite.max():
                ax.contour(xs, ys, np.ma.masked_invalid(image), levels=[level], colors=line, linestyles=style)
    walls = [Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1]) for b in boxes]
    ax.add_collection(PatchCollection(walls, facecolor="0.55", edgecolor="0.45", linewidth=0.5))
    path = snap["path_xy"]
    ax.plot(path[:, 0], path[:, 1], color="0.35", linewidth=0.8, alpha=0.8)
    options = snap["execution_option"]
    color = _rgb(k)
    for i, seg in enumerate(snap.segments()):
        if options[i] == k:
            ax.plot(seg[:, 0], seg[:, 1], color=color, linewidth=2.6, solid_capstyle="round")
    pursued = snap["execution_goal_xy"][options == k]
    ax.plot(
        pursued[:, 0],
        pursued[:, 1],
        "P",
        color=color,
        markeredgecolor="black",
        markersize=8,
        linestyle="none",
    )
    mine = snap["subgoal_xy"][snap["subgoal_option"] == k]
    ax.plot(mine[:, 0], mine[:, 1], "x", color="magenta", markersize=4, linestyle="none")
    goal, start = snap["goal_xy"], snap["true_start_xy"]
    ax.plot([goal[0]], [goal[1]], "*", color="gold", markeredgecolor="black", markersize=15)
    ax.plot([start[0]], [start[1]], "s", color="white", markeredgecolor="black", markersize=8)
    ax.set_xlim(boxes[:, 0].min(), boxes[:, 2].max())
    ax.set_ylim(boxes[:, 1].min(), boxes[:, 3].max())
    ax.set_aspect("equal")
    ax.tick_params(labelsize="x-small")
    parent = int(snap["parent"][k])
    runs = int(np.sum(options == k))
    reached = int(np.sum(snap["execution_success"][options == k]))
    size = float(np.mean(p > thresholds[0])) if len(p) else 0.0
    target = "the goal" if parent < 0 else option_name(parent)
    state = ", gestating" if bool(snap["gestating"][k]) else ""
    ax.set_title(
        f"{option_name(k)} -> {target}{state}\nsize {size:.0%}, {reached}/{runs} executions reached",
        fontsize="small",
    )


def _chain_grid(n_options: int) -> tuple[int, int, int]:
    cols = max(1, min(n_options, CHAIN_COLUMNS))
    return cols, math.ceil(max(n_options, 1) / cols), min(4, 2 * cols)


def chain_figure_size_in(n_options: int) -> tuple[float, float]:
    """Width and height [in] of :func:`figure_chain`'s figure for a chain of ``n_options`` options; times
    :data:`CHAIN_DPI`, the PNG's size in pixels."""
    cols, rows, legend_columns = _chain_grid(n_options)
    w, h = CHAIN_PANEL_IN
    return w * cols, h * rows + CHAIN_LEGEND_ROW_IN * math.ceil(_LEGEND_ENTRIES / legend_columns) + 0.1


def figure_chain(
    run: str | os.PathLike[str], out: str | os.PathLike[str], episode: int | None = None
) -> Path:
    """Draw the chain after ``episode`` (default the last snapshot) as a PNG at ``out`` (written atomically);
    returns its path.

    One panel per option (top view, x and y [m]): its learned initiation probability over the grid (the
    classifier's output, or for the IVF learner the maximum over its subgoals of V(s, g)), the optimistic
    (dashed white) and pessimistic (solid black) threshold contours, its candidate subgoals, the walls, the
    goal and the true start, and the episode's path with this option's executions thick in its colour and
    their subgoals as filled crosses. The image is ``min(n, 3)`` × ``ceil(n / 3)`` panels of
    :data:`CHAIN_PANEL_IN` and a legend below (:func:`chain_figure_size_in`) at :data:`CHAIN_DPI`.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    opened = open_dsc_run(run)
    chosen = max(opened.snapshots) if episode is None else int(episode)
    snap = opened.load(chosen)
    n = snap.n_options
    cols, rows, legend_columns = _chain_grid(n)
    fig = Figure(figsize=chain_figure_size_in(n), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    spacing = _grid_spacing(snap["grid_xy"], opened.layout.cell_size_m / 4)
    label = "max over subgoals of V(s, g)" if opened.cfg.initiation == "ivf" else "initiation probability"
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k < n:
            _draw_panel(fig, ax, opened, snap, k, spacing, label)
        else:
            ax.set_visible(False)
    row = opened.rows().get(chosen, {})
    outcome = {1.0: ", goal reached", 0.0: ", goal not reached"}.get(row.get("success", math.nan), "")
    cfg = opened.cfg
    # One panel is too narrow for the whole title on one line.
    fig.suptitle(
        f"{cfg.env}, {cfg.initiation} initiation, seed {cfg.seed}:{' ' if cols > 1 else chr(10)}"
        f"the chain after episode {chosen}{outcome}",
        fontsize="medium",
    )
    handles = [
        Line2D([], [], color="0.35", label="episode path"),
        Line2D([], [], color=_rgb(1), linewidth=2.6, label="the option's executions"),
        Line2D(
            [],
            [],
            marker="P",
            color="0.5",
            markeredgecolor="black",
            linestyle="none",
            label="pursued subgoal",
        ),
        Line2D([], [], marker="x", color="magenta", linestyle="none", label="candidate subgoals"),
        Line2D(
            [],
            [],
            marker="*",
            color="gold",
            markeredgecolor="black",
            markersize=12,
            linestyle="none",
            label="goal",
        ),
        Line2D(
            [], [], marker="s", color="white", markeredgecolor="black", linestyle="none", label="true start"
        ),
        Line2D([], [], color="black", linestyle="--", label=f"optimistic {float(snap['thresholds'][0]):g}"),
        Line2D([], [], color="white", label=f"pessimistic {float(snap['thresholds'][1]):g}"),
    ]
    fig.legend(
        handles=handles, loc="outside lower center", ncol=legend_columns, fontsize="small", facecolor="0.7"
    )
    target = Path(out)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=CHAIN_DPI)
    return target


__all__ = [
    "CHAIN_COLUMNS",
    "CHAIN_DPI",
    "CHAIN_LEGEND_ROW_IN",
    "CHAIN_PANEL_IN",
    "EPISODE_TIMELINE",
    "GLOBAL_RGB",
    "MAX_LOGGED_EPISODES",
    "OPTION_RGB",
    "RECORDING_APP",
    "WALL_RGBA",
    "WORLD",
    "DSCRun",
    "Snapshot",
    "chain_figure_size_in",
    "describe_episodes",
    "figure_chain",
    "open_dsc_run",
    "option_name",
    "option_rgb",
    "record_dsc",
    "strided_episodes",
]
