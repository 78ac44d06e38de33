"""``DSCRun``: a deep-skill-chaining run directory opened for its views (the rerun recording and the chain
figure): its config, maze, metrics rows and the snapshot of each episode that has one
(:class:`hrl.dsc.snapshot.Snapshot`); and how both views name and colour the chain's options."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasp_affordance.errors import InputError
from grasp_affordance.runs.rundir import RunDir
from hrl.antmaze import MazeLayout
from hrl.dsc.config import DSCConfig
from hrl.dsc.option import GLOBAL
from hrl.dsc.runner import RUNNER, list_snapshots, load_config
from hrl.dsc.snapshot import Snapshot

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
"""Colours of chain options 0, 1, 2, ... (cycled): matplotlib's tab10 without its grey, the global option's."""


def option_name(index: int) -> str:
    """``goal`` for option 0, ``option<k>`` for option ``k`` (as in ``metrics.csv``), ``global`` for
    :data:`hrl.dsc.option.GLOBAL`."""
    return "global" if index == GLOBAL else "goal" if index == 0 else f"option{index}"


def option_rgb(index: int) -> tuple[int, int, int]:
    """Colour (RGB 0-255) of option ``index`` in both views."""
    return (127, 127, 127) if index == GLOBAL else OPTION_RGB[index % len(OPTION_RGB)]


@dataclass(frozen=True)
class DSCRun:
    """A DSC run directory opened for viewing."""

    run: RunDir
    """The run directory."""
    cfg: DSCConfig
    """The configuration it was written with."""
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
        return Snapshot.load(self.snapshots[episode], episode)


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


__all__ = ["OPTION_RGB", "DSCRun", "describe_episodes", "open_dsc_run", "option_name", "option_rgb"]
