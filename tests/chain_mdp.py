"""A chain MDP with known success probabilities and a policy that improves with practice (for the tests).

States ``0 .. n-1`` lie on a line; the option's subgoal is the right end ``n-1``. Stepping left of state 0 falls
off the chain (a terminal failure). Observations are one-hot vectors. The policy moves right from ``s`` with
probability ``p_right[s]``: as integer actions (1 = right) for the discrete IVF, or as the deterministic action
``a = 2 p_right[s] − 1`` for the continuous IVF, the chain then moving right with probability ``(1 + a) / 2``.

:class:`PracticePolicy` is Appendix B's non-stationary option made concrete: every visit of a state during an
executed trajectory raises ``p_right`` there, so the region from which the option succeeds grows from the subgoal
outwards — but only through executions, which is what pessimistic initiation sets withhold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from grasp_affordance.initiation.base import InitiationLearner
from grasp_affordance.learning.trajectory import Trajectory


def success_probability(p_right: NDArray[np.float64], horizon: int | None = None) -> NDArray[np.float64]:
    """Probability of reaching the subgoal from each state ``0 .. n-2`` within ``horizon`` steps (or ever)."""
    m = len(p_right)
    if horizon is None:
        # V(s) = p V(s+1) + (1 - p) V(s-1), V(-1) = 0, V(m) = 1.
        a = np.eye(m)
        b = np.zeros(m)
        for s, p in enumerate(p_right):
            if s + 1 < m:
                a[s, s + 1] -= p
            else:
                b[s] += p
            if s > 0:
                a[s, s - 1] -= 1 - p
        return np.asarray(np.linalg.solve(a, b), dtype=np.float64)
    v = np.zeros(m + 2)  # index 0 is "fell off", m + 1 the subgoal
    v[m + 1] = 1.0
    for _ in range(horizon):
        nxt = v.copy()
        nxt[1 : m + 1] = p_right * v[2 : m + 2] + (1 - p_right) * v[0:m]
        v = nxt
    return v[1 : m + 1]


@dataclass
class ChainMDP:
    """The chain and its rollouts."""

    n_states: int
    """States ``0 .. n_states - 1``; the last one is the subgoal."""
    horizon: int
    """Option horizon [steps]."""

    def observe(self, states: NDArray[np.int64]) -> NDArray[np.float32]:
        """One-hot observations ``(N, n_states)``."""
        return np.eye(self.n_states, dtype=np.float32)[np.asarray(states)]

    def rollout(
        self, start: int, p_right: NDArray[np.float64], rng: np.random.Generator, continuous: bool = False
    ) -> Trajectory:
        """Run the policy ``p_right`` from ``start`` until success, a fall or the horizon."""
        states, actions, nexts, successes, terminals = [], [], [], [], []
        s = start
        for _ in range(self.horizon):
            right = rng.random() < p_right[s]
            actions.append([2.0 * p_right[s] - 1.0] if continuous else int(right))
            s_next = s + 1 if right else s - 1
            states.append(s)
            success = s_next == self.n_states - 1
            fell = s_next < 0
            nexts.append(max(s_next, 0))
            successes.append(success)
            terminals.append(success or fell)
            s = s_next
            if success or fell:
                break
        return Trajectory(
            observations=self.observe(np.array(states)),
            actions=np.array(actions, dtype=np.float32 if continuous else np.int64),
            rewards=np.array(successes, dtype=np.float32),
            next_observations=self.observe(np.array(nexts)),
            terminals=np.array(terminals),
            successes=np.array(successes),
            start_index=start,
        )


class TabularPolicy:
    """``p_right`` per state as a torch policy for the IVF (discrete: sampled actions; continuous: ``2p − 1``)."""

    def __init__(self, p_right: NDArray[np.float64], seed: int = 0, continuous: bool = False) -> None:
        self.p_right = np.asarray(p_right, dtype=np.float64)
        self.continuous = continuous
        self.generator = torch.Generator().manual_seed(seed)

    def __call__(self, obs: Tensor) -> Tensor:
        # The subgoal state never needs an action; give it "right".
        p = torch.from_numpy(np.append(self.p_right, 1.0).astype(np.float32))[obs.argmax(dim=1)]
        if self.continuous:
            return (2.0 * p - 1.0).unsqueeze(1)
        return (torch.rand(p.shape, generator=self.generator) < p).long()


class PracticePolicy(TabularPolicy):
    """A policy whose ``p_right[s]`` rises by ``step`` (up to ``p_max``) each time ``s`` is visited in execution."""

    def __init__(self, p_right: NDArray[np.float64], step: float, p_max: float, seed: int = 0) -> None:
        super().__init__(p_right, seed)
        self.step = step
        self.p_max = p_max

    def practice(self, trajectory: Trajectory) -> None:
        visits = np.bincount(trajectory.observations.argmax(axis=1), minlength=len(self.p_right))
        improved = np.minimum(self.p_right + self.step * visits, self.p_max)
        self.p_right = np.maximum(self.p_right, improved)


@dataclass(frozen=True)
class RoundRecord:
    """One round of the accuracy experiment."""

    learned_size: int
    """Starts the learner put in the initiation set at the start of the round."""
    true_size: int
    """Starts from which the policy, after the round, succeeds with probability > 0.5."""
    accuracy: float
    """Fraction of starts where the learner's decision matched the truth at the start of the round."""


def accuracy_experiment(
    learner: InitiationLearner, policy: PracticePolicy, mdp: ChainMDP, rounds: int, seed: int
) -> list[RoundRecord]:
    """Algorithm 1 on the chain: each round runs the policy from every start, but only executions the learner
    admits reach the learner and improve the policy; then the learner updates."""
    rng = np.random.default_rng(seed)
    starts = np.arange(mdp.n_states - 1)
    obs0 = mdp.observe(starts)
    records = []
    for _ in range(rounds):
        truth_before = success_probability(policy.p_right, mdp.horizon) > 0.5
        admitted = learner.decide(obs0, starts=starts)
        for s in starts:
            trajectory = mdp.rollout(int(s), policy.p_right, rng)
            if admitted[s]:
                learner.observe(trajectory)
                policy.practice(trajectory)
        learner.update()
        truth = success_probability(policy.p_right, mdp.horizon) > 0.5
        records.append(
            RoundRecord(int(admitted.sum()), int(truth.sum()), float(np.mean(admitted == truth_before)))
        )
    return records


@dataclass
class CorridorMDP:
    """Starts that branch once into a corridor to the subgoal or into a dead end, with an option horizon.

    From start ``k`` the first step enters, with probability ``p_goal[k]``, a corridor of ``lengths[k]`` states
    whose last step reaches the subgoal, or else a dead end that goes on until the horizon ends the execution
    (a time-out, not a terminal failure). Every state is visited at one time step only, so the probability of
    success within the horizon, ``p_goal[k]`` when ``1 + lengths[k] <= horizon`` and 0 otherwise, is a function
    of the state alone, which is what the IVF should learn. Observations are one-hot; the policy's action
    (one continuous value) has no effect.
    """

    p_goal: NDArray[np.float64]
    """Probability of entering the corridor from each start."""
    lengths: NDArray[np.int64]
    """Corridor length of each start [steps after the branch]."""
    horizon: int
    """Option horizon [steps]."""

    def __post_init__(self) -> None:
        k, h = len(self.p_goal), self.horizon
        self._corridor = k + np.concatenate([[0], np.cumsum(self.lengths)[:-1]])
        self._dead_end = k + int(np.sum(self.lengths)) + h * np.arange(k)
        self.n_states = k + int(np.sum(self.lengths)) + h * k

    def success_probability(self) -> NDArray[np.float64]:
        """The true probability of success within the horizon from each start."""
        return np.where(1 + self.lengths <= self.horizon, self.p_goal, 0.0)

    def rollout(self, start: int, rng: np.random.Generator) -> Trajectory:
        """One execution from start ``start``."""
        goal = rng.random() < self.p_goal[start]
        states = [start]
        successes = []
        for t in range(self.horizon):
            if goal:
                success = t == self.lengths[start]
                states.append(int(self._corridor[start]) + min(t, int(self.lengths[start]) - 1))
            else:
                success = False
                states.append(int(self._dead_end[start]) + t)
            successes.append(success)
            if success:
                break
        eye = np.eye(self.n_states, dtype=np.float32)
        n = len(successes)
        return Trajectory(
            observations=eye[states[:n]],
            actions=np.zeros((n, 1), dtype=np.float32),
            rewards=np.array(successes, dtype=np.float32),
            next_observations=eye[states[1 : n + 1]],
            terminals=np.array(successes),
            successes=np.array(successes),
            start_index=start,
        )
