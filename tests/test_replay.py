"""Uniform and prioritized replay: ring-buffer contracts, exact state round trips, sum-tree maths, PER statistics."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.learning import (
    PrioritizedConfig,
    PrioritizedReplayBuffer,
    ReplayBuffer,
    SumTree,
    Trajectory,
)


def _trajectory(n: int, obs_dim: int = 3, offset: float = 0.0) -> Trajectory:
    obs = offset + np.arange(n * obs_dim, dtype=np.float32).reshape(n, obs_dim)
    return Trajectory(
        observations=obs,
        actions=np.full((n, 2), offset, dtype=np.float32),
        rewards=offset + np.arange(n, dtype=np.float32),
        next_observations=obs + 1,
        terminals=np.arange(n) == n - 1,
        successes=np.zeros(n, dtype=bool),
    )


def test_add_and_gather_keep_every_field() -> None:
    buf = ReplayBuffer(10, (3,), (2,))
    slots = buf.add_trajectory(_trajectory(4))
    assert list(slots) == [0, 1, 2, 3] and len(buf) == 4
    batch = buf.gather(np.array([3, 0]))
    assert batch.observations.dtype == torch.float32
    np.testing.assert_array_equal(batch.observations.numpy(), [[9, 10, 11], [0, 1, 2]])
    np.testing.assert_array_equal(batch.next_observations.numpy(), [[10, 11, 12], [1, 2, 3]])
    np.testing.assert_array_equal(batch.rewards.numpy(), [3, 0])
    np.testing.assert_array_equal(batch.terminals.numpy(), [1.0, 0.0])
    assert batch.weights is None


def test_ring_buffer_overwrites_oldest_first() -> None:
    buf = ReplayBuffer(5, (3,), (2,))
    buf.add_trajectory(_trajectory(3, offset=0.0))
    slots = buf.add_trajectory(_trajectory(4, offset=100.0))
    assert list(slots) == [3, 4, 0, 1] and len(buf) == 5
    np.testing.assert_array_equal(buf.gather(np.arange(5)).rewards.numpy(), [102, 103, 2, 100, 101])


def test_batch_larger_than_capacity_keeps_newest_rows() -> None:
    buf = ReplayBuffer(3, (3,), (2,))
    buf.add_trajectory(_trajectory(1))
    buf.add_trajectory(_trajectory(7))
    assert len(buf) == 3
    assert sorted(buf.gather(np.arange(3)).rewards.numpy().tolist()) == [4, 5, 6]
    # The write position advanced by all 7 rows: the next row lands after the newest one.
    buf.add_trajectory(_trajectory(1, offset=50.0))
    assert 50.0 in buf.gather(np.arange(3)).rewards.numpy()


def test_discrete_actions_and_image_dtypes_are_kept() -> None:
    buf = ReplayBuffer(8, (1, 4, 4), (), obs_dtype=np.uint8, action_dtype=np.int64)
    obs = np.full((2, 1, 4, 4), 255, dtype=np.uint8)
    buf.add_batch(obs, np.array([1, 0]), np.zeros(2, np.float32), obs, np.zeros(2, bool))
    batch = buf.sample(4, np.random.default_rng(0))
    assert batch.observations.dtype == torch.uint8 and batch.actions.dtype == torch.int64
    assert batch.observations.shape == (4, 1, 4, 4) and batch.actions.shape == (4,)


def test_bad_input_raises_input_error() -> None:
    with pytest.raises(InputError):
        ReplayBuffer(0, (3,), (2,))
    buf = ReplayBuffer(8, (3,), (2,))
    with pytest.raises(InputError, match="observations"):
        buf.add_batch(np.zeros((2, 4)), np.zeros((2, 2)), np.zeros(2), np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(InputError, match="empty"):
        buf.sample(4, np.random.default_rng(0))


def test_replay_state_round_trip_is_exact() -> None:
    buf = ReplayBuffer(6, (3,), (2,))
    for k in range(3):
        buf.add_trajectory(_trajectory(3, offset=10.0 * k))
    state = buf.state_dict()
    copy = ReplayBuffer(6, (3,), (2,))
    copy.load_state_dict(state)
    assert len(copy) == len(buf) == 6
    for b in (buf, copy):
        b.add_trajectory(_trajectory(2, offset=99.0))
    x_batch, y_batch = buf.sample(16, np.random.default_rng(3)), copy.sample(16, np.random.default_rng(3))
    for x, y in (
        (x_batch.observations, y_batch.observations),
        (x_batch.rewards, y_batch.rewards),
        (x_batch.actions, y_batch.actions),
    ):
        assert torch.equal(x, y)
    with pytest.raises(InputError, match="capacity"):
        ReplayBuffer(7, (3,), (2,)).load_state_dict(state)
    with pytest.raises(InputError):
        ReplayBuffer(6, (4,), (2,)).load_state_dict(state)


def test_sum_tree_sums_and_finds_like_a_cumulative_sum() -> None:
    rng = np.random.default_rng(0)
    tree = SumTree(13)
    priorities = rng.random(13) * (rng.random(13) > 0.3)
    tree.update(np.arange(13), priorities)
    assert tree.total == pytest.approx(priorities.sum())
    mass = rng.random(500) * priorities.sum()
    expected = np.searchsorted(np.cumsum(priorities), mass, side="right")
    np.testing.assert_array_equal(tree.find(mass), expected)
    assert np.all(priorities[tree.find(mass)] > 0)


def test_sum_tree_repeated_indices_take_the_last_value() -> None:
    tree = SumTree(4)
    tree.update(np.array([1, 1, 2]), np.array([5.0, 2.0, 3.0]))
    np.testing.assert_array_equal(tree.get(np.array([0, 1, 2, 3])), [0, 2, 3, 0])
    assert tree.total == 5.0
    with pytest.raises(InputError):
        tree.update(np.array([0]), np.array([-1.0]))


def _per(cfg: PrioritizedConfig, n: int = 4) -> PrioritizedReplayBuffer:
    buf = PrioritizedReplayBuffer(16, (3,), (2,), cfg)
    buf.add_trajectory(_trajectory(n))
    return buf


def test_per_samples_in_proportion_to_priority() -> None:
    buf = _per(PrioritizedConfig(alpha=1.0, epsilon=1e-6))
    buf.update_priorities(np.arange(4), np.array([0.1, 0.2, 0.3, 0.4]))
    rng = np.random.default_rng(0)
    counts = np.bincount(np.concatenate([buf.sample(32, rng).indices for _ in range(500)]), minlength=4)
    np.testing.assert_allclose(counts / counts.sum(), [0.1, 0.2, 0.3, 0.4], atol=0.01)


def test_per_alpha_zero_is_uniform_and_alpha_shapes_priorities() -> None:
    buf = _per(PrioritizedConfig(alpha=0.0))
    buf.update_priorities(np.arange(4), np.array([0.0, 0.1, 0.5, 1.0]))
    np.testing.assert_allclose(buf.tree.get(np.arange(4)), 1.0)
    buf = _per(PrioritizedConfig(alpha=0.5, epsilon=0.01, max_error=0.5))
    buf.update_priorities(np.arange(4), np.array([-0.09, 0.24, 3.0, 0.0]))
    np.testing.assert_allclose(buf.tree.get(np.arange(4)), np.sqrt([0.1, 0.25, 0.51, 0.01]))


def test_per_importance_weights_and_beta_schedule() -> None:
    cfg = PrioritizedConfig(alpha=1.0, beta0=0.4, beta_steps=10, epsilon=1e-6)
    buf = _per(cfg)
    buf.update_priorities(np.arange(4), np.array([0.1, 0.2, 0.3, 0.4]))
    rng = np.random.default_rng(0)
    for k in range(3):
        assert buf.beta == pytest.approx(0.4 + 0.6 * k / 10)
        beta = buf.beta
        batch = buf.sample(8, rng)
        probs = buf.tree.get(batch.indices) / buf.tree.total
        w = (4 * probs) ** -beta
        assert batch.weights is not None
        np.testing.assert_allclose(batch.weights.numpy(), w / w.max(), rtol=1e-6)
    for _ in range(20):
        buf.sample(2, rng)
    assert buf.beta == 1.0


def test_new_transitions_get_the_max_priority() -> None:
    buf = _per(PrioritizedConfig(alpha=1.0, epsilon=0.01))
    buf.update_priorities(np.array([0, 1]), np.array([0.5, 0.2]))
    slots = buf.add_trajectory(_trajectory(2, offset=5.0))
    np.testing.assert_allclose(buf.tree.get(slots), 1.0)  # the initial max priority is 1
    with pytest.raises(InputError, match="shape"):
        buf.update_priorities(np.array([0, 1]), np.array([0.5]))


def test_per_state_round_trip_continues_identically() -> None:
    cfg = PrioritizedConfig(beta_steps=50)
    a = _per(cfg, n=6)
    a.update_priorities(np.arange(6), np.linspace(0, 1, 6))
    rng = np.random.default_rng(4)
    a.sample(4, rng)
    b = PrioritizedReplayBuffer(16, (3,), (2,), cfg)
    b.load_state_dict(a.state_dict())
    ra, rb = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(5):
        x, y = a.sample(4, ra), b.sample(4, rb)
        np.testing.assert_array_equal(x.indices, y.indices)
        assert x.weights is not None and y.weights is not None and torch.equal(x.weights, y.weights)
        errors = np.abs(np.sin(x.indices.astype(float)))
        a.update_priorities(x.indices, errors)
        b.update_priorities(y.indices, errors)
    np.testing.assert_array_equal(a.tree.nodes, b.tree.nodes)


@pytest.mark.parametrize(
    "kwargs",
    [{"alpha": 1.5}, {"beta0": -0.1}, {"beta_steps": 0}, {"epsilon": 0.0}, {"max_error": 0.0}],
)
def test_prioritized_config_rejects_bad_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(InputError):
        PrioritizedConfig(**kwargs)  # type: ignore[arg-type]
