"""The task env: building it for a run, rolling a policy out from a start state, and Appendix D's evaluation.

Evaluation resets the task to each evaluated start, records the learner's initiation decision there, runs the
greedy policy once and compares: accuracy is the agreement of decision and outcome, the true initiation-set
size the fraction of starts the policy succeeds from. Evaluation never changes the agent, the learner or any
random stream of the runner, so a run evaluated more often trains exactly the same.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import InitiationLearner
from grasp_affordance.learning import Trajectory
from grasp_affordance.runs.config import TrainConfig
from grasp_affordance.vocabulary import CANDIDATES_TASK

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet

ActionFunction = Callable[[NDArray[np.float32]], NDArray[np.float32]]
"""What acts in a rollout: observation ``(D,)`` → action ``(A,)`` in ``[-1, 1]`` (``initiation.Policy`` is the
batched torch policy an IVF evaluates)."""

StepCallback = Callable[[NDArray[np.float32], NDArray[np.float32], float, NDArray[np.float32], bool], None]
"""Called after every step with ``(obs, action, reward, next_obs, terminated)``, e.g. to train on the fly."""


def load_candidates(config: TrainConfig) -> CandidateSet:
    """The start states of ``config``: its candidate file, or the task's shipped one."""
    # Imported here, not at the top: robosuite and the grasp pipeline are slow to load, and the hrl runners
    # import this package without ever building a manipulation env.
    from grasp_affordance.envs import default_candidates_path
    from grasp_affordance.grasps.candidates import CandidateSet

    path = Path(config.candidates) if config.candidates else default_candidates_path(config.task)
    return CandidateSet.load(path)


def make_env(config: TrainConfig, candidates: CandidateSet | None = None) -> gym.Env[Any, Any]:
    """The task env of ``config`` with its reward and horizon, on ``candidates`` (default: the config's)."""
    import grasp_affordance.envs as envs

    candidates = candidates if candidates is not None else load_candidates(config)
    horizon = config.max_episode_steps if config.max_episode_steps is not None else envs.EnvConfig().horizon
    try:
        env_config = envs.EnvConfig(reward=config.reward, horizon=horizon)
    except InputError as exc:
        raise InputError(f"max_episode_steps {horizon} does not fit the task: {exc}") from None
    if config.task == CANDIDATES_TASK:
        return gym.make(
            envs.FROM_CANDIDATES_ENV_ID,
            candidates=candidates,
            config=env_config,
            success_threshold=config.success_threshold,
            lift_height_m=config.lift_height_m,
        )
    return gym.make(envs.ENV_IDS[config.task], candidates=candidates, config=env_config)


def resolve_task(config: TrainConfig, candidates: CandidateSet) -> TrainConfig:
    """``config`` once ``candidates`` are checked to fit its task (a built-in task's set is of its object, pose
    and table; task ``candidates``'s settings fit the set's object), with task ``candidates``'s default success
    threshold filled in from the object, so that the run's ``config.json`` states the threshold it trains with.

    A run calls it before its directory is made, so a mismatch leaves nothing behind.
    """
    from grasp_affordance.envs import TASK_SPECS, candidates_task, check_builtin_candidates

    where = f"candidate set {config.candidates!r}" if config.candidates else f"the shipped {config.task} set"
    if config.task != CANDIDATES_TASK:
        check_builtin_candidates(TASK_SPECS[config.task], candidates, where)
        return config
    spec = candidates_task(candidates.metadata, config.success_threshold, config.lift_height_m)
    if spec.measure != "joint" or config.success_threshold is not None:
        return config
    return dataclasses.replace(config, success_threshold=spec.success_threshold)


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
    observations, actions, rewards, next_obs, terminals, successes, qpos = [], [], [], [], [], [], []
    done = False
    while not done:
        action = policy(obs)
        nxt, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step(obs, action, float(reward), nxt, bool(terminated))
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        next_obs.append(nxt)
        terminals.append(terminated)
        successes.append(bool(info["success"]))
        qpos.append(float(info["object_qpos"]))
        obs = nxt
        done = bool(terminated or truncated)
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
class Evaluation:
    """Initiation decisions against greedy outcomes over the evaluated starts."""

    starts: NDArray[np.int64]
    """Evaluated starts, ``(M,)``."""
    decisions: NDArray[np.bool_]
    """The learner's membership decision at each, ``(M,)``."""
    successes: NDArray[np.bool_]
    """Whether the greedy rollout from each succeeded, ``(M,)``."""
    scores: NDArray[np.float64]
    """The learner's scores (probability plus bonus) at every start, ``(N,)``."""

    @property
    def accuracy(self) -> float:
        """Fraction of evaluated starts where decision and outcome agree."""
        return float(np.mean(self.decisions == self.successes))

    @property
    def true_size(self) -> float:
        """Fraction of evaluated starts from which the greedy policy succeeds (the true initiation set)."""
        return float(np.mean(self.successes))

    @property
    def predicted_size(self) -> float:
        """Fraction of evaluated starts the learner puts in the initiation set."""
        return float(np.mean(self.decisions))

    @property
    def success_rate(self) -> float:
        """Success probability of the greedy policy when starts are drawn as in training (∝ score)."""
        p = self.scores[self.starts]
        total = float(p.sum())
        weights = p / total if total > 0 else np.full(len(p), 1.0 / len(p))
        return float(np.dot(weights, self.successes))

    def row(self, episode: int) -> dict[str, float | int]:
        """The ``eval.csv`` row for an evaluation taken after ``episode`` training episodes."""
        return {
            "episode": episode,
            "accuracy": self.accuracy,
            "true_size": self.true_size,
            "predicted_size": self.predicted_size,
            "success_rate": self.success_rate,
            "n_starts": len(self.starts),
        }


def evaluate(
    env: gym.Env[Any, Any],
    policy: ActionFunction,
    learner: InitiationLearner,
    start_observations: NDArray[np.float32],
    starts: NDArray[np.int64],
) -> Evaluation:
    """Decide, roll out greedily and compare at each of ``starts`` (rows of ``start_observations``)."""
    starts = np.asarray(starts, dtype=np.int64)
    if starts.size == 0 or starts.min() < 0 or starts.max() >= len(start_observations):
        raise InputError(f"evaluated starts must be non-empty indices below {len(start_observations)}")
    every = np.arange(len(start_observations), dtype=np.int64)
    scores = np.asarray(learner.scores(start_observations, starts=every), dtype=np.float64)
    decisions = np.asarray(learner.decide(start_observations[starts], starts=starts), dtype=bool)
    successes = np.array([run_episode(env, int(s), policy).trajectory.success for s in starts], dtype=bool)
    return Evaluation(starts, decisions, successes, scores)


__all__ = [
    "ActionFunction",
    "Episode",
    "Evaluation",
    "StepCallback",
    "evaluate",
    "load_candidates",
    "make_env",
    "resolve_task",
    "run_episode",
]
