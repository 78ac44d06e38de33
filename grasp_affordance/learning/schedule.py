"""When gradient steps are due: the one rule by which every learner that trains from a replay (TD3 in both
runners, the IVF, Rainbow) turns stored transitions into gradient steps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from grasp_affordance.errors import InputError

RATE_DENOMINATOR = 10**6
"""A rate given as a float is read as the nearest fraction with at most this denominator, so ``0.1`` is one step
per 10 transitions exactly and 30 transitions earn 3 steps, not the 4 that ``ceil(30 * 0.1)`` gives in floats."""


@dataclass(frozen=True)
class UpdateSchedule:
    """The gradient steps a learner takes for the transitions it stored since its last update (``pending``)."""

    rate: Fraction
    """Steps each stored transition earns, exact (one per 4 transitions never drifts)."""
    learning_starts: int
    """Transitions the replay must hold before any step is due; those stored earlier earn nothing."""
    min_steps: int = 0
    """Steps due at every update once learning has started, whatever is pending."""
    max_steps: int | None = None
    """Cap on the steps of one update (``None``: no cap)."""
    round_up: bool = False
    """A part step earned counts as a whole one; otherwise it is dropped with the pending count."""

    def __post_init__(self) -> None:
        if self.rate < 0 or self.learning_starts < 0 or self.min_steps < 0:
            raise InputError(
                f"an update schedule needs rate, learning_starts and min_steps >= 0, got {self.rate}, "
                f"{self.learning_starts}, {self.min_steps}"
            )
        if self.max_steps is not None and self.max_steps < self.min_steps:
            raise InputError(
                f"max_steps must be >= min_steps ({self.min_steps}) or None, got {self.max_steps}"
            )

    @classmethod
    def per_transition(
        cls,
        rate: float,
        learning_starts: int,
        *,
        min_steps: int = 0,
        max_steps: int | None = None,
        round_up: bool = False,
    ) -> UpdateSchedule:
        """The schedule of a rate given as a float (a config's ``updates_per_*``), see :data:`RATE_DENOMINATOR`."""
        if not math.isfinite(rate):
            raise InputError(f"an update rate must be finite, got {rate}")
        exact = Fraction(rate).limit_denominator(RATE_DENOMINATOR)
        return cls(exact, learning_starts, min_steps, max_steps, round_up)

    def due(self, pending: int, stored: int) -> int:
        """Steps to take now for ``pending`` new transitions with ``stored`` in the replay."""
        if stored < self.learning_starts:
            return 0
        earned = pending * self.rate
        n = max(self.min_steps, math.ceil(earned) if self.round_up else math.floor(earned))
        return n if self.max_steps is None else min(n, self.max_steps)


__all__ = ["RATE_DENOMINATOR", "UpdateSchedule"]
