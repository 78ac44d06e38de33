"""The trajectory record: what a runner produces and what agents, replay buffers and learners consume."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class Trajectory:
    """One execution of an option (a skill) from one start state.

    ``T`` is the number of transitions. Observations may be vectors ``(T, D)`` or images ``(T, C, H, W)``;
    actions are ``(T, A)`` floats for continuous skills or ``(T,)`` ints for discrete ones.
    """

    observations: NDArray[np.generic]
    """States ``s_0 .. s_{T-1}``, shape ``(T, *obs_shape)``."""
    actions: NDArray[np.generic]
    """Actions ``a_0 .. a_{T-1}``, shape ``(T, A)`` or ``(T,)``."""
    rewards: NDArray[np.float32]
    """Task reward ``r_t`` the skill is trained on, shape ``(T,)``."""
    next_observations: NDArray[np.generic]
    """States ``s_1 .. s_T``, shape ``(T, *obs_shape)``."""
    terminals: NDArray[np.bool_]
    """True where ``s_{t+1}`` is terminal for bootstrapping (success, or a failure that ends the task)."""
    successes: NDArray[np.bool_]
    """The initiation cumulant ``c(s_{t+1})``: true where the option's subgoal holds at ``s_{t+1}``."""
    start_index: int = -1
    """Index of the start state in the runner's start set (``-1`` when not from a start set)."""

    def __post_init__(self) -> None:
        T = len(self.rewards)
        for name in ("observations", "actions", "next_observations", "terminals", "successes"):
            rows = len(getattr(self, name))
            if rows != T:
                raise InputError(f"Trajectory.{name} has {rows} rows, expected {T} (one per reward)")
        if self.observations.shape[1:] != self.next_observations.shape[1:]:
            raise InputError(
                f"observations {self.observations.shape} and next_observations "
                f"{self.next_observations.shape} must have the same per-step shape"
            )

    def __len__(self) -> int:
        return len(self.rewards)

    @property
    def success(self) -> bool:
        """True when the option reached its subgoal at some step."""
        return bool(np.any(self.successes))

    def relabelled_with_cumulant(self, timeout_terminal: bool = False) -> Trajectory:
        """The trajectory as the Initiation Value Function sees it.

        The reward becomes the 0/1 success cumulant, the first success step is terminal and everything after
        it is cut off: with timescale 1 the value of a state is then the probability of success from it. A
        failure that ends the task (a joint limit, say) stays terminal, so its value is 0 instead of being
        bootstrapped from where it left the agent. The last transition of a trajectory that neither succeeded
        nor ended in a terminal failure is a time-out: with ``timeout_terminal`` it is terminal too (cumulant 0),
        so that values are probabilities of success within the option's horizon; otherwise it bootstraps.
        """
        hits = np.flatnonzero(self.successes)
        end = int(hits[0]) + 1 if len(hits) else len(self)
        successes = self.successes[:end].copy()
        terminals = successes | self.terminals[:end]
        if timeout_terminal and end:
            terminals[-1] = True
        return replace(
            self,
            observations=self.observations[:end],
            actions=self.actions[:end],
            rewards=successes.astype(np.float32),
            next_observations=self.next_observations[:end],
            terminals=terminals,
            successes=successes,
        )


__all__ = ["Trajectory"]
