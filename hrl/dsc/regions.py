"""Initiation regions over the maze's xy: a grid of states over free space and the fraction of it each option
admits (the per-episode initiation-set sizes, and what the views draw)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hrl.antmaze import MazeLayout
from hrl.dsc.chain import SkillChain


def free_grid_xy(layout: MazeLayout, spacing_m: float) -> NDArray[np.float64]:
    """Points ``(M, 2)`` [m] on a square grid of ``spacing_m`` over the maze's free space."""
    xmin, ymin, xmax, ymax = layout.bounds_xy
    xs = np.arange(xmin + spacing_m / 2, xmax, spacing_m)
    ys = np.arange(ymin + spacing_m / 2, ymax, spacing_m)
    points = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1).reshape(-1, 2)
    return points[layout.free_mask(points)]


def grid_states(grid_xy: NDArray[Any], reference: NDArray[Any]) -> NDArray[np.float32]:
    """``reference`` ``(D,)`` (a start state) moved to every grid point: states ``(M, D)``."""
    states = np.repeat(np.asarray(reference, dtype=np.float32)[None], len(grid_xy), axis=0)
    states[:, :2] = grid_xy
    return states


def region_probabilities(chain: SkillChain, states: NDArray[Any]) -> NDArray[np.float64]:
    """Each option's learned initiation probability at ``states``: ``(n_options, M)``."""
    return np.stack([chain.probability(o, states) for o in chain.options])


def initiation_sizes(chain: SkillChain, probabilities: NDArray[Any]) -> dict[str, float]:
    """``<option>_size``: the fraction of grid states where the option's learned probability
    (``probabilities`` ``(n_options, M)`` from :func:`region_probabilities`) exceeds the optimistic threshold
    (gestation, which admits everything meanwhile, is not counted), and ``<option>_gestating``."""
    out: dict[str, float] = {}
    for option, p in zip(chain.options, probabilities, strict=True):
        out[f"{option.name}_size"] = float(np.mean(p > chain.cfg.optimistic_threshold))
        out[f"{option.name}_gestating"] = float(option.gestating)
    return out


__all__ = ["free_grid_xy", "grid_states", "initiation_sizes", "region_probabilities"]
