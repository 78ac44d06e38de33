"""A step's products replayed alone: the calls recorded are the step's products with their layouts, and
replaying them runs those products only."""

from __future__ import annotations

import torch
from torch import nn

from grasp_affordance.bench.products import TensorSpec, products_rate, record_products, replay_rate

# One thread: a small product split over two threads on a loaded 2-core machine waits for whichever thread was
# descheduled, and its rate swings 100-fold from one timing to the next.
torch.set_num_threads(1)


def test_a_linear_steps_products_are_recorded_with_their_shapes_and_layouts() -> None:
    torch.manual_seed(0)
    layer = nn.Linear(5, 3)
    x = torch.randn(4, 5)

    def step() -> None:
        layer(x).square().sum().backward()

    calls = record_products(step)
    # Forward addmm (4x5)(5x3), then the weight gradient (3x4)(4x5); x needs no input gradient.
    shapes = [[a.shape for a in c.args if isinstance(a, TensorSpec)] for c in calls]
    assert shapes == [[(3,), (4, 5), (5, 3)], [(3, 4), (4, 5)]]
    # The forward's weight operand is the transposed view of the (3, 5) weight.
    assert calls[0].args[2].stride == (1, 5)
    assert layer.weight.grad is not None  # the step ran for real


def test_replaying_no_products_is_fast_and_replaying_products_counts_units() -> None:
    a, b = torch.randn(64, 64), torch.randn(64, 64)

    def two_products() -> int:
        torch.mm(a, b)
        torch.mm(b, a)
        return 2

    calls = record_products(two_products)
    assert len(calls) == 2
    once = replay_rate(calls, 0.05)
    assert once > 0
    # Two units per recorded call: the units' rate is twice the replays' (to the timing's noise).
    assert 0.5 * once < products_rate(two_products, 0.05) / 2 < 2.0 * once
    assert replay_rate([], 0.01) > once


def test_work_that_waits_is_slow_by_the_wall_and_fast_by_cpu_time() -> None:
    import time

    from grasp_affordance.bench.td3 import work_rates

    def wait() -> int:
        time.sleep(0.005)  # 5 ms of wall time, next to no CPU time
        return 1

    rate = work_rates(wait, 0.05)
    assert rate.per_s < 250 and rate.per_cpu_s > 5 * rate.per_s
