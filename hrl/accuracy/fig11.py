"""Figure 11: one option's initiation set and IVF over the FourRooms grid, early and late in a run.

Read from a run's initiation snapshots (``RUN/initiation/ep_*.npz``); walls are grey, the subgoal is a star.
For the binary method, which has no IVF, the right column shows the classifier's probability instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.runs.rundir import RunDir
from hrl.accuracy.runner import list_snapshots, load_config
from hrl.fourrooms.layout import OPTION_NAMES, ROOM_CENTRES, load_layout


def _grid(
    walls: NDArray[np.bool_], positions: NDArray[np.float64], values: NDArray[np.float64]
) -> NDArray[np.float64]:
    grid = np.full(walls.shape, np.nan)
    cells = positions.astype(np.int64)
    grid[cells[:, 1], cells[:, 0]] = values
    return grid


def write_fig11(
    run_path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    option: int = 3,
    episodes: tuple[int, int] | list[int] | None = None,
) -> Path:
    """Draw the figure for ``option`` at two snapshot episodes (default: the first and the last); returns the PNG."""
    run = RunDir.open(run_path)
    cfg = load_config(run)
    if cfg.env != "fourrooms":
        raise InputError(f"Figure 11 is drawn for FourRooms runs; {str(run.path)!r} is a {cfg.env} run")
    if not 0 <= option < len(ROOM_CENTRES):
        raise InputError(f"option must be 0..{len(ROOM_CENTRES) - 1}, got {option}")
    found = dict(list_snapshots(run))
    if not found:
        raise InputError(f"run {str(run.path)!r} has no initiation snapshots yet")
    chosen = [min(found), max(found)] if episodes is None else [int(e) for e in episodes]
    missing = [e for e in chosen if e not in found]
    if missing:
        raise InputError(f"no snapshot after episode(s) {missing}; available: {sorted(found)}")
    layout = load_layout(cfg.fourrooms.layout_seed)
    walls = layout.walls
    fig = Figure(figsize=(8.4, 4.0 * len(chosen)))
    axes = fig.subplots(len(chosen), 2, squeeze=False)
    cmap_walls = np.where(walls, 0.6, np.nan)
    for row, episode in enumerate(chosen):
        with np.load(found[episode]) as snap:
            positions = snap["positions"]
            decisions = snap["decisions"][:, option].astype(np.float64)
            values = snap["values"][:, option]
            scores = snap["scores"][:, option]
        right, right_label = (
            (values, "IVF V(s, g)") if not np.all(np.isnan(values)) else (scores, "classifier probability")
        )
        for col, (data, label, cmap) in enumerate(
            [(decisions, "initiation set", "Blues"), (right, right_label, "viridis")]
        ):
            ax = axes[row][col]
            ax.imshow(cmap_walls, cmap="gray", vmin=0, vmax=1)
            im = ax.imshow(_grid(walls, positions, data), cmap=cmap, vmin=0, vmax=1)
            gx, gy = ROOM_CENTRES[option]
            ax.plot([gx], [gy], marker="*", color="red", markersize=14)
            ax.set_title(f"{label}, after episode {episode}", fontsize="medium")
            ax.set_xticks([])
            ax.set_yticks([])
            fig.colorbar(im, ax=ax, fraction=0.046)
    fig.suptitle(
        f"{cfg.method} ({cfg.optimism}), option {OPTION_NAMES[option]} {ROOM_CENTRES[option]}, seed {cfg.seed}"
    )
    fig.tight_layout()
    target = Path(out) if out is not None else run.path / "fig11.png"
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return target


__all__ = ["write_fig11"]
