"""Proportional prioritized experience replay (Schaul et al., 2016) on a vectorised sum-tree."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numba
import numpy as np
import torch
from numpy.typing import DTypeLike, NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.frame_replay import FrameReplayBuffer
from grasp_affordance.learning.replay import Batch, ReplayBuffer
from grasp_affordance.learning.trajectory import Trajectory


@numba.njit(cache=True)  # type: ignore[misc]
def _set_leaves(
    nodes: NDArray[np.float64],
    capacity: int,
    n_leaves: int,
    depth: int,
    leaves: NDArray[np.int64],
    values: NDArray[np.float64],
) -> int:  # pragma: no cover (compiled; tested through SumTree)
    """Set ``nodes``' leaves ``leaves`` to ``values`` in order, each re-summing its path to the root. Returns 0,
    or (nothing written then) 1 for a negative or non-finite value, 2 for a leaf outside ``[0, capacity)``."""
    for i in range(len(values)):
        if not 0.0 <= values[i] < np.inf:
            return 1
        if not 0 <= leaves[i] < capacity:
            return 2
    for i in range(len(values)):
        node = leaves[i] + n_leaves
        nodes[node] = values[i]
        # Each path re-sums from the children as they are now, so an inner node's last re-sum (that of the last
        # path through it) reads its children's final values: the same sums, in the same rounding, as re-summing
        # every touched level once after all leaves are set.
        for _ in range(depth):
            node >>= 1
            nodes[node] = nodes[2 * node] + nodes[2 * node + 1]
    return 0


@numba.njit(cache=True)  # type: ignore[misc]
def _descend(
    nodes: NDArray[np.float64],
    n_leaves: int,
    depth: int,
    mass: NDArray[np.float64],
    leaves: NDArray[np.int64],
) -> None:  # pragma: no cover (compiled; tested through SumTree)
    """``leaves[i]``: the first leaf whose cumulative sum exceeds ``mass[i]`` (see :meth:`SumTree.find`)."""
    for i in range(len(mass)):
        node, remaining = 1, mass[i]
        for _ in range(depth):
            left = nodes[2 * node]
            if remaining >= left and nodes[2 * node + 1] > 0:
                remaining -= left
                node = 2 * node + 1
            else:
                node = 2 * node
        leaves[i] = node - n_leaves


@numba.njit(cache=True)  # type: ignore[misc]
def _stratified_masses(
    uniforms: NDArray[np.float64], total: float, below_total: float
) -> NDArray[np.float64]:  # pragma: no cover (compiled; tested through PrioritizedReplayBuffer)
    """``(k + u_k) · total / n`` for each of the ``n`` uniforms, capped at ``below_total``."""
    n = len(uniforms)
    stratum = total / n
    mass = np.empty(n)
    for k in range(n):
        mass[k] = min((k + uniforms[k]) * stratum, below_total)
    return mass


class SumTree:
    """Binary tree whose leaves hold non-negative priorities and whose inner nodes hold the sums below them.

    Stored as one float64 array: node 1 is the root, node ``i`` has children ``2i`` and ``2i + 1``, leaf ``k`` is
    node ``k + n_leaves`` (``n_leaves`` is ``capacity`` rounded up to a power of two). Updates and searches are
    compiled loops (numba): a batch of 32 walks its paths in a few µs, where whole-batch numpy passes level by
    level took two array operations per level, tens of µs per call on a 17-level tree.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise InputError(f"sum-tree capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.n_leaves = 1 << max(0, (capacity - 1).bit_length())
        self.depth = self.n_leaves.bit_length() - 1
        self.nodes = np.zeros(2 * self.n_leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        """Sum of all priorities."""
        return float(self.nodes[1])

    def get(self, indices: NDArray[np.int64]) -> NDArray[np.float64]:
        """Priorities of leaves ``indices``."""
        return self.nodes[indices + self.n_leaves]

    def update(self, indices: NDArray[np.int64], priorities: NDArray[np.float64]) -> None:
        """Set leaves ``indices`` (each in ``[0, capacity)``) to ``priorities`` (for repeated indices the last one
        wins), then re-sum."""
        leaves = np.ascontiguousarray(indices, dtype=np.int64)
        values = np.ascontiguousarray(priorities, dtype=np.float64)
        if leaves.ndim != 1 or leaves.shape != values.shape:
            raise InputError(f"indices {leaves.shape} and priorities {values.shape} must be matching vectors")
        problem = _set_leaves(self.nodes, self.capacity, self.n_leaves, self.depth, leaves, values)
        if problem == 1:
            raise InputError("priorities must be finite and >= 0")
        if problem == 2:
            raise InputError(
                f"sum-tree leaves must be in [0, {self.capacity}), got {leaves.min()}..{leaves.max()}"
            )

    def find(self, mass: NDArray[np.float64]) -> NDArray[np.int64]:
        """Leaf index ``k`` for each ``mass`` in ``[0, total)``: the first leaf whose cumulative sum exceeds it.

        Never returns a zero-priority leaf while the total is positive: rounding in the inner sums could
        otherwise carry a mass near a boundary into an empty subtree.
        """
        masses = np.ascontiguousarray(mass, dtype=np.float64).reshape(-1)
        leaves = np.empty(len(masses), dtype=np.int64)
        _descend(self.nodes, self.n_leaves, self.depth, masses, leaves)
        return leaves

    def state_dict(self) -> dict[str, Any]:
        """The full node array (inner sums included, so a restored tree rounds exactly as the original)."""
        return {"capacity": self.capacity, "nodes": self.nodes.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        nodes = np.asarray(state["nodes"], dtype=np.float64)
        if int(state["capacity"]) != self.capacity or nodes.shape != self.nodes.shape:
            raise InputError(f"sum-tree state has capacity {state['capacity']}, this tree {self.capacity}")
        self.nodes[:] = nodes


@dataclass(frozen=True)
class PrioritizedConfig:
    """Proportional prioritization settings (defaults: pfrl's, which the authors' IVF used)."""

    alpha: float = 0.6
    """Priority exponent: ``p_i = (|δ_i| + ε)^α``; 0 is uniform sampling."""
    beta0: float = 0.4
    """Initial importance-sampling exponent, annealed linearly to 1."""
    beta_steps: int = 200_000
    """Number of ``sample`` calls over which β goes from ``beta0`` to 1."""
    epsilon: float = 0.01
    """Added to ``|δ|`` so that no transition gets zero probability."""
    max_error: float = 1.0
    """``|δ|`` is clipped to ``[0, max_error]`` before prioritising (a sigmoid IVF's errors are within ±1)."""

    def __post_init__(self) -> None:
        if not 0 <= self.alpha <= 1:
            raise InputError(f"alpha must be in [0, 1], got {self.alpha}")
        if not 0 <= self.beta0 <= 1:
            raise InputError(f"beta0 must be in [0, 1], got {self.beta0}")
        if self.beta_steps < 1:
            raise InputError(f"beta_steps must be >= 1, got {self.beta_steps}")
        if not self.epsilon > 0:
            raise InputError(f"epsilon must be > 0, got {self.epsilon}")
        if not self.max_error > 0:
            raise InputError(f"max_error must be > 0, got {self.max_error}")


class PrioritizedReplayBuffer:
    """A :class:`ReplayBuffer` sampled with probability ``P(i) = p_i / Σ p`` and importance weights.

    New transitions get the largest priority seen so far, so each is likely to be replayed at least once.
    Weights are ``w_i = (N · P(i))^-β`` divided by the batch's largest weight.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_shape: tuple[int, ...],
        cfg: PrioritizedConfig | None = None,
        obs_dtype: DTypeLike = np.float32,
        action_dtype: DTypeLike = np.float32,
        frame_capacity: int | None = None,
    ) -> None:
        """``frame_capacity``: store image observations ``(C, H, W)`` as frames kept once each in a pool of this
        many (:class:`FrameReplayBuffer`); ``None`` stores every observation whole."""
        self.cfg = cfg or PrioritizedConfig()
        self.storage: ReplayBuffer | FrameReplayBuffer = (
            ReplayBuffer(capacity, obs_shape, action_shape, obs_dtype, action_dtype)
            if frame_capacity is None
            else FrameReplayBuffer(capacity, obs_shape, action_shape, frame_capacity, obs_dtype, action_dtype)
        )
        """The transitions themselves."""
        self.tree = SumTree(capacity)
        """Priorities ``p_i`` (already raised to α)."""
        self._max_priority = 1.0
        self._n_samples = 0

    def __len__(self) -> int:
        return len(self.storage)

    @property
    def beta(self) -> float:
        """Current importance-sampling exponent."""
        return self.cfg.beta0 + (1.0 - self.cfg.beta0) * min(1.0, self._n_samples / self.cfg.beta_steps)

    def add_batch(
        self,
        observations: NDArray[Any],
        actions: NDArray[Any],
        rewards: NDArray[Any],
        next_observations: NDArray[Any],
        terminals: NDArray[Any],
    ) -> NDArray[np.int64]:
        """Append transitions at the largest priority so far; returns their slots."""
        slots = self.storage.add_batch(observations, actions, rewards, next_observations, terminals)
        return self._prioritise(slots)

    def add_trajectory(self, trajectory: Trajectory) -> NDArray[np.int64]:
        """Append every transition of ``trajectory`` at the largest priority so far; returns the slots."""
        return self._prioritise(self.storage.add_trajectory(trajectory))

    def _prioritise(self, slots: NDArray[np.int64]) -> NDArray[np.int64]:
        if isinstance(self.storage, FrameReplayBuffer) and len(self.storage.evicted):
            self.tree.update(self.storage.evicted, np.zeros(len(self.storage.evicted)))
        self.tree.update(slots, np.full(len(slots), self._max_priority))
        return slots

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu") -> Batch:
        """``batch_size`` transitions, one per equal-mass stratum of the priority sum, with weights set."""
        size = len(self.storage)
        total = self.tree.total
        if size == 0 or not total > 0:
            raise InputError("cannot sample from an empty prioritized replay buffer")
        mass = _stratified_masses(rng.random(batch_size), total, np.nextafter(total, 0.0))
        indices = self.tree.find(mass)
        probs = self.tree.get(indices) / total
        weights = (size * probs) ** (-self.beta)
        weights /= weights.max()
        self._n_samples += 1
        weights_t = torch.from_numpy(weights.astype(np.float32)).to(device)
        return replace(self.storage.gather(indices, device), indices=indices, weights=weights_t)

    def update_priorities(self, indices: NDArray[np.int64], td_errors: NDArray[Any]) -> None:
        """Set the priorities of ``indices`` from their TD errors ``(B,)``: ``(min(|δ|, max_error) + ε)^α``."""
        errors = np.minimum(np.abs(np.asarray(td_errors, dtype=np.float64)), self.cfg.max_error)
        if errors.shape != indices.shape:
            raise InputError(f"td_errors shape {errors.shape} does not match indices shape {indices.shape}")
        priorities = (errors + self.cfg.epsilon) ** self.cfg.alpha
        self.tree.update(indices, priorities)
        self._max_priority = max(self._max_priority, float(priorities.max(initial=0.0)))

    def state_dict(self) -> dict[str, Any]:
        """Transitions, priorities, the running max priority and the β schedule position."""
        return {
            "storage": self.storage.state_dict(),
            "tree": self.tree.state_dict(),
            "max_priority": self._max_priority,
            "n_samples": self._n_samples,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.storage.load_state_dict(state["storage"])
        self.tree.load_state_dict(state["tree"])
        self._max_priority = float(state["max_priority"])
        self._n_samples = int(state["n_samples"])


__all__ = ["PrioritizedConfig", "PrioritizedReplayBuffer", "SumTree"]
