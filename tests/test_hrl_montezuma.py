"""Montezuma: the shipped start-state file, rebuilding it, preprocessing against gymnasium's, the options."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from hrl.montezuma import OPTIONS, REBUILD_COMMAND, MontezumaConfig, PlayerState, StartStates, generate_starts
from hrl.montezuma.domain import MontezumaDomain
from hrl.montezuma.emulator import NOOP, Emulator


@pytest.fixture(scope="module")
def starts() -> StartStates:
    return StartStates.load()


def test_shipped_start_states_follow_the_papers_criteria(starts: StartStates) -> None:
    assert len(starts) == 100 and starts.command == REBUILD_COMMAND
    assert set(np.unique(starts.positions[:, 1])) <= {235, 192, 148}
    bottom = starts.positions[:, 1] == 148
    assert np.all(np.abs(starts.positions[bottom, 0] - starts.skull_x[bottom]) >= 20)
    emu = Emulator()
    for i in (0, 37, 99):
        emu.restore(starts.state(i), starts.frames[i])
        p = emu.player()
        assert (p.x, p.y) == tuple(starts.positions[i]) and p.standing and not p.has_key and p.room == 1
        for _ in range(3):
            emu.step(NOOP)
        assert emu.player().standing  # on the ground: not jumping, not falling


def test_rebuilding_a_few_starts_is_deterministic(tmp_path: Path) -> None:
    a = generate_starts(x_step=24, max_starts=3)
    b = generate_starts(x_step=24, max_starts=3)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.frames, b.frames)
    path = a.save(tmp_path / "starts.npz")
    c = StartStates.load(path)
    assert c.state(1) == a.state(1) and c.goal_positions.tolist() == a.goal_positions.tolist()
    with np.load(path) as data:
        fields = dict(data)
    fields["format_version"] = np.array(99)
    bad = tmp_path / "v99.npz"
    np.savez(bad, **fields)
    with pytest.raises(InputError, match="format 99"):
        StartStates.load(bad)
    with pytest.raises(InputError):
        StartStates.load(tmp_path / "missing.npz")


def test_preprocessing_matches_gymnasiums_atari_preprocessing() -> None:
    import ale_py
    import gymnasium as gym
    from gymnasium.wrappers import AtariPreprocessing

    gym.register_envs(ale_py)
    env = AtariPreprocessing(
        gym.make(
            "ALE/MontezumaRevenge-v5", frameskip=1, repeat_action_probability=0.0, full_action_space=True
        ),
        noop_max=0,
        frame_skip=4,
        screen_size=84,
        terminal_on_life_loss=False,
        grayscale_obs=True,
    )
    env.reset(seed=0)
    emu = Emulator()
    rng = np.random.default_rng(0)
    for a in rng.integers(0, 18, 30):
        obs, *_ = env.step(int(a))
        emu.step(int(a))
        np.testing.assert_array_equal(emu.frames[-1], obs)
    env.close()


def test_options_and_symbolic_domain(starts: StartStates) -> None:
    standing = PlayerState(x=26, y=235, room=1, lives=5, has_key=False, skull_x=40, standing=True)
    left_door, key = OPTIONS[0], OPTIONS[-1]
    assert left_door.reached(standing, 4.0) and not left_door.reached(replace(standing, x=30), 4.0)
    assert key.reached(replace(standing, has_key=True), 4.0) and not key.reached(standing, 4.0)
    domain = MontezumaDomain(MontezumaConfig(obs="symbolic", max_starts=4, horizon=4), starts=starts)
    assert domain.start_states().shape == (4, 5) and domain.option_goals().shape == (5, 3)
    rng = np.random.default_rng(0)
    rollouts = domain.rollout(
        np.array([0, 1]), np.array([2, 4]), lambda s, g: rng.integers(0, 18, len(s)), rng
    )
    for r in rollouts:
        assert len(r) <= 4 and r.states.shape == (len(r) + 1, 5) and r.positions.shape == (len(r) + 1, 2)
        np.testing.assert_array_equal(r.states[0], domain.start_states()[r.start_index])
    with pytest.raises(InputError):
        domain.rollout(np.array([4]), np.array([0]), lambda s, g: np.zeros(len(s), np.int64), rng)
    with pytest.raises(InputError):
        MontezumaConfig(max_starts=0)
