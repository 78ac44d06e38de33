"""What Algorithm 1 needs from a domain: start states, options with subgoals, and batched option rollouts.

A domain owns its simulator. The runner never steps it directly: it asks for ``rollout(starts, options, act)``
and gets one :class:`OptionRollout` per (start, option) pair, the policy being called on whole batches.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError

ActFn = Callable[[NDArray[Any], NDArray[Any]], NDArray[np.int64]]
"""``act(states (B, *state_shape), goals (B, *goal_shape)) -> actions (B,)``: the option policy on a batch."""


@dataclass(frozen=True)
class OptionRollout:
    """One execution of one option from one start state (``T`` steps, ``T <= horizon``)."""

    start_index: int
    """Index of the start state in the domain's start set."""
    option: int
    """Index of the executed option."""
    states: NDArray[Any]
    """Observations ``s_0 .. s_T``, ``(T + 1, *state_shape)``."""
    actions: NDArray[np.int64]
    """Actions ``a_0 .. a_{T-1}``, ``(T,)``."""
    reached: NDArray[np.bool_]
    """True where the option's subgoal holds at ``s_{t+1}``, ``(T,)``; only the last entry can be true."""
    ended: NDArray[np.bool_]
    """True where the simulator ended the episode at ``s_{t+1}`` without success (a terminal failure), ``(T,)``."""
    achieved: NDArray[Any]
    """Each state written as a goal (hindsight relabelling), ``(T + 1, *goal_shape)``."""
    positions: NDArray[np.float64]
    """Where the agent is in each state, ``(T + 1, 2)`` in the domain's own coordinates."""

    @property
    def success(self) -> bool:
        """True when the subgoal was reached."""
        return bool(self.reached.any())

    def __len__(self) -> int:
        return len(self.actions)


class OptionDomain(Protocol):
    """A set of start states and options whose rollouts are run in batches."""

    name: str
    """Short name (``fourrooms``, ``montezuma``)."""
    n_actions: int
    """Number of discrete actions."""
    n_options: int
    """Number of options."""
    option_names: tuple[str, ...]
    """One name per option."""
    horizon: int
    """Option horizon ``H`` [steps]."""
    state_shape: tuple[int, ...]
    """Shape of one observation: a vector ``(D,)`` or images ``(C, 84, 84)``."""
    goal_shape: tuple[int, ...]
    """Shape of one goal; images have the observation's height and width."""
    state_dtype: type[np.generic]
    """``np.float32`` for vectors, ``np.uint8`` for images."""

    @property
    def n_starts(self) -> int:
        """Number of start states."""

    def start_states(self) -> NDArray[Any]:
        """The observation at every start state, ``(n_starts, *state_shape)``."""

    def start_positions(self) -> NDArray[np.float64]:
        """The agent's position at every start state, ``(n_starts, 2)``."""

    def option_goals(self) -> NDArray[Any]:
        """Each option's goal as the policy sees it, ``(n_options, *goal_shape)``."""

    def start_satisfies(self) -> NDArray[np.bool_]:
        """True where a start state already satisfies an option's subgoal (never scored), ``(n_starts, n_options)``."""

    def her_successes(self, rollout: OptionRollout) -> NDArray[np.bool_]:
        """Hindsight cumulant: where ``s_{t+1}`` satisfies the goal ``rollout.achieved[-1]``, ``(T,)``."""

    def rollout(
        self, starts: NDArray[np.int64], options: NDArray[np.int64], act: ActFn, rng: np.random.Generator
    ) -> list[OptionRollout]:
        """Execute ``options[i]`` from ``starts[i]`` for every ``i`` with the policy ``act``."""


def check_pairs(
    starts: NDArray[np.int64], options: NDArray[np.int64], n_starts: int, n_options: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``starts`` and ``options`` as equal-length int arrays of valid indices, or an ``InputError``."""
    starts = np.asarray(starts, dtype=np.int64)
    options = np.asarray(options, dtype=np.int64)
    if starts.shape != options.shape or starts.ndim != 1:
        raise InputError(f"starts {starts.shape} and options {options.shape} must be equal 1-d shapes")
    if len(starts) and (starts.min() < 0 or starts.max() >= n_starts):
        raise InputError(f"start indices must be in [0, {n_starts})")
    if len(options) and (options.min() < 0 or options.max() >= n_options):
        raise InputError(f"option indices must be in [0, {n_options})")
    return starts, options


__all__ = ["ActFn", "OptionDomain", "OptionRollout", "check_pairs"]
