"""The update schedule: the rules of each learner's earlier hand-written schedule, exact rates, bad input."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import IVFConfig
from grasp_affordance.learning.schedule import UpdateSchedule
from hrl.rainbow import RainbowConfig


@pytest.mark.parametrize("every", [1, 3, 4, 7])
def test_one_step_per_k_transitions_drops_part_steps(every: int) -> None:
    schedule = RainbowConfig(update_every=every, learning_starts=10).schedule
    for stored in (0, 9, 10, 500):
        for pending in range(0, 40):
            expected = pending // every if stored >= 10 else 0
            assert schedule.due(pending, stored) == expected
    capped = RainbowConfig(update_every=every, max_updates=2).schedule
    assert capped.due(100, 10**6) == 2


def test_ivf_rounds_up_between_its_floor_and_cap_once_past_learning_starts() -> None:
    cfg = IVFConfig(learning_starts=64, updates_per_transition=0.25, min_updates=3, max_updates=20)
    for stored in (0, 64, 65, 1000):
        for pending in range(0, 120):
            expected = min(20, max(3, math.ceil(pending * 0.25))) if stored > 64 else 0
            assert cfg.schedule.due(pending, stored) == expected
    # the paper protocol's IVF: one step per episode whatever it stored
    once = IVFConfig(updates_per_transition=0.0, min_updates=1, max_updates=1).schedule
    assert [once.due(p, 100) for p in (0, 1, 50)] == [1, 1, 1]


def test_float_rates_are_read_exactly() -> None:
    tenth = UpdateSchedule.per_transition(0.1, 0, round_up=True)
    assert tenth.rate == Fraction(1, 10)
    assert tenth.due(30, 0) == 3  # ceil(30 * 0.1) is 4 in floats
    assert UpdateSchedule.per_transition(2.0, 5).due(7, 5) == 14


@pytest.mark.parametrize(
    "make",
    [
        lambda: UpdateSchedule(Fraction(-1), 0),
        lambda: UpdateSchedule(Fraction(1), -1),
        lambda: UpdateSchedule(Fraction(1), 0, min_steps=3, max_steps=2),
        lambda: UpdateSchedule.per_transition(math.inf, 0),
    ],
)
def test_bad_schedules_are_input_errors(make: object) -> None:
    with pytest.raises(InputError):
        make()  # type: ignore[operator]
