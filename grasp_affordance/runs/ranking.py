"""Rank a task's start states by learned initiation probability, with what each grasp touches.

``rank`` and ``view`` both use it: ``rank`` prints and writes ``ranking.csv``, ``view`` colours grasps by
``probability``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.runs.metrics import MetricsTable

if TYPE_CHECKING:
    # Only for annotations: hrl imports this package and must not load the grasp pipeline.
    from grasp_affordance.grasps.candidates import CandidateSet

RANKING_FILE = "ranking.csv"


@dataclass(frozen=True)
class RankedStart:
    """One start state and how promising the learner thinks it is."""

    rank: int
    """1 for the most promising start."""
    start: int
    """Row of the start in the candidate set."""
    probability: float
    """Learned initiation probability, without optimism bonus, in ``[0, 1]``."""
    score: float
    """Probability plus optimism bonus (what start sampling uses)."""
    grasp_index: int
    """The grasp the start realises (5 IK solutions share one)."""
    grasp_geom: str
    """The geom the grasp closes on."""
    on_moving_part: bool
    """Whether that geom moves with the object joint (only such grasps can succeed)."""


def rank_starts(
    probabilities: NDArray[np.float64], scores: NDArray[np.float64], candidates: CandidateSet
) -> list[RankedStart]:
    """All starts, most probable first (ties: higher score, then lower start index)."""
    p = np.asarray(probabilities, dtype=np.float64)
    s = np.asarray(scores, dtype=np.float64)
    if p.shape != (len(candidates),) or s.shape != p.shape:
        raise InputError(
            f"need one probability and one score per start ({len(candidates)}), got {p.shape} and {s.shape}"
        )
    order = np.lexsort((np.arange(len(p)), -s, -p))
    return [
        RankedStart(
            rank=r + 1,
            start=int(i),
            probability=float(p[i]),
            score=float(s[i]),
            grasp_index=int(candidates.grasp_index[i]),
            grasp_geom=str(candidates.grasp_geom[i]),
            on_moving_part=bool(candidates.on_moving_part[i]),
        )
        for r, i in enumerate(order)
    ]


def moving_precision(ranked: Sequence[RankedStart], top: int) -> float:
    """Fraction of the ``top`` best-ranked starts whose grasp is on the moving part."""
    head = ranked[:top]
    return float(np.mean([r.on_moving_part for r in head])) if head else 0.0


def write_ranking(path: str | os.PathLike[str], ranked: Sequence[RankedStart]) -> None:
    """Write ``ranked`` as a CSV, one row per start (replacing any earlier ranking)."""
    MetricsTable(path, index="rank").replace([asdict(r) for r in ranked])


__all__ = ["RANKING_FILE", "RankedStart", "moving_precision", "rank_starts", "write_ranking"]
