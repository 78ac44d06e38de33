"""Callbacks through which a face (the CLI's rerun live view, a test) watches a run without the runner knowing it.

The runner calls ``on_rollout`` after every training episode, then ``on_episode`` once its metrics row is on
disk, and ``on_evaluation`` after each evaluation. Hooks only observe: the runner's state and RNGs are the same
with or without them, so a run with hooks equals a run without. A hook may raise ``KeyboardInterrupt`` to stop
the run (the runner checkpoints first, as for Ctrl-C).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning.trajectory import Trajectory
from grasp_affordance.runs.metrics import Value


@dataclass(frozen=True)
class EpisodeEvent:
    """A training episode has been recorded."""

    episode: int
    """Episodes done so far, this one included (1-based)."""
    row: Mapping[str, Value]
    """The metrics row written for it."""
    scores: NDArray[np.float64]
    """Initiation scores (probability plus bonus) of every start when this episode's start was drawn, ``(N,)``."""
    probabilities: NDArray[np.float64]
    """The learner's initiation probabilities (no bonus) of every start at the same moment, ``(N,)``."""


@dataclass(frozen=True)
class RolloutEvent:
    """The trajectory of a training episode, for views that draw whole rollouts."""

    episode: int
    """Episodes done so far, this one included (1-based)."""
    trajectory: Trajectory
    """What the policy did; ``trajectory.start_index`` is the start it was run from."""
    object_qpos: NDArray[np.float64]
    """Object joint position after each step, ``(T,)`` [rad] or [m]."""
    first_step: int
    """Env steps the run had taken before this episode's first step (a run-wide step timeline)."""


@dataclass(frozen=True)
class EvaluationEvent:
    """An evaluation (one greedy rollout per evaluated start) has been recorded."""

    episode: int
    """Training episodes done when it was taken."""
    row: Mapping[str, Value]
    """The eval row written for it."""
    starts: NDArray[np.int64]
    """The evaluated starts, ``(M,)``."""
    decisions: NDArray[np.bool_]
    """The learner's initiation decision at each evaluated start, ``(M,)``."""
    successes: NDArray[np.bool_]
    """Whether the greedy rollout from each evaluated start succeeded, ``(M,)``."""
    scores: NDArray[np.float64]
    """The learner's scores (probability plus bonus) at every start at evaluation time, ``(N,)``."""


class TrainHooks(Protocol):
    """What the runner calls. Subclass it to inherit do-nothing callbacks and override the ones you need; any
    object with these four methods will do (a face need not import this module)."""

    # The bodies say `return None` rather than nothing: a protocol method with an empty body is abstract, and
    # subclasses are meant to inherit these do-nothing defaults.
    def on_rollout(self, event: RolloutEvent) -> None:
        """After each training episode, before its metrics row is written."""
        return None

    def on_episode(self, event: EpisodeEvent) -> None:
        """After each training episode's metrics row (and any evaluation or checkpoint) is written."""
        return None

    def on_evaluation(self, event: EvaluationEvent) -> None:
        """After each evaluation row is written."""
        return None

    def close(self) -> None:
        """At the end of the run (also after an interrupt)."""
        return None


class HookList(TrainHooks):
    """Several hooks called in order."""

    def __init__(self, hooks: Sequence[TrainHooks]) -> None:
        self.hooks = list(hooks)

    def on_rollout(self, event: RolloutEvent) -> None:
        for h in self.hooks:
            h.on_rollout(event)

    def on_episode(self, event: EpisodeEvent) -> None:
        for h in self.hooks:
            h.on_episode(event)

    def on_evaluation(self, event: EvaluationEvent) -> None:
        for h in self.hooks:
            h.on_evaluation(event)

    def close(self) -> None:
        for h in self.hooks:
            h.close()


__all__ = ["EpisodeEvent", "EvaluationEvent", "HookList", "RolloutEvent", "TrainHooks"]
