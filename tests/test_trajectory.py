import numpy as np
import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.learning.trajectory import Trajectory


def _traj(successes: list[bool]) -> Trajectory:
    T = len(successes)
    obs = np.arange(T * 2, dtype=np.float32).reshape(T, 2)
    return Trajectory(
        observations=obs,
        actions=np.zeros((T, 1), dtype=np.float32),
        rewards=np.full(T, 0.3, dtype=np.float32),
        next_observations=obs + 1,
        terminals=np.zeros(T, dtype=bool),
        successes=np.array(successes),
        start_index=4,
    )


def test_relabel_cuts_at_first_success() -> None:
    t = _traj([False, False, True, True, False])
    r = t.relabelled_with_cumulant()
    assert len(r) == 3
    np.testing.assert_array_equal(r.rewards, [0, 0, 1])
    np.testing.assert_array_equal(r.terminals, [False, False, True])
    assert r.success and r.start_index == 4


def test_relabel_failure_keeps_all_zero() -> None:
    r = _traj([False] * 4).relabelled_with_cumulant()
    assert len(r) == 4 and not r.success
    assert not r.rewards.any() and not r.terminals.any()


def test_mismatched_lengths_rejected() -> None:
    with pytest.raises(InputError, match="rows"):
        Trajectory(
            observations=np.zeros((3, 2)),
            actions=np.zeros((2, 1)),
            rewards=np.zeros(3, dtype=np.float32),
            next_observations=np.zeros((3, 2)),
            terminals=np.zeros(3, dtype=bool),
            successes=np.zeros(3, dtype=bool),
        )


def test_relabel_keeps_terminal_failures_terminal() -> None:
    t = _traj([False, False, False])
    failed = Trajectory(**{**t.__dict__, "terminals": np.array([False, False, True])})
    r = failed.relabelled_with_cumulant()
    np.testing.assert_array_equal(r.terminals, [False, False, True])
    np.testing.assert_array_equal(r.rewards, [0, 0, 0])
