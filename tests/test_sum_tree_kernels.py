"""The sum tree's compiled kernels against the whole-batch numpy passes they replaced (commit 70b93cf's
``SumTree``, written out below as the reference): the same nodes bit for bit after every update, the same leaves
found, the same indices and weights sampled from the same generator."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning.prioritized import PrioritizedReplayBuffer, SumTree


def _reference_update(
    tree: SumTree, nodes: NDArray[np.float64], indices: NDArray[np.int64], values: NDArray[np.float64]
) -> None:
    at = indices + tree.n_leaves
    nodes[at] = values
    for _ in range(tree.depth):
        at >>= 1
        nodes[at] = nodes[2 * at] + nodes[2 * at + 1]


def _reference_find(
    tree: SumTree, nodes: NDArray[np.float64], mass: NDArray[np.float64]
) -> NDArray[np.int64]:
    at = np.ones(len(mass), dtype=np.int64)
    remaining = np.array(mass, dtype=np.float64)
    for _ in range(tree.depth):
        left = nodes[2 * at]
        go_right = (remaining >= left) & (nodes[2 * at + 1] > 0)
        remaining -= left * go_right
        at = 2 * at + go_right
    return at - tree.n_leaves


@pytest.mark.parametrize("capacity", [1, 2, 13, 4096, 5000])
def test_updates_and_finds_match_the_numpy_passes(capacity: int) -> None:
    rng = np.random.default_rng(capacity)
    tree = SumTree(capacity)
    nodes = tree.nodes.copy()
    for _ in range(30):
        # Few distinct slots, so batches repeat indices; some priorities zero, as evicted frames leave them.
        indices = rng.integers(0, min(capacity, 40), 32)
        values = rng.random(32) ** 3 * (rng.random(32) > 0.2)
        tree.update(indices, values)
        _reference_update(tree, nodes, indices, values)
        np.testing.assert_array_equal(tree.nodes, nodes)
        total = tree.total
        if not total > 0:
            continue
        cumulative = np.cumsum(tree.get(np.arange(capacity)))
        mass = np.concatenate(
            [rng.random(64) * total, cumulative[cumulative < total], [0.0, np.nextafter(total, 0.0)]]
        )
        np.testing.assert_array_equal(tree.find(mass), _reference_find(tree, nodes, mass))


def test_sampling_matches_the_numpy_passes() -> None:
    rng = np.random.default_rng(0)
    buf = PrioritizedReplayBuffer(300, (3,), ())
    obs = rng.random((200, 3)).astype(np.float32)
    buf.add_batch(
        obs, rng.random(200).astype(np.float32), rng.random(200).astype(np.float32), obs, np.zeros(200)
    )
    nodes = buf.tree.nodes.copy()
    draws, reference = np.random.default_rng(1), np.random.default_rng(1)
    for _ in range(20):
        beta = buf.beta  # before the draw, which advances it
        batch = buf.sample(32, draws)
        total = float(nodes[1])
        mass = (np.arange(32) + reference.random(32)) * (total / 32)
        indices = _reference_find(buf.tree, nodes, np.minimum(mass, np.nextafter(total, 0.0)))
        np.testing.assert_array_equal(batch.indices, indices)
        weights = (len(buf) * (nodes[indices + buf.tree.n_leaves] / total)) ** -beta
        assert batch.weights is not None
        np.testing.assert_array_equal(batch.weights.numpy(), (weights / weights.max()).astype(np.float32))
        errors = rng.normal(size=32) * (rng.random(32) > 0.1)
        buf.update_priorities(batch.indices, errors)
        priorities = (np.minimum(np.abs(errors), buf.cfg.max_error) + buf.cfg.epsilon) ** buf.cfg.alpha
        _reference_update(buf.tree, nodes, indices, priorities)
        np.testing.assert_array_equal(buf.tree.nodes, nodes)


def test_bad_input_writes_nothing() -> None:
    tree = SumTree(5)
    tree.update(np.arange(5), np.ones(5))
    before = tree.nodes.copy()
    for indices, values in (
        ([0, 1], [1.0, np.nan]),
        ([0, 1], [2.0, np.inf]),
        ([0, 5], [1.0, 1.0]),
        ([-1], [1.0]),
    ):
        with pytest.raises(InputError):
            tree.update(np.array(indices), np.array(values))
        np.testing.assert_array_equal(tree.nodes, before)
    with pytest.raises(InputError):
        tree.update(np.arange(3), np.ones(2))
