"""``python -m hrl bench``'s FLOP counts against a hand count and against torch's own count of the products a
real update runs, its ``--json`` record, and the accuracy runner's progress inside a sweep."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from grasp_affordance.bench.td3 import run_td3_update_benchmark, td3_update_flops
from grasp_affordance.initiation import (
    ActionSpec,
    BinaryClassifier,
    ClassifierConfig,
    InitiationValueFunction,
    IVFConfig,
)
from grasp_affordance.learning.networks import CriticEnsemble, EncoderConfig, FlattenEncoder
from grasp_affordance.learning.td3 import TD3, TD3Config
from hrl.accuracy import AccuracyConfig, AccuracyExperiment, SweepBar, SweepProgress, run_accuracy
from hrl.bench import _fill
from hrl.cli import main
from hrl.flops import classifier_step_flops, ivf_step_flops, products, rainbow_step_flops
from hrl.fourrooms import FourRoomsConfig
from hrl.rainbow import Rainbow, RainbowConfig

torch.set_num_threads(1)

SMALL_CNN = EncoderConfig(kind="cnn", cnn_layers=((4, 8, 4), (8, 4, 2)), cnn_features=16)
"""36 × 36 inputs → 8 × 8 × 4 → 3 × 3 × 8 → 16."""


def _torch_count(work: Callable[[], object]) -> int:
    """FLOPs torch's dispatcher-level counter sees in ``work`` (mm, bmm, addmm, baddbmm, convolutions and their
    backward; it gives in-place ``addmm_`` none, which the updates below do not call)."""
    with FlopCounterMode(display=False) as counter:
        work()
    return int(counter.get_total_flops())


def test_products_match_a_hand_count() -> None:
    mlp = nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Linear(4, 2))
    # Forward 2·(3·4 + 4·2); backward: both weight gradients, and the second layer's input gradient.
    p = products(mlp, torch.zeros(1, 3))
    assert (p.forward, p.backward) == (40, 24 + 16 + 16)
    conv = nn.Sequential(nn.Conv2d(2, 4, 8, stride=4), nn.ReLU(), nn.Conv2d(4, 8, 4, stride=2))
    first, second = 2 * 4 * 8 * 8 * (2 * 8 * 8), 2 * 8 * 3 * 3 * (4 * 4 * 4)  # outputs 8 × 8, then 3 × 3
    p = products(conv, torch.zeros(1, 2, 36, 36))
    assert (p.forward, p.backward) == (first + second, first + 2 * second)
    # Twin stacked heads on 5 inputs, one critic asked for: each layer once, its input gradient but the first.
    critic = CriticEnsemble(FlattenEncoder((3,)), 2, (6,), n_critics=2)
    assert products(critic.heads, torch.zeros(1, 5)).forward == 2 * 2 * (5 * 6 + 6 * 1)

    class FirstCritic(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.critic = critic

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return self.critic(x[:, :3], x[:, 3:], members=1)

    one = products(FirstCritic(), torch.zeros(1, 5))
    assert (one.forward, one.backward) == (2 * (5 * 6 + 6), 2 * (5 * 6 + 6) + 2 * 6)


def _pixel_rainbow() -> Rainbow:
    cfg = RainbowConfig(
        learning_starts=0, buffer_size=64, batch_size=4, hidden=12, n_atoms=5, encoder=SMALL_CNN
    )
    agent = Rainbow((2, 36, 36), 3, cfg, input_dtype=np.uint8)
    _fill(agent.replay.add_batch, (2, 36, 36), np.uint8, 3)
    return agent


def test_rainbow_pixel_count_matches_torch() -> None:
    # The vector step's count is checked against the profiler in test_hrl_rainbow.
    agent = _pixel_rainbow()
    agent._step()
    # The autograd step runs its backward over the s' rows too (their gradients are zero); the floor does not.
    extra = agent.cfg.batch_size * products(agent.online, torch.zeros(1, 2, 36, 36)).backward
    assert _torch_count(agent._step) == rainbow_step_flops(agent) + extra


@pytest.mark.parametrize("images", [False, True])
def test_ivf_count_matches_torch(images: bool) -> None:
    shape: tuple[int, ...] = (2, 36, 36) if images else (10,)
    dtype: type[np.generic] = np.uint8 if images else np.float32
    encoder = SMALL_CNN if images else EncoderConfig(kind="mlp", hidden=(16,))
    agent = (
        _pixel_rainbow()
        if images
        else Rainbow((10,), 3, RainbowConfig(buffer_size=64, batch_size=8, hidden=12, n_atoms=5))
    )
    cfg = IVFConfig(hidden=(8,), batch_size=4, encoder=encoder)
    ivf = InitiationValueFunction(shape, ActionSpec(3, discrete=True), agent.greedy, cfg, obs_dtype=dtype)
    _fill(ivf.replay.add_batch, shape, dtype, 3)
    ivf._step()
    assert _torch_count(ivf._step) == ivf_step_flops(ivf, agent.online) > 0


@pytest.mark.parametrize("encoder", [EncoderConfig(kind="mlp", hidden=(16,)), SMALL_CNN])
def test_classifier_count_matches_torch(encoder: EncoderConfig) -> None:
    shape = (2, 36, 36) if encoder.kind == "cnn" else (6,)
    # Warm-started: a rebuilt CNN runs one row through its convolutions to size its FC layer, outside the steps.
    cfg = ClassifierConfig(hidden=(8,), batch_size=8, encoder=encoder, reinitialize=False)
    classifier = BinaryClassifier(shape, cfg)
    rng = np.random.default_rng(0)
    classifier.positives.extend(rng.random((12, *shape)).astype(np.float32) for _ in range(2))
    classifier.negatives.extend(rng.random((12, *shape)).astype(np.float32) for _ in range(2))
    classifier.update()  # builds the network the count reads
    metrics: dict[str, float] = {}
    flops = _torch_count(lambda: metrics.update(classifier.update()))
    taken = 48 // 8 - int(metrics["classifier_skipped_batches"])
    assert taken > 0 and flops == taken * classifier_step_flops(classifier, torch.zeros(1, *shape))


@pytest.mark.parametrize("layer_norm", [False, True])
def test_td3_count_matches_torch_over_a_policy_delay(layer_norm: bool) -> None:
    agent = TD3(6, 2, TD3Config(hidden=(16, 8), batch_size=8, buffer_size=64, critic_layer_norm=layer_norm))
    replay = agent.make_replay()
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(64, 6)).astype(np.float32)
    actions = rng.uniform(-1, 1, (64, 2)).astype(np.float32)
    replay.add_batch(obs, actions, np.zeros(64, np.float32), obs[::-1].copy(), np.zeros(64, np.float32))
    agent.update(replay.sample(8, rng))
    agent.update(replay.sample(8, rng))  # the actor's passes are built on its first step
    delay = agent.cfg.policy_delay
    counted = _torch_count(lambda: [agent.update(replay.sample(8, rng)) for _ in range(delay)])
    assert counted == delay * td3_update_flops(agent, 8)


def test_td3_benchmark_reports_its_floor() -> None:
    pytest.importorskip("stable_baselines3")
    result = run_td3_update_benchmark(
        obs_dim=5, act_dim=2, batch=16, n_updates=3, repeats=1, replay_size=64, matmul_seconds=0.01
    )
    assert result.matmul_peak_flops > 0 and result.flops_per_update == td3_update_flops(
        TD3(5, 2, TD3Config(batch_size=16, buffer_size=64)), 16
    )
    assert result.as_dict()["floor_ratio"] == pytest.approx(
        result.matmul_peak_flops / (result.ours_updates_per_s * result.flops_per_update)
    )
    assert any("floor" in line for line in result.format())


def test_bench_json_is_the_last_line_with_every_update_kind(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["bench", "--json", "--seconds", "0.01", "--no-montezuma", "--no-antmaze", "--sweeps", "0"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    record = json.loads(lines[-1])
    assert record["matmul_peak_flops"] > 0
    for key in ("rainbow_symbolic", "rainbow_pixels", "ivf", "classifier", "classifier_joint", "td3"):
        entry = record[key]
        assert entry["updates_per_s"] > 0 and entry["flops_per_update"] > 0, key
        ratio = record["matmul_peak_flops"] / (entry["updates_per_s"] * entry["flops_per_update"])
        assert entry["floor_ratio"] == pytest.approx(ratio), key
        cpu = record["matmul_peak_cpu_flops"] / (entry["updates_per_cpu_s"] * entry["flops_per_update"])
        assert entry["cpu_floor_ratio"] == pytest.approx(cpu), key
        # How close the products come to the large-product rate is the bench's to print: under load it moves.
        assert entry["products_per_s"] > 0 and entry["products_floor_ratio"] > 0, key
    assert record["rainbow_pixels"]["flops_per_update"] > 10 * record["rainbow_symbolic"]["flops_per_update"]
    # 3 learners x 2 FourRooms modes, their 3 autograd references and the joint refits on symbolic inputs, TD3.
    assert sum("x floor" in line for line in lines) == 11
    joint = record["classifier_joint"]
    assert joint["flops_per_update"] == record["classifier"]["flops_per_update"]
    assert "classifier_joint" not in record["domains"]["fourrooms pixels"]
    symbolic = record["domains"]["fourrooms symbolic"]
    for kind in ("rainbow", "ivf", "classifier"):
        assert symbolic[f"{kind}_autograd"]["flops_per_update"] == symbolic[kind]["flops_per_update"], kind
        assert f"{kind}_autograd" not in record["domains"]["fourrooms pixels"], kind


def test_bench_refuses_bad_budgets(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--seconds", "0"]) == 2
    assert "seconds > 0" in capsys.readouterr().err


def _tiny() -> AccuracyConfig:
    cfg = AccuracyConfig(
        method="weighted",
        episodes=1,
        fourrooms=FourRoomsConfig(start_stride=26, horizon=8),
        rainbow=RainbowConfig(learning_starts=8, max_updates=3, buffer_size=4096),
        rollout_batch=8,
    )
    init = cfg.initiation
    ivf = replace(init.ivf, learning_starts=8, min_updates=2, max_updates=3, buffer_size=4096)
    clf = replace(init.classifier, batch_size=4)
    return replace(cfg, initiation=replace(init, ivf=ivf, classifier=clf, gestation_period=1))


def test_a_sweep_reports_its_pairs_and_updates_and_the_row_does_not_change() -> None:
    cfg = _tiny()
    reported: list[SweepProgress] = []
    with_progress = AccuracyExperiment(cfg)
    rows = [with_progress.episode(reported.append) for _ in range(2)]
    plain = AccuracyExperiment(cfg)
    timing = ("rollout_seconds", "update_seconds")
    for row in rows:
        assert {k: v for k, v in row.items() if k not in timing} == {
            k: v for k, v in plain.episode().items() if k not in timing
        }
    second = reported[len(reported) // 2 :]
    pairs = len(with_progress.pair_starts)
    rollouts = [r.pairs_done for r in second if r.phase == "rollouts"]
    assert rollouts == [0, *range(8, pairs, 8), pairs]  # batches of 8
    assert [r.phase for r in second[-2:]] == ["policy update", "initiation update"]
    policy, initiation = second[-2:]
    assert (
        policy.updates_due == rows[1]["policy_updates"] and initiation.updates_due == rows[1]["ivf_updates"]
    )
    assert policy.executed == rows[1]["executed"]
    taken = (sum(r["policy_updates"] for r in rows), sum(r["ivf_updates"] for r in rows))
    assert with_progress.updates_taken() == taken


def test_the_sweep_bar_shows_pairs_and_updates_taken_as_they_go(capsys: pytest.CaptureFixture[str]) -> None:
    class Counting:
        taken = (5, 0)

        def updates_taken(self) -> tuple[int, int]:
            return self.taken

    experiment = Counting()
    bar = SweepBar(experiment, interval=0.01)  # type: ignore[arg-type]
    try:
        bar(SweepProgress("rollouts", 0, 40, 0, 0))
        bar(SweepProgress("rollouts", 16, 40, 3, 0))
        assert bar.bar.n == 16 and bar.bar.total == 40 and "executed=3" in bar.bar.postfix
        bar(SweepProgress("policy update", 40, 40, 7, 100))
        assert "updates=0/100" in bar.bar.postfix
        experiment.taken = (65, 0)  # the ticker, not a report, brings this onto the bar
        deadline = time.monotonic() + 5
        while "updates=60/100" not in bar.bar.postfix and time.monotonic() < deadline:
            time.sleep(0.01)
        assert "updates=60/100" in bar.bar.postfix
    finally:
        bar.close()
    assert "policy update" in capsys.readouterr().err


def test_the_runner_puts_the_sweep_on_a_bar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_accuracy(_tiny(), tmp_path / "run", progress=True)
    err = capsys.readouterr().err
    assert "rollouts" in err and "initiation update" in err and "updates=" in err
