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


def _rows(name: str, value: NDArray[Any], n: int, shape: tuple[int, ...]) -> None:
    if value.shape != (n, *shape):
        raise InputError(f"{name} has shape {value.shape}, expected {(n, *shape)}")


class TransitionStore(abc.ABC):
    """What every replay storage shares: batches of transitions in, shape checks, whole trajectories."""

    obs_shape: tuple[int, ...]
    action_shape: tuple[int, ...]

    @abc.abstractmethod
    def add_batch(
        self,
        observations: NDArray[Any],
        actions: NDArray[Any],
        rewards: NDArray[Any],
        next_observations: NDArray[Any],
        terminals: NDArray[Any],
    ) -> NDArray[np.int64]:
        """Append ``N`` transitions; returns the slots they were written to, ``(N,)`` (oldest first)."""

    def add_trajectory(self, trajectory: Trajectory) -> NDArray[np.int64]:
        """Append every transition of ``trajectory``; returns the slots."""
        return self.add_batch(
            trajectory.observations,
            trajectory.actions,
            trajectory.rewards,
            trajectory.next_observations,
            trajectory.terminals,
        )

    def _checked_rows(
        self,
        observations: NDArray[Any],
        actions: NDArray[Any],
        rewards: NDArray[Any],
        next_observations: NDArray[Any],
        terminals: NDArray[Any],
    ) -> int:
        """The batch's number of rows, once every part has been checked to have it and its shape."""
        n = len(rewards)
        _rows("observations", observations, n, self.obs_shape)
        _rows("next_observations", next_observations, n, self.obs_shape)
        _rows("actions", actions, n, self.action_shape)
        _rows("terminals", terminals, n, ())
        return n


class ReplayBuffer(TransitionStore):
    """Ring buffer of transitions ``(s, a, r, s', terminal)`` with a fixed capacity.

    Arrays are allocated once at full capacity (numpy zero pages cost no memory until written). When full, the
    oldest transitions are overwritten first.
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
        self.capacity = capacity
        """Maximum number of transitions held."""
        self.obs_shape = tuple(obs_shape)
        self.action_shape = tuple(action_shape)
        self._obs = np.zeros((capacity, *self.obs_shape), dtype=obs_dtype)
        self._next_obs = np.zeros((capacity, *self.obs_shape), dtype=obs_dtype)
        self._actions = np.zeros((capacity, *self.action_shape), dtype=action_dtype)
        self._rewards = np.zeros(capacity, dtype=np.float32)
        self._terminals = np.zeros(capacity, dtype=np.float32)
        # Tensor views of the same memory (the arrays are only ever written in place): gather reads rows through
        # them with one index_select per field instead of a numpy copy plus a conversion.
        self._views = [
            torch.from_numpy(a)
            for a in (self._obs, self._actions, self._rewards, self._next_obs, self._terminals)
        ]
        self._position = 0
        self._size = 0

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
        """Append ``N`` transitions (only the newest ``capacity`` of a larger batch); returns their slots."""
        n = self._checked_rows(observations, actions, rewards, next_observations, terminals)
        # Only the newest `capacity` rows survive a batch larger than the buffer.
        skip = max(0, n - self.capacity)
        slots = (self._position + np.arange(skip, n, dtype=np.int64)) % self.capacity
        self._obs[slots] = observations[skip:]
        self._next_obs[slots] = next_observations[skip:]
        self._actions[slots] = actions[skip:]
        self._rewards[slots] = rewards[skip:]
        self._terminals[slots] = terminals[skip:]
        self._position = (self._position + n) % self.capacity
        self._size = min(self.capacity, self._size + n)
        return slots

    def gather(self, indices: NDArray[np.int64], device: torch.device | str = "cpu") -> Batch:
        """The transitions at ``indices`` (each in ``[0, len(self))``) as a :class:`Batch`."""
        rows = torch.from_numpy(np.asarray(indices, dtype=np.int64))
        obs, actions, rewards, next_obs, terminals = (
            torch.index_select(v, 0, rows).to(device) for v in self._views
        )
        return Batch(
            observations=obs,
            actions=actions,
            rewards=rewards,
            next_observations=next_obs,
            terminals=terminals,
            indices=indices,
        )

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu") -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement."""
        if self._size == 0:
            raise InputError("cannot sample from an empty replay buffer")
        return self.gather(rng.integers(0, self._size, size=batch_size, dtype=np.int64), device)

    def state_dict(self) -> dict[str, Any]:
        """Copies of the filled rows plus the write position: enough to continue exactly."""
        n = self._size
        return {
            "capacity": self.capacity,
            "position": self._position,
            "size": n,
            "observations": self._obs[:n].copy(),
            "next_observations": self._next_obs[:n].copy(),
            "actions": self._actions[:n].copy(),
            "rewards": self._rewards[:n].copy(),
            "terminals": self._terminals[:n].copy(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the buffer must have the same capacity and shapes)."""
        if int(state["capacity"]) != self.capacity:
            raise InputError(f"replay state has capacity {state['capacity']}, this buffer {self.capacity}")
        n = int(state["size"])
        pairs = [
            ("observations", self._obs),
            ("next_observations", self._next_obs),
            ("actions", self._actions),
            ("rewards", self._rewards),
            ("terminals", self._terminals),
        ]
        for key, array in pairs:
            value = np.asarray(state[key])
            if value.shape != (n, *array.shape[1:]) or value.dtype != array.dtype:
                raise InputError(
                    f"replay state {key} is {value.dtype}{value.shape}, expected {array.dtype}{(n, *array.shape[1:])}"
                )
        for key, array in pairs:
            array[:n] = state[key]
        self._size = n
        self._position = int(state["position"])


__all__ = ["Batch", "ReplayBuffer", "TransitionStore"]
