"""The shared check of (start, option) pairs that both domains' rollouts use."""

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from hrl.domain import check_pairs


def test_valid_pairs_come_back_as_int_arrays() -> None:
    starts, options = check_pairs(np.array([0, 3]), np.array([1, 0]), n_starts=4, n_options=2)
    assert starts.dtype == np.int64 and options.dtype == np.int64
    np.testing.assert_array_equal(starts, [0, 3])


@pytest.mark.parametrize(
    ("starts", "options", "message"),
    [
        ([0, 1], [0], "equal 1-d shapes"),
        ([4], [0], r"start indices must be in \[0, 4\)"),
        ([-1], [0], "start indices"),
        ([0], [2], r"option indices must be in \[0, 2\)"),
    ],
)
def test_bad_pairs_raise(starts: list[int], options: list[int], message: str) -> None:
    with pytest.raises(InputError, match=message):
        check_pairs(np.array(starts), np.array(options), n_starts=4, n_options=2)
