"""Memory plan of accuracy runs (replay capacities sized to a budget) and tensor-backed checkpoint states."""

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.runs.checkpoint import (
    ARRAY_TAG,
    MIN_BYTES,
    from_checkpoint,
    load_checkpoint,
    save_checkpoint,
    to_checkpoint,
)
from hrl.accuracy import GIB, AccuracyConfig, budgeted, plan_memory
from hrl.montezuma import MontezumaConfig

PIXELS = ((4, 84, 84), (1, 84, 84), np.uint8)
"""Montezuma pixel observations: state stack, goal frame, dtype."""


def _montezuma(method: str = "ivf", **kw: object) -> AccuracyConfig:
    return AccuracyConfig(env="montezuma", method=method, montezuma=MontezumaConfig(), **kw)  # type: ignore[arg-type]


def test_frame_pools_hold_the_papers_rows_within_the_budget() -> None:
    for method in ("binary", "ivf", "weighted"):
        cfg = _montezuma(method)
        plan = plan_memory(cfg, *PIXELS, n_options=5, horizon=200)
        assert plan.total_bytes <= 8.0 * GIB and plan.row_bytes == 2 * 5 * 8
        assert plan.policy_capacity == cfg.rainbow.buffer_size == 300_000
        assert plan.ivf_capacity == (0 if method == "binary" else 100_000)
        # About half a new frame per row fills a pool: the paper's rows fit without early eviction.
        assert plan.policy_frames > 0.5 * plan.policy_capacity
        assert plan.ivf_frames >= 0.5 * plan.ivf_capacity and (plan.ivf_frames == 0) == (method == "binary")
        sized = budgeted(cfg, plan)
        assert sized.rainbow.frame_capacity == plan.policy_frames
        assert sized.initiation.ivf.frame_capacity == (plan.ivf_frames or None)
    smaller = plan_memory(_montezuma(memory_budget_gib=4.0), *PIXELS, n_options=5, horizon=200)
    assert 0 < smaller.policy_frames < plan.policy_frames
    with pytest.raises(InputError, match="frame pools"):
        plan_memory(_montezuma(memory_budget_gib=0.2), *PIXELS, n_options=5, horizon=200)
    vectors = plan_memory(AccuracyConfig(), (4,), (2,), np.float32, n_options=4, horizon=50)
    assert vectors.policy_frames == vectors.ivf_frames == 0
    assert budgeted(AccuracyConfig(), vectors).rainbow.frame_capacity is None


def test_pixel_rows_stored_whole_are_sized_to_the_budget() -> None:
    for method in ("binary", "ivf", "weighted"):
        cfg = _montezuma(method, memory_budget_gib=4.0, frame_replay=False)
        plan = plan_memory(cfg, *PIXELS, n_options=5, horizon=200)
        assert plan.row_bytes == 2 * 5 * 84 * 84
        assert plan.total_bytes <= 4.0 * GIB
        assert 1024 <= plan.policy_capacity < cfg.rainbow.buffer_size
        assert plan.ivf_capacity == (0 if method == "binary" else plan.policy_capacity)
        assert (plan.classifier_bytes == 0) == (method == "ivf")
        sized = budgeted(cfg, plan)
        assert sized.rainbow.buffer_size == plan.policy_capacity
    whole = {"frame_replay": False}
    bigger = plan_memory(_montezuma(memory_budget_gib=8.0, **whole), *PIXELS, n_options=5, horizon=200)
    assert (
        bigger.policy_capacity
        > plan_memory(_montezuma(memory_budget_gib=4.0, **whole), *PIXELS, 5, 200).policy_capacity
    )


def test_buffers_that_do_not_fit_raise() -> None:
    fixed = _montezuma(size_replay_to_budget=False, frame_replay=False)
    with pytest.raises(InputError, match="memory_budget_gib"):
        plan_memory(fixed, *PIXELS, n_options=5, horizon=200)
    with pytest.raises(InputError, match="learning needs"):
        plan_memory(_montezuma(memory_budget_gib=0.2, frame_replay=False), *PIXELS, n_options=5, horizon=200)
    small = replace(fixed, rainbow=replace(fixed.rainbow, buffer_size=2000))
    small = replace(
        small, initiation=replace(small.initiation, ivf=replace(small.initiation.ivf, buffer_size=2000))
    )
    assert plan_memory(small, *PIXELS, n_options=5, horizon=200).policy_capacity == 2000
    with pytest.raises(InputError, match="memory_budget_gib"):
        AccuracyConfig(memory_budget_gib=0.0)


def test_vector_observations_keep_their_capacities() -> None:
    cfg = AccuracyConfig(memory_budget_gib=1.0)
    plan = plan_memory(cfg, (4,), (2,), np.float32, n_options=4, horizon=50)
    assert plan.policy_capacity == cfg.rainbow.buffer_size
    assert plan.ivf_capacity == cfg.initiation.ivf.buffer_size


def test_checkpoint_state_round_trips_through_tensors(tmp_path: Path) -> None:
    big = np.arange(MIN_BYTES, dtype=np.uint8).reshape(-1, 64)
    state: dict[str, Any] = {
        "replay": {"observations": big, "small": np.ones(3, np.float32)},
        "examples": [(big[:2048].copy(), None)],
        "net": {"w": torch.ones(2)},
        "rng": ("MT19937", np.zeros(624, np.uint32), 0),
    }
    converted = to_checkpoint(state)
    assert set(converted["replay"]["observations"]) == {ARRAY_TAG}
    assert isinstance(converted["replay"]["small"], np.ndarray)
    np.testing.assert_array_equal(from_checkpoint(converted)["replay"]["observations"], big)
    path = save_checkpoint(tmp_path, 3, state)
    raw = torch.load(path, weights_only=False)
    assert set(raw["replay"]["observations"]) == {ARRAY_TAG}, "large arrays are stored as tensors"
    back = load_checkpoint(path)
    assert isinstance(back["replay"]["observations"], np.ndarray)
    np.testing.assert_array_equal(back["replay"]["observations"], big)
    np.testing.assert_array_equal(back["examples"][0][0], big[:2048])
    assert back["examples"][0][1] is None and isinstance(back["examples"][0], tuple)
    assert torch.equal(back["net"]["w"], torch.ones(2))
    np.testing.assert_array_equal(back["rng"][1], state["rng"][1])
