"""Rolling a policy out from a start state of the task env, and Appendix D's evaluation.

Evaluation resets the task to each evaluated start, records the learner's initiation decision there, runs the
policy once (greedy, or with its exploration noise) and compares: accuracy is the agreement of decision and outcome, the true initiation-set
size the fraction of starts the policy succeeds from. Evaluation never changes the agent, the learner or any
random stream of the runner, so a run evaluated more often trains exactly the same.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import InitiationLearner
from grasp_affordance.learning import Trajectory

ActionFunction = Callable[[NDArray[np.float32]], NDArray[np.float32]]
"""What acts in a rollout: observation ``(D,)`` → action ``(A,)`` in ``[-1, 1]`` (``initiation.Policy`` is the
batched torch policy an IVF evaluates)."""

StepCallback = Callable[[NDArray[np.float32], NDArray[np.float32], float, NDArray[np.float32], bool], None]
"""Called after every step with ``(obs, action, reward, next_obs, terminated)``, e.g. to train on the fly."""


@dataclass(frozen=True)
class Episode:
    """One rollout from one start."""

    trajectory: Trajectory
    """The transitions; ``successes`` is the task's success test after each step."""
    object_qpos: NDArray[np.float64]
    """Object joint position after each step, ``(T,)`` [rad] for door and lever, [m] for slide."""

    @property
    def ret(self) -> float:
        """Undiscounted return of the episode."""
        return float(self.trajectory.rewards.sum())


def run_episode(
    env: gym.Env[Any, Any], start: int, policy: ActionFunction, on_step: StepCallback | None = None
) -> Episode:
    """Reset ``env`` to ``start`` and act with ``policy`` until the episode terminates or is truncated."""
    obs, _ = env.reset(options={"start": start})
    steps = []
    done = False
    while not done:
        action = policy(obs)
        nxt, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step(obs, action, float(reward), nxt, bool(terminated))
        steps.append(
            (obs, action, reward, nxt, terminated, bool(info["success"]), float(info["object_qpos"]))
        )
        obs = nxt
        done = bool(terminated or truncated)
    observations, actions, rewards, next_obs, terminals, successes, qpos = zip(*steps, strict=True)
    trajectory = Trajectory(
        observations=np.asarray(observations, dtype=np.float32),
        actions=np.asarray(actions, dtype=np.float32),
        rewards=np.asarray(rewards, dtype=np.float32),
        next_observations=np.asarray(next_obs, dtype=np.float32),
        terminals=np.asarray(terminals, dtype=bool),
        successes=np.asarray(successes, dtype=bool),
        start_index=start,
    )
    return Episode(trajectory, np.asarray(qpos, dtype=np.float64))


@dataclass(frozen=True)
class InitiationAgreement:
    """Initiation decisions against outcomes at some starts: Appendix D's accuracy and the two set sizes."""

    decisions: NDArray[np.bool_]
    """The learner's membership decision at each start, ``(M,)``."""
    successes: NDArray[np.bool_]
    """Whether the rollout from each start succeeded, ``(M,)``."""

    def __post_init__(self) -> None:
        if np.shape(self.decisions) != np.shape(self.successes) or np.ndim(self.decisions) != 1:
            raise InputError(
                f"decisions and successes must be two (M,) arrays, got shapes {np.shape(self.decisions)} and "
                f"{np.shape(self.successes)}"
            )

    @property
    def accuracy(self) -> float:
        """Fraction of starts where decision and outcome agree."""
        return float(np.mean(self.decisions == self.successes))

    @property
    def true_size(self) -> float:
        """Fraction of starts from which the rollout succeeds (the true initiation set)."""
        return float(np.mean(self.successes))

    @property
    def predicted_size(self) -> float:
        """Fraction of starts the learner puts in the initiation set."""
        return float(np.mean(self.decisions))

    def measures(self) -> dict[str, float]:
        """``accuracy``, ``true_size`` and ``predicted_size``, in that order (the metrics tables' columns)."""
        return {"accuracy": self.accuracy, "true_size": self.true_size, "predicted_size": self.predicted_size}


@dataclass(frozen=True)
class Evaluation(InitiationAgreement):
    """Initiation decisions against the outcomes of one rollout from each evaluated start."""

    starts: NDArray[np.int64]
    """Evaluated starts, ``(M,)``."""
    scores: NDArray[np.float64]
    """The learner's scores (probability plus bonus) at every start, ``(N,)``."""

    @property
    def score_weighted_success(self) -> float:
        """Success probability of the evaluated policy when starts are drawn as in training (∝ score): the mean
        of the outcomes weighted by the learner's scores, not the fraction of starts that succeed
        (``true_size``)."""
        p = self.scores[self.starts]
        total = float(p.sum())
        weights = p / total if total > 0 else np.full(len(p), 1.0 / len(p))
        return float(np.dot(weights, self.successes))

    def row(self, episode: int) -> dict[str, float | int]:
        """The ``eval.csv`` row for an evaluation taken after ``episode`` training episodes."""
        return {
            "episode": episode,
            **self.measures(),
            "score_weighted_success": self.score_weighted_success,
            "n_starts": len(self.starts),
        }


def evaluate(
    env: gym.Env[Any, Any],
    policy: ActionFunction,
    learner: InitiationLearner,
    start_observations: NDArray[np.float32],
    starts: NDArray[np.int64],
) -> Evaluation:
    """Decide, roll ``policy`` out once and compare at each of ``starts`` (rows of ``start_observations``)."""
    starts = np.asarray(starts, dtype=np.int64)
    if starts.size == 0 or starts.min() < 0 or starts.max() >= len(start_observations):
        raise InputError(f"evaluated starts must be non-empty indices below {len(start_observations)}")
    every = np.arange(len(start_observations), dtype=np.int64)
    scores = np.asarray(learner.scores(start_observations, starts=every), dtype=np.float64)
    decisions = np.asarray(learner.decide(start_observations[starts], starts=starts), dtype=bool)
    successes = np.array([run_episode(env, int(s), policy).trajectory.success for s in starts], dtype=bool)
    return Evaluation(decisions=decisions, successes=successes, starts=starts, scores=scores)


__all__ = [
    "ActionFunction",
    "Episode",
    "Evaluation",
    "InitiationAgreement",
    "StepCallback",
    "evaluate",
    "run_episode",
]
