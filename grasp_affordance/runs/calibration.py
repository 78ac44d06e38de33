"""How well a learner's initiation probabilities at the start states match what the policy does from them.

From an evaluation (one greedy rollout per start, deterministic) and the learner's probabilities at the same
starts: the Brier score, and a reliability table of probability bins with the mean predicted probability and
the observed success rate in each (a calibrated learner has the two equal in every bin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class CalibrationBin:
    """The starts whose probability falls in ``[low, high)`` (the last bin includes 1)."""

    low: float
    """Lower edge of the bin."""
    high: float
    """Upper edge of the bin."""
    n_starts: int
    """Starts in the bin."""
    mean_probability: float
    """Their mean predicted probability (NaN when empty)."""
    success_rate: float
    """The fraction of them the policy succeeded from (NaN when empty)."""


def brier_score(probabilities: NDArray[np.floating], successes: NDArray[np.bool_]) -> float:
    """Mean squared difference between predicted probability and outcome (0 is perfect, 0.25 is a coin)."""
    p, y = _checked(probabilities, successes)
    return float(np.mean((p - y) ** 2))


def reliability(
    probabilities: NDArray[np.floating], successes: NDArray[np.bool_], n_bins: int = 5
) -> list[CalibrationBin]:
    """``n_bins`` equal-width probability bins over ``[0, 1]``."""
    p, y = _checked(probabilities, successes)
    if n_bins < 1:
        raise InputError(f"n_bins must be >= 1, got {n_bins}")
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.clip(np.digitize(p, edges[1:-1]), 0, n_bins - 1)
    out = []
    for b in range(n_bins):
        inside = which == b
        n = int(inside.sum())
        out.append(
            CalibrationBin(
                low=float(edges[b]),
                high=float(edges[b + 1]),
                n_starts=n,
                mean_probability=float(p[inside].mean()) if n else float("nan"),
                success_rate=float(y[inside].mean()) if n else float("nan"),
            )
        )
    return out


def _checked(
    probabilities: NDArray[np.floating], successes: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = np.asarray(probabilities, dtype=np.float64)
    y = np.asarray(successes, dtype=np.float64)
    if p.ndim != 1 or p.shape != y.shape or not len(p):
        raise InputError(f"need one probability per outcome, got shapes {p.shape} and {y.shape}")
    if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
        raise InputError("probabilities must lie in [0, 1]")
    return p, y


__all__ = ["CalibrationBin", "brier_score", "reliability"]
