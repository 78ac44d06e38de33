"""TD3 and its networks: stacked-critic maths, encoders, learning a 1-D reach task, the hand-written passes against
the plain update, exact resume (across implementations and from older checkpoints), benchmark smoke."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import torch

from grasp_affordance.bench.td3 import run_td3_update_benchmark
from grasp_affordance.errors import InputError
from grasp_affordance.learning import (
    TD3,
    Batch,
    CriticEnsemble,
    EncoderConfig,
    FlattenEncoder,
    ReplayBuffer,
    StackedMLP,
    TD3Config,
    make_adam,
    make_encoder,
    seeded_torch,
    set_torch_threads,
)
from grasp_affordance.learning.adam import load_adam_state

DATA = Path(__file__).parent / "data"


@pytest.fixture(autouse=True, scope="module")
def _one_thread() -> Iterator[None]:
    # Small networks run fastest on one thread; a second one only contends with the other test workers.
    before = torch.get_num_threads()
    set_torch_threads(1)
    yield
    set_torch_threads(before)


def test_stacked_mlp_member_equals_its_own_mlp() -> None:
    with seeded_torch(0):
        net = StackedMLP(3, 5, (7, 4), 2)
    x = torch.randn(6, 5)
    out = net(x)
    assert out.shape == (3, 6, 2)
    for k in range(3):
        h = x
        for i, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            h = h @ w[k] + b[k, 0]
            if i < len(net.weights) - 1:
                h = torch.relu(h)
        torch.testing.assert_close(out[k], h)
    torch.testing.assert_close(net(x, members=1)[0], out[0])


def test_twin_critics_are_independent_and_take_actions() -> None:
    with seeded_torch(1):
        critic = CriticEnsemble(FlattenEncoder((4,)), act_dim=2, hidden=(8,), n_critics=2)
    obs, act = torch.randn(5, 4), torch.randn(5, 2)
    q = critic(obs, act)
    assert q.shape == (2, 5, 1)
    assert not torch.allclose(q[0], q[1])
    with pytest.raises(InputError, match="actions"):
        critic(obs)


def test_encoders_shape_features() -> None:
    flat = make_encoder(EncoderConfig(), (2, 3))
    assert flat.out_dim == 6
    assert flat(torch.zeros(5, 2, 3)).shape == (5, 6)
    mlp_enc = make_encoder(EncoderConfig(kind="mlp", hidden=(16, 8)), (6,))
    assert mlp_enc(torch.zeros(3, 6)).shape == (3, 8)
    cnn_cfg = EncoderConfig(kind="cnn", cnn_layers=((8, 8, 4), (16, 4, 2)), cnn_features=32)
    cnn = make_encoder(cnn_cfg, (2, 84, 84))
    pixels = torch.randint(0, 255, (3, 2, 84, 84), dtype=torch.uint8)
    assert cnn.out_dim == 32 and cnn(pixels).shape == (3, 32)
    with pytest.raises(InputError):
        EncoderConfig(kind="transformer")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        make_encoder(EncoderConfig(kind="cnn"), (10,))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"tau": 0.0},
        {"gamma": 1.5},
        {"batch_size": 0},
        {"policy_delay": 0},
        {"hidden": ()},
        {"exploration_sigma": -1},
        {"target_range": (1.0, 0.0)},
        {"target_range": (0.0, float("inf"))},
    ],
)
def test_td3_config_rejects_bad_values(kwargs: dict[str, object]) -> None:
    with pytest.raises(InputError):
        TD3Config(**kwargs)  # type: ignore[arg-type]


def test_act_is_deterministic_without_exploration_and_bounded() -> None:
    agent = TD3(3, 2, TD3Config(hidden=(16,), exploration_sigma=5.0), seed=0)
    rng = np.random.default_rng(0)
    obs = np.array([0.1, -0.2, 0.3], dtype=np.float32)
    a = agent.act(obs, explore=False, rng=rng)
    assert a.shape == (2,) and a.dtype == np.float32
    np.testing.assert_array_equal(a, agent.act(obs, explore=False, rng=rng))
    noisy = agent.act(np.tile(obs, (50, 1)), explore=True, rng=rng)
    assert noisy.shape == (50, 2) and np.all(np.abs(noisy) <= 1.0) and noisy.std() > 0.1


def _reach_episode(agent: TD3, rng: np.random.Generator, explore: bool, x0: float) -> tuple[np.ndarray, ...]:
    """Move a point on [-1, 1] by 0.25·a per step; the reward is minus the distance to 0.5."""
    x = np.array([x0], dtype=np.float32)
    rows: list[tuple[np.ndarray, np.ndarray, float, np.ndarray]] = []
    for _ in range(10):
        a = agent.act(x, explore, rng)
        x_next = np.clip(x + 0.25 * a, -1.0, 1.0).astype(np.float32)
        rows.append((x, a, -abs(float(x_next[0]) - 0.5), x_next))
        x = x_next
    obs, act, rew, nxt = zip(*rows, strict=True)
    return np.array(obs), np.array(act), np.array(rew, dtype=np.float32), np.array(nxt)


def test_td3_learns_to_reach_a_point() -> None:
    cfg = TD3Config(hidden=(64, 64), batch_size=64, learning_starts=200, exploration_sigma=0.3, gamma=0.9)
    rng = np.random.default_rng(0)
    agent = TD3(1, 1, cfg, seed=0)
    replay = ReplayBuffer(10_000, (1,), (1,))
    for _ in range(120):
        obs, act, rew, nxt = _reach_episode(agent, rng, True, rng.uniform(-1, 1))
        replay.add_batch(obs, act, rew, nxt, np.zeros(len(rew), dtype=bool))
        if len(replay) >= cfg.learning_starts:
            for _ in range(len(rew)):
                agent.update(replay.sample(cfg.batch_size, rng))
    for x0 in (-0.9, 0.0, 0.9):
        final = _reach_episode(agent, rng, False, x0)[3][-1, 0]
        assert abs(final - 0.5) < 0.05


def test_td3_learns_to_reach_a_point_through_the_runners_updates() -> None:
    # The runner's step protocol: act, step, add; sync at every episode end.
    from grasp_affordance.runs.updates import Updates

    cfg = TD3Config(hidden=(64, 64), batch_size=64, learning_starts=200, exploration_sigma=0.3, gamma=0.9)
    rng = np.random.default_rng(0)
    agent = TD3(1, 1, cfg, seed=0)
    updates = Updates(agent, np.random.default_rng(1))
    for _ in range(120):
        x = np.array([rng.uniform(-1, 1)], dtype=np.float32)
        for _ in range(10):
            if updates.size < cfg.learning_starts:
                a = rng.uniform(-1, 1, 1).astype(np.float32)
            else:
                a = agent.act(x, True, rng)
            x_next = np.clip(x + 0.25 * a, -1.0, 1.0).astype(np.float32)
            updates.add(x, a, -abs(float(x_next[0]) - 0.5), x_next, False)
            x = x_next
        losses = updates.sync()
    assert updates.size == 1200 and len(losses["critic_loss"]) == 10
    for x0 in (-0.9, 0.0, 0.9):
        final = _reach_episode(agent, rng, False, x0)[3][-1, 0]
        assert abs(final - 0.5) < 0.05


def _filled_replay(rng: np.random.Generator) -> ReplayBuffer:
    replay = ReplayBuffer(500, (4,), (2,))
    n = 300
    replay.add_batch(
        rng.normal(size=(n, 4)).astype(np.float32),
        rng.uniform(-1, 1, (n, 2)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        rng.normal(size=(n, 4)).astype(np.float32),
        rng.random(n) < 0.1,
    )
    return replay


@pytest.mark.parametrize("implementation", ["passes", "autograd"])
def test_resume_continues_with_identical_numbers(implementation: str) -> None:
    cfg = TD3Config(hidden=(32, 32), batch_size=16, implementation=implementation)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    replay = _filled_replay(rng)
    agent = TD3(4, 2, cfg, seed=3)
    for _ in range(7):
        agent.update(replay.sample(16, rng))
    snapshot = copy.deepcopy(agent.state_dict())
    rng_state = copy.deepcopy(rng.bit_generator.state)
    first = [agent.update(replay.sample(16, rng)) for _ in range(9)]

    resumed = TD3(4, 2, cfg, seed=99)
    resumed.load_state_dict(snapshot)
    rng.bit_generator.state = rng_state
    second = [resumed.update(replay.sample(16, rng)) for _ in range(9)]
    assert first == second
    assert resumed.n_updates == agent.n_updates == 16
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(agent, name).parameters(), getattr(resumed, name).parameters(), strict=True):
            assert torch.equal(p, q)


def test_policy_delay_and_targets() -> None:
    agent = TD3(4, 2, TD3Config(hidden=(16,), batch_size=8, policy_delay=2), seed=0)
    replay = _filled_replay(np.random.default_rng(1))
    target_before = [p.clone() for p in agent.critic_target.parameters()]
    m1 = agent.update(replay.sample(8, np.random.default_rng(2)))
    assert "actor_loss" not in m1
    assert all(
        torch.equal(a, b) for a, b in zip(target_before, agent.critic_target.parameters(), strict=True)
    )
    m2 = agent.update(replay.sample(8, np.random.default_rng(3)))
    assert "actor_loss" in m2
    assert not all(
        torch.equal(a, b) for a, b in zip(target_before, agent.critic_target.parameters(), strict=True)
    )


def _grads(agent: TD3, name: str) -> list[torch.Tensor | None]:
    return [p.grad for p in getattr(agent, name).parameters()]


@pytest.mark.parametrize(("layer_norm", "target_range"), [(False, None), (True, None), (False, (-1.0, 1.0))])
def test_the_passes_compute_the_plain_update(
    layer_norm: bool, target_range: tuple[float, float] | None
) -> None:
    cfg = TD3Config(
        hidden=(16, 16),
        batch_size=16,
        policy_delay=2,
        critic_layer_norm=layer_norm,
        target_range=target_range,
    )
    plain = TD3(4, 2, dataclasses.replace(cfg, implementation="autograd"), seed=0)
    fast = TD3(4, 2, dataclasses.replace(cfg, implementation="passes"), seed=0)
    rng = np.random.default_rng(5)
    replay = _filled_replay(rng)
    for step in range(1, 7):
        batch = replay.sample(16, rng)
        expected = plain.update(batch)
        assert fast.update(batch) == pytest.approx(expected, rel=1e-5)
        assert ("actor_loss" in expected) == (step % 2 == 0)
        # Same gradients, not only the same Adam steps (whose size hardly depends on the gradient's).
        for name in ("critic", "actor") if step % 2 == 0 else ("critic",):
            for got, want in zip(_grads(fast, name), _grads(plain, name), strict=True):
                torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-6)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(fast, name).parameters(), getattr(plain, name).parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6)
    norms = list(fast.critic.heads.norm_gains)
    assert len(norms) == (2 if layer_norm else 0)
    assert all(not torch.equal(g, torch.ones_like(g)) for g in norms), "the gains were trained"
    obs = rng.normal(size=(3, 4)).astype(np.float32)
    np.testing.assert_allclose(fast.act(obs, False, rng), plain.act(obs, False, rng), rtol=1e-5, atol=1e-6)


def test_the_plain_update_steps_torch_adam_on_ordinary_parameters() -> None:
    agent = TD3(4, 2, TD3Config(hidden=(16,), batch_size=8, implementation="autograd"), seed=0)
    assert isinstance(agent.critic_optimizer, torch.optim.Adam)
    assert agent.critic_optimizer.param_groups[0]["params"] == list(agent.critic.parameters())
    assert agent.actor_optimizer.param_groups[0]["params"] == list(agent.actor.parameters())
    before = [p.detach().clone() for p in agent.actor.parameters()]
    rng = np.random.default_rng(0)
    replay = _filled_replay(rng)
    agent.update(replay.sample(8, rng))
    agent.update(replay.sample(8, rng))
    assert not all(torch.equal(p, q) for p, q in zip(agent.actor.parameters(), before, strict=True))


def _continue(agent: TD3, batches: list[Batch]) -> list[dict[str, float]]:
    return [agent.update(b) for b in batches]


def _assert_close_losses(got: list[dict[str, float]], expected: list[dict[str, float]]) -> None:
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        assert g == pytest.approx(e, rel=1e-5)


@pytest.mark.parametrize("saved_by", ["passes", "autograd"])
@pytest.mark.parametrize("loaded_by", ["passes", "autograd"])
def test_either_implementation_resumes_the_others_checkpoint(saved_by: str, loaded_by: str) -> None:
    cfg = TD3Config(hidden=(16, 16), batch_size=16, policy_delay=2, critic_layer_norm=True)
    rng = np.random.default_rng(6)
    replay = _filled_replay(rng)
    writer = TD3(4, 2, dataclasses.replace(cfg, implementation=saved_by), seed=0)  # type: ignore[arg-type]
    _continue(writer, [replay.sample(16, rng) for _ in range(5)])
    state = copy.deepcopy(writer.state_dict())
    batches = [replay.sample(16, rng) for _ in range(4)]
    expected = _continue(writer, batches)
    reader = TD3(4, 2, dataclasses.replace(cfg, implementation=loaded_by), seed=9)  # type: ignore[arg-type]
    reader.load_state_dict(state)
    got = _continue(reader, batches)
    if saved_by == loaded_by:
        assert got == expected
    else:
        _assert_close_losses(got, expected)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(reader, name).parameters(), getattr(writer, name).parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6)
    # The optimisers' states went over into the reader's own layout and settings.
    for optimizer in (reader.actor_optimizer, reader.critic_optimizer):
        group = optimizer.param_groups[0]
        assert set(optimizer.state) == set(group["params"])
        assert bool(group["fused"]) == (loaded_by == "passes")


@pytest.mark.parametrize("implementation", ["passes", "autograd"])
def test_a_checkpoint_written_before_the_plain_update_resumes(implementation: str) -> None:
    # Written by the TD3 of commit bde59c8 (hand-written passes, one flat Adam state per network): its state
    # after 5 updates, the next 4 batches, and its losses and state after them.
    saved = torch.load(DATA / "td3_state_bde59c8.pt", weights_only=True)
    config = saved["config"]
    cfg = TD3Config(
        hidden=tuple(config["hidden"]),
        batch_size=config["batch_size"],
        policy_delay=config["policy_delay"],
        critic_layer_norm=config["critic_layer_norm"],
        target_range=tuple(config["target_range"]),
        implementation=implementation,  # type: ignore[arg-type]
    )
    agent = TD3(4, 2, cfg, seed=1)
    agent.load_state_dict(saved["state"])
    batches = [Batch(**b, indices=np.zeros(16, np.int64)) for b in saved["batches"]]
    losses = _continue(agent, batches)
    after = agent.state_dict()
    assert after["n_updates"] == saved["after"]["n_updates"] == 9
    if implementation == "passes":
        assert losses == saved["losses"]
        for name in ("actor", "critic", "actor_target", "critic_target"):
            assert all(torch.equal(after[name][k], v) for k, v in saved["after"][name].items())
    else:
        _assert_close_losses(losses, saved["losses"])
        for name in ("actor", "critic", "actor_target", "critic_target"):
            for k, v in saved["after"][name].items():
                torch.testing.assert_close(after[name][k], v, rtol=1e-4, atol=1e-6)


def test_an_adam_state_of_other_parameters_is_refused() -> None:
    small = make_adam([torch.zeros(3, requires_grad=True)], 1e-3)
    small.param_groups[0]["params"][0].grad = torch.ones(3)
    small.step()
    large = torch.optim.Adam([torch.zeros(2, requires_grad=True), torch.zeros(2, requires_grad=True)])
    with pytest.raises(InputError, match="holds 3 moments"):
        load_adam_state(large, small.state_dict())


@pytest.mark.parametrize("implementation", ["passes", "autograd"])
def test_clipped_targets_hold_the_critic_inside_the_return_range(implementation: str) -> None:
    # Rewards of 5 on every transition: unclipped, Q's fixed point is 5 / (1 − γ) = 50; clipped to [0, 1.5],
    # every target is 1.5, so both critics settle there.
    rng = np.random.default_rng(0)
    cfg = TD3Config(hidden=(32, 32), batch_size=64, gamma=0.9, critic_lr=3e-3, implementation=implementation)  # type: ignore[arg-type]
    replay = ReplayBuffer(512, (3,), (1,))
    obs = rng.normal(size=(512, 3)).astype(np.float32)
    replay.add_batch(
        obs,
        rng.uniform(-1, 1, (512, 1)),
        np.full(512, 5.0, np.float32),
        obs[::-1].copy(),
        np.zeros(512, np.float32),
    )
    q = {}
    for target_range in (None, (0.0, 1.5)):
        agent = TD3(3, 1, dataclasses.replace(cfg, target_range=target_range), seed=0)
        for _ in range(600):
            agent.update(replay.sample(64, rng))
        with torch.no_grad():
            q[target_range] = agent.critic(torch.from_numpy(obs), torch.zeros(512, 1))
    assert torch.allclose(q[(0.0, 1.5)], torch.tensor(1.5), atol=0.1)
    assert q[None].mean() > 5.0  # climbing toward 50 without the clip


def test_loading_a_different_size_raises_input_error() -> None:
    state = TD3(4, 2, TD3Config(hidden=(16,))).state_dict()
    with pytest.raises(InputError, match="network sizes"):
        TD3(4, 2, TD3Config(hidden=(32,))).load_state_dict(state)


def test_benchmark_smoke() -> None:
    before = torch.get_num_threads()
    result = run_td3_update_benchmark(
        obs_dim=5, act_dim=2, batch=16, n_updates=3, repeats=1, replay_size=64, threads=2
    )
    assert result.torch_threads == 2 and torch.get_num_threads() == before
    assert result.ours_updates_per_s > 0 and result.sb3_updates_per_s > 0
    assert result.ratio == pytest.approx(result.ours_updates_per_s / result.sb3_updates_per_s)
    assert result.as_dict()["batch"] == 16
    assert "ratio" in result.format()[-1]
