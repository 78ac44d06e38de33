"""The rerun view of a deep-skill-chaining run: a recording of the chain as it grows, from the run's
per-episode snapshots (``RUN/episodes/ep_*.npz``, :class:`hrl.dsc.snapshot.Snapshot`); the figure of the chain
after one episode is :mod:`hrl.dsc.chain_figure`.

Everything is in the maze's gym frame: ``x``, ``y`` [m] as the snapshots store them, ``z`` up with the floor at
``z = 0`` (3-D, so that the viewer's 3-D view shows the maze from any angle). Options are named and coloured as
:mod:`hrl.dsc.viewed_run` says.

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
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from hrl.antmaze import MazeLayout
from hrl.dsc.snapshot import Snapshot
from hrl.dsc.viewed_run import describe_episodes, open_dsc_run, option_name, option_rgb

if TYPE_CHECKING:  # rerun and MuJoCo (through the viz package) load when a recording is written
    import rerun as rr

WORLD = "world"
"""Root entity of the recording's 3-D scene (``grasp_affordance.viz.WORLD``)."""
EPISODE_TIMELINE = "episode"
"""Sequence timeline of training episodes (``grasp_affordance.viz.EPISODE_TIMELINE``)."""
MAX_LOGGED_EPISODES = 200
"""Episodes a recording holds by default at most (plus the first and last): a 2000-episode run is strided."""

_WALL_HEIGHT_CELLS = 0.25
"""Wall height [cells]: low, so that a view from above the maze at an angle still sees the floor behind a wall."""
_PATH_Z_CELLS = 0.1
"""Path and subgoals float this far above the floor [cells] so that the initiation points below stay visible."""
_REGION_Z_CELLS = 0.01
"""Height step [cells] between options' initiation layers, so that shown together they do not z-fight."""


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


def _log_static(rec: rr.RecordingStream, layout: MazeLayout, first: Snapshot) -> None:
    import rerun as rr

    s = layout.cell_size_m
    boxes = layout.wall_boxes()
    height = _WALL_HEIGHT_CELLS * s
    centers = (boxes[:, :2] + boxes[:, 2:]) / 2  # boxes: x0, y0, x1, y1
    half = (boxes[:, 2:] - boxes[:, :2]) / 2
    rec.log(
        f"{WORLD}/maze/walls",
        rr.Boxes3D(
            centers=_xyz(centers, height / 2),
            half_sizes=_xyz(half, height / 2),
            colors=(120, 120, 120, 255),
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
    )
    z = _PATH_Z_CELLS * s
    for name, xy, rgb in (
        ("goal", first.goal_xy, (230, 180, 0)),
        ("true_start", first.true_start_xy, (0, 0, 0)),
    ):
        rec.log(
            f"{WORLD}/{name}",
            rr.Points3D(_xyz(xy, z), radii=0.12 * s, colors=rgb, labels=name.replace("_", " ")),
            static=True,
        )


def _log_episode(
    rec: rr.RecordingStream, layout: MazeLayout, snap: Snapshot, row: dict[str, float]
) -> list[str]:
    import rerun as rr

    from grasp_affordance.viz import probability_colors

    s = layout.cell_size_m
    z = _PATH_Z_CELLS * s
    rec.set_time(EPISODE_TIMELINE, sequence=snap.episode)
    options = [int(k) for k in snap.execution_option]
    colors = [option_rgb(k) for k in options]
    success = snap.execution_success
    rec.log(
        f"{WORLD}/path",
        rr.LineStrips3D(
            [_xyz(seg, z) for seg in snap.segments()],
            colors=colors,
            radii=0.015 * s,
            labels=[option_name(k) for k in options],
        ),
    )
    rec.log(
        f"{WORLD}/executions/subgoals",
        rr.Points3D(
            _xyz(snap.execution_goal_xy, z),
            colors=colors,
            radii=np.where(success, 0.07, 0.05) * s,
            labels=[
                f"{option_name(k)} {'reached' if ok else 'missed'}"
                for k, ok in zip(options, success, strict=True)
            ],
            show_labels=False,
        ),
    )
    grid = snap.grid_xy
    radius = 0.3 * snap.grid_spacing(s / 4)
    optimistic = float(snap.thresholds[0])
    names = [option_name(k) for k in range(snap.n_options)]
    for k, name in enumerate(names):
        p = snap.probability[k]
        rec.log(
            f"{WORLD}/chain/{name}/initiation",
            rr.Points3D(
                _xyz(grid, _REGION_Z_CELLS * s * (k + 1)),
                colors=probability_colors(p),
                radii=np.where(p > optimistic, radius, 0.5 * radius),
            ),
        )
        # Logged even when empty, so the previous episode's subgoals do not linger in the view.
        mine = snap.subgoal_xy[snap.subgoal_option == k]
        rec.log(
            f"{WORLD}/chain/{name}/subgoals",
            rr.Points3D(_xyz(mine, z), colors=option_rgb(k), radii=0.04 * s),
        )
        rec.log(f"episode/size/{name}", rr.Scalars(float(np.mean(p > optimistic)) if len(p) else 0.0))
    rec.log("episode/options", rr.Scalars(float(snap.n_options)))
    for key in ("success", "steps", "eval_success"):
        if not math.isnan(row.get(key, math.nan)):
            rec.log("eval/success" if key == "eval_success" else f"episode/{key}", rr.Scalars(row[key]))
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
        rec = open_recording("hrl_dsc", out=tmp)
        try:
            _log_static(rec, layout, first)
            shown: set[str] = set()
            for e in chosen:
                names = set(_log_episode(rec, layout, opened.load(e), rows.get(e, {})))
                for gone in shown - names:  # an option the chain no longer has leaves the view
                    rec.log(f"{WORLD}/chain/{gone}", rr.Clear(recursive=True))
                shown = names
        finally:
            close_recording(rec)
    return target


__all__ = ["EPISODE_TIMELINE", "MAX_LOGGED_EPISODES", "WORLD", "record_dsc", "strided_episodes"]
