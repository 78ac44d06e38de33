"""Uniform experience replay in preallocated numpy arrays, sampled into torch tensors."""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray
from torch import Tensor

from grasp_affordance.errors import InputError
from grasp_affordance.learning.trajectory import Trajectory


@dataclass(frozen=True)
class Batch:
    """A minibatch of transitions as tensors (``B`` rows)."""

    observations: Tensor
    """``s``, shape ``(B, *obs_shape)`` in the buffer's dtype (float32 vectors, uint8 images, ...)."""
    actions: Tensor
    """``a``, ``(B, A)`` float32 for continuous actions or ``(B,)`` int64 for discrete ones."""
    rewards: Tensor
    """``r``, ``(B,)`` float32."""
    next_observations: Tensor
    """``s'``, shape ``(B, *obs_shape)``."""
    terminals: Tensor
    """1.0 where ``s'`` is terminal (no bootstrapping), else 0.0; ``(B,)`` float32."""
    indices: NDArray[np.int64]
    """Buffer slots the rows came from, ``(B,)`` (prioritized replay updates their priorities)."""
    weights: Tensor | None = None
    """Importance-sampling weights ``(B,)`` float32 (prioritized replay only)."""


class TransitionStore(abc.ABC):
    """What every replay storage shares: a ring of ``capacity`` rows whose actions, rewards and terminals are
    arrays allocated once at full capacity (numpy zero pages cost no memory until written), shape-checked
    batches of transitions in, whole trajectories. How the observations are kept is the subclass's."""

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_shape: tuple[int, ...],
        action_dtype: DTypeLike,
    ) -> None:
        self.capacity = capacity
        """Most rows held."""
        self.obs_shape = tuple(obs_shape)
        self.action_shape = tuple(action_shape)
        self._actions = np.zeros((capacity, *self.action_shape), dtype=action_dtype)
        self._rewards = np.zeros(capacity, dtype=np.float32)
        self._terminals = np.zeros(capacity, dtype=np.float32)
        self._position = 0
        """Slot of the next row written."""
        self._size = 0
        """Rows held."""

    def __len__(self) -> int:
        return self._size

    def add_batch(
        self,
        observations: NDArray[Any],
        actions: NDArray[Any],
        rewards: NDArray[Any],
        next_observations: NDArray[Any],
        terminals: NDArray[Any],
    ) -> NDArray[np.int64]:
        """Append ``N`` transitions (only the newest ``capacity`` of a larger batch); returns the slots they were
        written to (oldest first)."""
        n = len(rewards)
        for name, value, shape in (
            ("observations", observations, self.obs_shape),
            ("next_observations", next_observations, self.obs_shape),
            ("actions", actions, self.action_shape),
            ("terminals", terminals, ()),
        ):
            if value.shape != (n, *shape):
                raise InputError(f"{name} has shape {value.shape}, expected {(n, *shape)}")
        skip = max(0, n - self.capacity)
        slots = self._store_observations(observations[skip:], next_observations[skip:], skip)
        self._actions[slots] = actions[skip:]
        self._rewards[slots] = rewards[skip:]
        self._terminals[slots] = terminals[skip:]
        return slots

    @abc.abstractmethod
    def _store_observations(
        self, observations: NDArray[Any], next_observations: NDArray[Any], skipped: int
    ) -> NDArray[np.int64]:
        """Store the ``s`` and ``s'`` of the rows a batch keeps (its ``skipped`` oldest rows did not fit) and
        advance the ring past them; returns their slots."""

    def add_trajectory(self, trajectory: Trajectory) -> NDArray[np.int64]:
        """Append every transition of ``trajectory``; returns the slots."""
        return self.add_batch(
            trajectory.observations,
            trajectory.actions,
            trajectory.rewards,
            trajectory.next_observations,
            trajectory.terminals,
        )


class ReplayBuffer(TransitionStore):
    """Ring buffer of transitions ``(s, a, r, s', terminal)`` with a fixed capacity, observations stored whole.

    When full, the oldest transitions are overwritten first.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_shape: tuple[int, ...],
        obs_dtype: DTypeLike = np.float32,
        action_dtype: DTypeLike = np.float32,
    ) -> None:
        if capacity < 1:
            raise InputError(f"replay capacity must be >= 1, got {capacity}")
        super().__init__(capacity, obs_shape, action_shape, action_dtype)
        self._obs = np.zeros((capacity, *self.obs_shape), dtype=obs_dtype)
        self._next_obs = np.zeros((capacity, *self.obs_shape), dtype=obs_dtype)
        self._arrays = {
            "observations": self._obs,
            "next_observations": self._next_obs,
            "actions": self._actions,
            "rewards": self._rewards,
            "terminals": self._terminals,
        }
        """Every per-row array under its :class:`Batch` field name (and ``state_dict`` key)."""
        # Tensor views of the same memory (the arrays are only ever written in place): gather reads rows through
        # them with one index_select per field instead of a numpy copy plus a conversion.
        self._views = {key: torch.from_numpy(array) for key, array in self._arrays.items()}

    def _store_observations(
        self, observations: NDArray[Any], next_observations: NDArray[Any], skipped: int
    ) -> NDArray[np.int64]:
        # The skipped rows count as written: the position advances past the whole batch.
        n = len(observations)
        slots = (self._position + skipped + np.arange(n, dtype=np.int64)) % self.capacity
        self._obs[slots] = observations
        self._next_obs[slots] = next_observations
        self._position = (self._position + skipped + n) % self.capacity
        self._size = min(self.capacity, self._size + n)
        return slots

    def gather(self, indices: NDArray[np.int64], device: torch.device | str = "cpu") -> Batch:
        """The transitions at ``indices`` (each in ``[0, len(self))``) as a :class:`Batch`."""
        rows = torch.from_numpy(np.asarray(indices, dtype=np.int64))
        fields = {key: torch.index_select(view, 0, rows).to(device) for key, view in self._views.items()}
        return Batch(**fields, indices=indices)

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu") -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement."""
        if self._size == 0:
            raise InputError("cannot sample from an empty replay buffer")
        return self.gather(rng.integers(0, self._size, size=batch_size, dtype=np.int64), device)

    def state_dict(self) -> dict[str, Any]:
        """Copies of the filled rows plus the write position: enough to continue exactly."""
        n = self._size
        rows = {key: array[:n].copy() for key, array in self._arrays.items()}
        return {"capacity": self.capacity, "position": self._position, "size": n, **rows}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the buffer must have the same capacity and shapes)."""
        if int(state["capacity"]) != self.capacity:
            raise InputError(f"replay state has capacity {state['capacity']}, this buffer {self.capacity}")
        n = int(state["size"])
        for key, array in self._arrays.items():
            value = np.asarray(state[key])
            if value.shape != (n, *array.shape[1:]) or value.dtype != array.dtype:
                raise InputError(
                    f"replay state {key} is {value.dtype}{value.shape}, expected {array.dtype}{(n, *array.shape[1:])}"
                )
        for key, array in self._arrays.items():
            array[:n] = state[key]
        self._size = n
        self._position = int(state["position"])


__all__ = ["Batch", "ReplayBuffer", "TransitionStore"]
