"""Replay of stacked image observations that stores each distinct frame once.

A goal-stacked pixel observation ``(C, H, W)`` (four Atari frames and a goal frame) shares ``C − 1`` frames with
the next one, the goal frame with every other step of the execution, and all of them with its hindsight copy.
Stored row by row, ``s`` and ``s'`` take ``2C`` frames per transition; stored here, a transition costs about one
new frame. Frames are keyed by a 64-bit hash of their pixels (checked against the stored pixels, so a
collision cannot alias two frames), reference-counted by the rows that use them, and kept in a pool of fixed
size: when the pool is full, the oldest rows are evicted until their frames free enough room. So the memory is
``frame_capacity × H × W`` bytes whatever the rows hold, and ``capacity`` only bounds the number of rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.replay import Batch, TransitionStore

_HASH_SEED = 20231215


class FrameReplayBuffer(TransitionStore):
    """Ring buffer of ``(s, a, r, s', terminal)`` whose image channels live once each in a frame pool.

    Same interface as :class:`~grasp_affordance.learning.replay.ReplayBuffer`. Rows evicted early because the
    pool was full are listed in :attr:`evicted` after each :meth:`add_batch` (a prioritized buffer zeroes their
    priorities); only live rows are ever sampled or gathered.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_shape: tuple[int, ...],
        frame_capacity: int,
        obs_dtype: DTypeLike = np.uint8,
        action_dtype: DTypeLike = np.int64,
    ) -> None:
        if capacity < 1 or frame_capacity < 1:
            raise InputError(f"capacity and frame_capacity must be >= 1, got {capacity} and {frame_capacity}")
        if len(obs_shape) != 3:
            raise InputError(f"frame replay stores (C, H, W) images, got observations of shape {obs_shape}")
        super().__init__(capacity, obs_shape, action_shape, action_dtype)
        self.frame_capacity = frame_capacity
        """Frames the pool holds."""
        self.channels = obs_shape[0]
        self._frames = np.zeros((frame_capacity, *obs_shape[1:]), dtype=obs_dtype)
        self._frame_keys = np.zeros(frame_capacity, dtype=np.uint64)
        self._refs = np.zeros(frame_capacity, dtype=np.int64)
        self._free = list(range(frame_capacity - 1, -1, -1))  # popped from the end: frame 0 first
        self._lookup: dict[int, int] = {}
        # Row r uses frames _ids[r, :C] as s and _ids[r, C:] as s'.
        self._ids = np.zeros((capacity, 2 * self.channels), dtype=np.int64)
        frame_bytes = self._frames[0].nbytes
        words = frame_bytes // 8 if frame_bytes % 8 == 0 else self._frames[0].size
        self._multipliers = np.random.default_rng(_HASH_SEED).integers(
            1, 2**63, size=words, dtype=np.uint64
        ) | np.uint64(1)
        self.evicted: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        """Slots the last :meth:`add_batch` evicted early to free frames (not counting the slots it reused)."""

    @property
    def frames_held(self) -> int:
        """Frames in use now."""
        return self.frame_capacity - len(self._free)

    def _keys(self, frames: NDArray[Any]) -> NDArray[np.uint64]:
        flat = frames.reshape(len(frames), -1)
        words = flat.view(np.uint64) if flat.shape[1] * flat.itemsize % 8 == 0 else flat.astype(np.uint64)
        return (words * self._multipliers).sum(axis=1, dtype=np.uint64)

    def _release(self, slots: NDArray[np.int64]) -> None:
        ids = self._ids[slots].reshape(-1)
        np.subtract.at(self._refs, ids, 1)
        for fid in np.unique(ids[self._refs[ids] == 0]).tolist():
            del self._lookup[int(self._frame_keys[fid])]
            self._free.append(fid)

    def _oldest(self, n: int) -> NDArray[np.int64]:
        return (self._position - self._size + np.arange(n, dtype=np.int64)) % self.capacity

    def _store_observations(
        self, observations: NDArray[Any], next_observations: NDArray[Any], skipped: int
    ) -> NDArray[np.int64]:
        # The live rows stay the `_size` slots before `_position`; the oldest are evicted when the pool is full.
        n = len(observations)
        c = self.channels
        frames = np.concatenate([observations, next_observations], axis=1)
        frames = frames.reshape(n * 2 * c, *self.obs_shape[1:])
        keys = self._keys(frames)
        unique_keys, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        if not np.array_equal(frames, frames[first[inverse]]):
            raise InputError(
                "two different frames of one batch hash alike; store this batch in smaller parts"
            )
        known = np.array([self._lookup.get(int(k), -1) for k in unique_keys.tolist()], dtype=np.int64)
        hit = known >= 0
        if hit.any() and not np.array_equal(self._frames[known[hit]], frames[first[hit]]):
            raise InputError("a new frame hashes like a stored one; this replay cannot store it")
        n_new = int((~hit).sum())
        if len(unique_keys) > self.frame_capacity:
            raise InputError(
                f"a batch of {n} rows holds {len(unique_keys)} distinct frames, more than the pool's "
                f"{self.frame_capacity}"
            )
        # Pin the frames this batch reuses before anything is released, then free the ring slots it overwrites,
        # then evict the oldest rows until the new frames fit.
        uses = np.bincount(inverse, minlength=len(unique_keys))
        np.add.at(self._refs, known[hit], uses[hit])
        reused = max(0, self._size + n - self.capacity)
        self._release(self._oldest(reused))
        self._size -= reused
        evicted = 0
        while len(self._free) < n_new:
            self._release(self._oldest(1))
            self._size -= 1
            evicted += 1
        self.evicted = (self._position - self._size - evicted + np.arange(evicted)) % self.capacity
        new_ids = np.array([self._free.pop() for _ in range(n_new)], dtype=np.int64)
        self._frames[new_ids] = frames[first[~hit]]
        self._frame_keys[new_ids] = unique_keys[~hit]
        self._lookup.update(zip(unique_keys[~hit].tolist(), new_ids.tolist(), strict=True))
        known[~hit] = new_ids
        self._refs[new_ids] = uses[~hit]
        slots = (self._position + np.arange(n, dtype=np.int64)) % self.capacity
        self._ids[slots] = known[inverse].reshape(n, 2 * c)
        self._position = (self._position + n) % self.capacity
        self._size += n
        return slots

    def gather(self, indices: NDArray[np.int64], device: torch.device | str = "cpu") -> Batch:
        """The live transitions at ``indices`` as a :class:`Batch`."""
        idx = np.asarray(indices, dtype=np.int64)
        stacks = self._frames[self._ids[idx]]  # (B, 2C, H, W)
        c = self.channels
        return Batch(
            observations=torch.from_numpy(np.ascontiguousarray(stacks[:, :c])).to(device),
            actions=torch.from_numpy(self._actions[idx]).to(device),
            rewards=torch.from_numpy(self._rewards[idx]).to(device),
            next_observations=torch.from_numpy(np.ascontiguousarray(stacks[:, c:])).to(device),
            terminals=torch.from_numpy(self._terminals[idx]).to(device),
            indices=idx,
        )

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu") -> Batch:
        """``batch_size`` live transitions drawn uniformly with replacement."""
        if self._size == 0:
            raise InputError("cannot sample from an empty replay buffer")
        picks = rng.integers(0, self._size, size=batch_size, dtype=np.int64)
        return self.gather((self._position - self._size + picks) % self.capacity, device)

    def state_dict(self) -> dict[str, Any]:
        """The rows, the pool's frames in use up to its highest one, and the free list: enough to continue exactly."""
        used = np.flatnonzero(self._refs > 0)
        top = int(used.max()) + 1 if len(used) else 0
        return {
            "capacity": self.capacity,
            "frame_capacity": self.frame_capacity,
            "position": self._position,
            "size": self._size,
            "frames": self._frames[:top].copy(),
            "frame_keys": self._frame_keys[:top].copy(),
            "refs": self._refs[:top].copy(),
            "free": np.array(self._free, dtype=np.int64),
            "ids": self._ids.copy(),
            "actions": self._actions.copy(),
            "rewards": self._rewards.copy(),
            "terminals": self._terminals.copy(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (same capacities and shapes)."""
        if "frames" not in state:
            raise InputError(
                "this replay state stores whole observations (written before frame replay, or with it off); "
                "resume it with frame replay off (AccuracyConfig.frame_replay = False)"
            )
        if int(state["capacity"]) != self.capacity or int(state["frame_capacity"]) != self.frame_capacity:
            raise InputError(
                f"replay state has capacity {state['capacity']} and {state['frame_capacity']} frames, this "
                f"buffer {self.capacity} and {self.frame_capacity}"
            )
        frames = np.asarray(state["frames"])
        top = len(frames)
        if frames.shape[1:] != self._frames.shape[1:] or frames.dtype != self._frames.dtype:
            raise InputError(
                f"replay state frames are {frames.dtype}{frames.shape[1:]}, expected "
                f"{self._frames.dtype}{self._frames.shape[1:]}"
            )
        self._frames[:top] = frames
        self._frame_keys[:] = 0
        self._frame_keys[:top] = state["frame_keys"]
        self._refs[:] = 0
        self._refs[:top] = state["refs"]
        self._free = [int(f) for f in np.asarray(state["free"])]
        self._lookup = {int(self._frame_keys[f]): int(f) for f in np.flatnonzero(self._refs > 0)}
        self._ids[:] = state["ids"]
        self._actions[:] = state["actions"]
        self._rewards[:] = state["rewards"]
        self._terminals[:] = state["terminals"]
        self._position = int(state["position"])
        self._size = int(state["size"])


__all__ = ["FrameReplayBuffer"]
