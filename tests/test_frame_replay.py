"""FrameReplayBuffer: the same transitions as whole-observation replay, one copy per distinct frame."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.learning.frame_replay import FrameReplayBuffer
from grasp_affordance.learning.prioritized import PrioritizedReplayBuffer
from grasp_affordance.learning.replay import ReplayBuffer

STACK, SIDE = 4, 6
SHAPE = (STACK + 1, SIDE, SIDE)  # four stacked frames and a goal frame


def _execution(
    rng: np.random.Generator, steps: int, goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An option execution as the accuracy runs store it: goal-stacked ``s`` and ``s'`` of a frame stack."""
    frames = rng.integers(0, 256, (steps + STACK, SIDE, SIDE), dtype=np.uint8)
    stacks = np.stack([frames[t : t + STACK] for t in range(steps + 1)])
    with_goal = np.concatenate([stacks, np.broadcast_to(goal, (steps + 1, 1, SIDE, SIDE))], axis=1)
    actions = rng.integers(0, 3, steps)
    rewards = rng.random(steps).astype(np.float32)
    terminals = (rng.random(steps) < 0.1).astype(np.float32)
    return with_goal[:-1], actions, rewards, with_goal[1:], terminals


def _hindsight(obs: np.ndarray, nxt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same execution relabelled with its final frame as the goal."""
    goal = nxt[-1, STACK - 1]
    relabel = obs.copy(), nxt.copy()
    for part in relabel:
        part[:, STACK] = goal
    return relabel


def _assert_same(a: ReplayBuffer | FrameReplayBuffer, b: FrameReplayBuffer, slots: np.ndarray) -> None:
    x, y = a.gather(slots), b.gather(slots)
    for field in ("observations", "actions", "rewards", "next_observations", "terminals"):
        assert torch.equal(getattr(x, field), getattr(y, field)), field


def test_frames_are_stored_once_and_transitions_come_back_unchanged() -> None:
    rng = np.random.default_rng(0)
    whole = ReplayBuffer(400, SHAPE, (), np.uint8, np.int64)
    frames = FrameReplayBuffer(400, SHAPE, (), frame_capacity=2000)
    goal = rng.integers(0, 256, (SIDE, SIDE), dtype=np.uint8)
    steps = 0
    for _ in range(5):
        obs, act, rew, nxt, term = _execution(rng, 20, goal)
        her_obs, her_nxt = _hindsight(obs, nxt)
        for o, n in ((obs, nxt), (her_obs, her_nxt)):
            assert np.array_equal(
                whole.add_batch(o, act, rew, n, term), frames.add_batch(o, act, rew, n, term)
            )
        steps += 20
    assert len(frames) == len(whole) == 200
    _assert_same(whole, frames, np.arange(200))
    # Per execution: its 20 + 4 frames (the hindsight goal is its own last frame), plus the one option goal.
    assert frames.frames_held == 5 * (20 + STACK) + 1
    assert frames.frames_held * SIDE * SIDE < 0.1 * 2 * 200 * np.prod(SHAPE)


def test_a_full_pool_evicts_the_oldest_rows_and_prioritized_replay_never_samples_them() -> None:
    rng = np.random.default_rng(1)
    buffer = PrioritizedReplayBuffer(
        1000, SHAPE, (), obs_dtype=np.uint8, action_dtype=np.int64, frame_capacity=60
    )
    whole = ReplayBuffer(1000, SHAPE, (), np.uint8, np.int64)
    goal = rng.integers(0, 256, (SIDE, SIDE), dtype=np.uint8)
    for i in range(4):
        batch = _execution(rng, 20, goal)  # 25 new frames each: the third and fourth evict rows
        assert np.array_equal(buffer.add_batch(*batch), whole.add_batch(*batch))
        storage = buffer.storage
        assert isinstance(storage, FrameReplayBuffer)
        assert storage.frames_held <= 60
        if i == 2:
            assert len(storage.evicted) > 0
    assert len(storage) < 80
    live = np.arange(80 - len(storage), 80)
    _assert_same(whole, storage, live)
    sampled = np.concatenate([buffer.sample(32, rng).indices for _ in range(50)])
    assert set(sampled.tolist()) <= set(live.tolist())
    assert buffer.tree.get(np.arange(80 - len(storage))).max() == 0.0


def test_ring_reuse_releases_frames_and_state_round_trip_continues_identically() -> None:
    rng = np.random.default_rng(2)
    a = FrameReplayBuffer(30, SHAPE, (), frame_capacity=500)
    goal = rng.integers(0, 256, (SIDE, SIDE), dtype=np.uint8)
    for _ in range(4):
        a.add_batch(*_execution(rng, 12, goal))
    assert len(a) == 30 and a.frames_held <= 30 + 3 * (STACK + 1) + 1
    b = FrameReplayBuffer(30, SHAPE, (), frame_capacity=500)
    b.load_state_dict(a.state_dict())
    batch = _execution(rng, 12, goal)
    assert np.array_equal(a.add_batch(*batch), b.add_batch(*batch))
    _assert_same(a, b, np.arange(30))
    x, y = a.sample(16, np.random.default_rng(3)), b.sample(16, np.random.default_rng(3))
    assert torch.equal(x.observations, y.observations) and a.frames_held == b.frames_held


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(InputError, match="images"):
        FrameReplayBuffer(10, (4,), (), frame_capacity=10)
    small = FrameReplayBuffer(10, SHAPE, (), frame_capacity=8)
    with pytest.raises(InputError, match="distinct frames"):
        small.add_batch(*_execution(np.random.default_rng(4), 5, np.zeros((SIDE, SIDE), np.uint8)))
    with pytest.raises(InputError, match="shape"):
        small.add_batch(
            np.zeros((2, 3, SIDE, SIDE), np.uint8),
            np.zeros(2),
            np.zeros(2),
            np.zeros((2, 3, SIDE, SIDE), np.uint8),
            np.zeros(2),
        )
    whole = ReplayBuffer(10, SHAPE, (), np.uint8, np.int64)
    with pytest.raises(InputError, match="whole observations"):
        small.load_state_dict(whole.state_dict())
    other = FrameReplayBuffer(10, SHAPE, (), frame_capacity=9)
    with pytest.raises(InputError, match="capacity"):
        other.load_state_dict(small.state_dict())
