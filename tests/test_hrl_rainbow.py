"""Rainbow's parts: categorical projection, noisy layers, n-step targets, and learning a tiny chain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.learning.networks import EncoderConfig
from grasp_affordance.learning.trajectory import Trajectory
from hrl.flops import rainbow_step_flops
from hrl.rainbow import NoisyLinear, Rainbow, RainbowConfig, nstep_targets, project_distribution

# Small networks: one thread is fastest, and several threads contend badly on a busy 2-core machine.
torch.set_num_threads(1)


def _random_probs(rng: np.random.Generator, b: int, k: int) -> torch.Tensor:
    p = rng.random((b, k))
    return torch.tensor(p / p.sum(axis=1, keepdims=True), dtype=torch.float64)


def test_projection_preserves_mass_and_shifts_the_mean() -> None:
    rng = np.random.default_rng(0)
    support = torch.linspace(-10.0, 10.0, 51, dtype=torch.float64)
    # Mass concentrated in the middle, so the shifted atoms stay inside the support (no clipping).
    probs = torch.zeros(8, 51, dtype=torch.float64)
    probs[:, 15:36] = _random_probs(rng, 8, 21)
    rewards = torch.tensor(rng.uniform(-1, 1, 8))
    discounts = torch.tensor(rng.uniform(0.5, 1.0, 8))
    out = project_distribution(probs, rewards, discounts, support)
    assert torch.allclose(out.sum(dim=1), torch.ones(8, dtype=torch.float64))
    assert (out >= 0).all()
    mean_in = (probs * support).sum(dim=1)
    assert torch.allclose((out * support).sum(dim=1), rewards + discounts * mean_in, atol=1e-9)


def test_projection_of_terminal_is_a_point_mass_at_the_reward_and_clips_outside() -> None:
    support = torch.linspace(-10.0, 10.0, 21, dtype=torch.float64)  # atoms at the integers
    probs = _random_probs(np.random.default_rng(1), 3, 21)
    out = project_distribution(probs, torch.tensor([1.0, 0.25, 50.0]), torch.zeros(3), support)
    assert out[0, 11].item() == pytest.approx(1.0)  # atom 11 is exactly 1.0
    assert out[1, 10].item() == pytest.approx(0.75)  # 0.25 is a quarter of the way from atom 0.0 to 1.0
    assert out[1, 11].item() == pytest.approx(0.25)
    assert out[2, -1].item() == pytest.approx(1.0)  # beyond v_max: all mass on the last atom
    with pytest.raises(InputError):
        project_distribution(probs, torch.zeros(2), torch.zeros(3), support)


def test_compiled_step_head_matches_the_head_in_torch_where_shifted_atoms_land_on_atoms() -> None:
    # Rewards on atoms with discounts 0 or 1 put every shifted atom exactly on an atom (lower == upper), the
    # projection's edge; rewards past the support's ends clip.
    from hrl.rainbow.head_kernels import greedy_actions, step_head

    rng = np.random.default_rng(3)
    b, n_actions, k = 6, 3, 5
    support = torch.linspace(-2.0, 2.0, k)
    value, adv = torch.randn(2 * b, k), torch.randn(2 * b, n_actions * k)
    target_value, target_adv = torch.randn(b, k), torch.randn(b, n_actions * k)
    actions = torch.from_numpy(rng.integers(0, n_actions, b))
    rewards = torch.tensor([0.0, 1.0, -1.0, 3.0, -5.0, 0.5])
    discounts = torch.tensor([1.0, 0.0, 1.0, 0.0, 1.0, 0.9])
    weights = torch.from_numpy(rng.random(b).astype(np.float32))

    def logits(v: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        a3 = a.view(-1, n_actions, k)
        return (a3 - a3.mean(dim=1, keepdim=True)) + v.unsqueeze(1)

    online = logits(value, adv).requires_grad_()
    log_all = torch.log_softmax(online, dim=2)
    best = (log_all[b:].exp() * support).sum(dim=2).argmax(dim=1)
    next_probs = torch.log_softmax(logits(target_value, target_adv), dim=2).exp()[torch.arange(b), best]
    target = project_distribution(next_probs, rewards, discounts, support)
    reference = -(target * log_all[:b][torch.arange(b), actions]).sum(dim=1)
    (weights * reference).mean().backward()
    assert online.grad is not None
    d_logits = online.grad[:b]

    losses, d_value, d_adv = torch.empty(b), torch.empty(b, k), torch.empty(b, n_actions * k)
    arrays = (value, adv, target_value, target_adv, actions, rewards, discounts, weights, support)
    step_head(*(x.numpy() for x in (*arrays, losses, d_value, d_adv)))
    torch.testing.assert_close(losses, reference.detach())
    torch.testing.assert_close(d_value, d_logits.sum(dim=1))
    torch.testing.assert_close(d_adv, (d_logits - d_logits.mean(dim=1, keepdim=True)).reshape(b, -1))
    greedy = torch.empty(2 * b, dtype=torch.int64)
    greedy_actions(value.numpy(), adv.numpy(), support.numpy(), greedy.numpy())
    assert torch.equal(greedy[b:], best)


def test_noisy_layer_is_deterministic_in_eval_mode_and_noisy_in_training() -> None:
    torch.manual_seed(0)
    layer = NoisyLinear(5, 3)
    x = torch.randn(4, 5)
    gen = torch.Generator().manual_seed(3)
    layer.eval()
    a = layer(x)
    layer.reset_noise(gen)
    assert torch.equal(a, layer(x))
    assert torch.allclose(a, x @ layer.weight_mu.T + layer.bias_mu)
    layer.train()
    layer.reset_noise(gen)
    b = layer(x)
    assert torch.equal(b, layer(x))  # the same noise until it is reset
    layer.reset_noise(gen)
    assert not torch.allclose(b, layer(x))
    with pytest.raises(InputError):
        NoisyLinear(0, 3)


def test_nstep_targets_truncate_at_terminals_and_at_the_end() -> None:
    rewards = np.array([0.0, 1.0, 0.0, 0.0, 2.0])
    terminals = np.array([False, True, False, False, False])
    nt = nstep_targets(rewards, terminals, n=3, gamma=0.5)
    # t=0: r0 + 0.5 r1 then terminal -> discount 0; t=1 terminal at once.
    np.testing.assert_allclose(nt.returns[:2], [0.5, 1.0])
    np.testing.assert_allclose(nt.discounts[:2], [0.0, 0.0])
    # t=2: 3 steps r2 + .5 r3 + .25 r4, bootstrap from s_5 (next-state index 4) with 0.125.
    assert nt.returns[2] == pytest.approx(0.5)
    assert nt.bootstrap[2] == 4 and nt.discounts[2] == pytest.approx(0.125)
    # t=4: only one step is left (time limit, not terminal): bootstrap with 0.5.
    assert (
        nt.bootstrap[4] == 4 and nt.discounts[4] == pytest.approx(0.5) and nt.returns[4] == pytest.approx(2.0)
    )
    with pytest.raises(InputError):
        nstep_targets(rewards, terminals, n=0, gamma=0.5)


def _chain_trajectory(rng: np.random.Generator, n: int, horizon: int) -> Trajectory:
    eye = np.eye(n, dtype=np.float32)
    s, obs, acts, nxt, rew, done = 0, [], [], [], [], []
    for _ in range(horizon):
        a = int(rng.integers(2))
        s2 = min(s + 1, n - 1) if a == 1 else max(s - 1, 0)
        obs.append(eye[s])
        acts.append(a)
        nxt.append(eye[s2])
        rew.append(float(s2 == n - 1))
        done.append(s2 == n - 1)
        s = s2
        if done[-1]:
            break
    d = np.array(done)
    return Trajectory(np.stack(obs), np.array(acts), np.array(rew, np.float32), np.stack(nxt), d, d)


def test_rainbow_learns_to_walk_right_on_a_chain() -> None:
    n = 6
    cfg = RainbowConfig(
        learning_starts=64, batch_size=32, lr=1e-3, update_every=1, target_sync_transitions=50
    )
    agent = Rainbow((n,), 2, cfg, seed=0)
    rng = np.random.default_rng(0)
    updates = 0.0
    for _ in range(80):
        agent.observe(_chain_trajectory(rng, n, 12))
        updates += agent.update()["policy_updates"]
    assert updates > 400 and agent.n_target_syncs == agent.n_observed // 50
    greedy = agent.greedy(torch.eye(n)[: n - 1]).numpy()
    np.testing.assert_array_equal(greedy, np.ones(n - 1))
    # Next to the goal "right" returns 1 at once; further away the value is discounted but still the best.
    q = (agent.online.eval()(torch.eye(n)[: n - 1]) * agent.support).sum(dim=2)
    assert q[n - 2, 1].item() == pytest.approx(1.0, abs=0.1)
    assert (q[:, 1] > q[:, 0]).all()


def test_rainbow_state_round_trip_continues_identically() -> None:
    cfg = RainbowConfig(learning_starts=16, update_every=1)
    a = Rainbow((4,), 2, cfg, seed=1)
    rng = np.random.default_rng(2)
    for _ in range(10):
        a.observe(_chain_trajectory(rng, 4, 6))
    a.update()
    b = Rainbow((4,), 2, cfg, seed=9)
    b.load_state_dict(a.state_dict())
    x = np.eye(4, dtype=np.float32)
    np.testing.assert_array_equal(a.act(x), b.act(x))
    traj = _chain_trajectory(rng, 4, 6)
    a.observe(traj)
    b.observe(traj)
    assert a.update()["policy_loss"] == b.update()["policy_loss"]


def test_rainbow_config_rejects_bad_values() -> None:
    with pytest.raises(InputError):
        RainbowConfig(n_step=0)
    with pytest.raises(InputError):
        RainbowConfig(v_min=1.0, v_max=-1.0)


def test_target_syncs_on_observed_transitions_even_under_an_update_cap() -> None:
    # Two gradient steps per sweep at most: counted in gradient steps the target would sync after 15 sweeps,
    # counted in transitions (pfrl's agent steps) it syncs on the 3rd.
    cfg = RainbowConfig(
        learning_starts=8, batch_size=8, update_every=1, max_updates=2, target_sync_transitions=30
    )
    agent = Rainbow((4,), 2, cfg, seed=0)
    rng = np.random.default_rng(1)

    def synced() -> bool:
        online = agent.online.state_dict()
        return all(torch.equal(v, online[k]) for k, v in agent.target.state_dict().items())

    for sweep in range(1, 7):
        while len(t := _chain_trajectory(rng, 4, 10)) != 10:
            pass
        agent.observe(t)
        assert agent.update()["policy_updates"] == 2
        assert agent.n_target_syncs == sweep // 3
        assert synced() == (sweep % 3 == 0)


@pytest.mark.parametrize("encoder", ["mlp", "flatten"])
def test_hand_written_step_matches_the_autograd_reference(encoder: str) -> None:
    # Same seed, replay and noise streams: after several steps both implementations hold the same weights,
    # Adam moments and priorities, up to float rounding.
    from grasp_affordance.learning.networks import EncoderConfig

    enc = EncoderConfig(kind=encoder, hidden=(24, 16))  # type: ignore[arg-type]
    agents = [
        Rainbow(
            (7,),
            3,
            RainbowConfig(
                encoder=enc,
                hidden=12,
                n_atoms=11,
                learning_starts=8,
                batch_size=8,
                update_every=1,
                implementation=impl,  # type: ignore[arg-type]
            ),
            seed=4,
        )
        for impl in ("autograd", "passes")
    ]
    assert agents[0]._passes is None and agents[1]._passes is not None
    rng = np.random.default_rng(5)
    obs = rng.normal(size=(40, 7)).astype(np.float32)
    traj = Trajectory(
        obs,
        rng.integers(0, 3, 40),
        rng.random(40).astype(np.float32),
        np.roll(obs, -1, axis=0),
        rng.random(40) < 0.1,
        np.zeros(40, dtype=bool),
    )
    for a in agents:
        a.observe(traj)
    losses = [[a._step() for _ in range(6)] for a in agents]
    np.testing.assert_allclose(losses[0], losses[1], rtol=1e-5)
    reference, mine = (dict(a.online.named_parameters()) for a in agents)
    assert set(reference) == set(mine)
    for name, p in reference.items():
        torch.testing.assert_close(mine[name], p, rtol=1e-5, atol=1e-6, msg=name)
        torch.testing.assert_close(mine[name].grad, p.grad, rtol=1e-4, atol=1e-7, msg=name)
    np.testing.assert_allclose(agents[1].replay.tree.nodes, agents[0].replay.tree.nodes, rtol=1e-5)
    # Greedy actions (the IVF's policy) through the mean-weight pass and through the module in eval mode.
    states = torch.from_numpy(rng.normal(size=(50, 7)).astype(np.float32))
    agents[0].online.load_state_dict(agents[1].online.state_dict())
    assert torch.equal(agents[1].greedy(states), agents[0].greedy(states))
    assert agents[1].online.training, "greedy leaves the network in training mode"


def test_images_keep_autograd_and_bad_implementations_are_refused() -> None:
    agent = Rainbow((2, 84, 84), 3, RainbowConfig(buffer_size=64), input_dtype=np.uint8)
    assert agent._passes is None
    with pytest.raises(InputError, match="passes' or 'autograd'"):
        RainbowConfig(implementation="jit")  # type: ignore[arg-type]


def test_hrl_bench_times_the_learners_both_ways_and_whole_sweeps() -> None:
    from hrl.bench import _sweep_rows, _update_rates
    from hrl.fourrooms.domain import FourRoomsConfig, FourRoomsDomain

    rates = _update_rates(FourRoomsDomain(FourRoomsConfig(obs="symbolic")), 0.05)
    kinds = ("rainbow", "ivf", "classifier")
    assert set(rates) == {*kinds, *(f"{kind}_autograd" for kind in kinds), "classifier_joint"}
    assert all(r.updates_per_s > 0 and r.flops_per_update > 0 for r in rates.values())
    assert rates["classifier_joint"].flops_per_update == rates["classifier"].flops_per_update
    record: list[dict[str, float]] = []
    rows = list(_sweep_rows(2, (8,), 1e10, start_stride=60, record=record))
    assert len(rows) == 2 and all("width    8" in r and "rainbow updates" in r and "floor" in r for r in rows)
    assert rows[0].split("sweep 1:")[1].split("s")[0].strip().replace(".", "").isdigit()
    assert [r["sweep"] for r in record] == [1, 2] and all(r["floor_seconds"] >= 0 for r in record)


@pytest.mark.parametrize(
    "encoder", [None, EncoderConfig(kind="flatten"), EncoderConfig(kind="mlp", hidden=(32, 16))]
)
def test_step_flops_counts_every_product_the_step_runs(encoder: EncoderConfig | None) -> None:
    from torch.profiler import ProfilerActivity, profile

    agent = Rainbow(
        (10,),
        3,
        RainbowConfig(learning_starts=0, buffer_size=64, batch_size=8, hidden=12, n_atoms=5, encoder=encoder),
    )
    rng = np.random.default_rng(0)
    obs = rng.random((50, 10)).astype(np.float32)
    agent.replay.add_batch(
        obs, rng.integers(0, 3, 50), rng.random(50).astype(np.float32), obs, np.zeros(50, np.float32)
    )
    agent._step()
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        agent._step()
    counted = 0
    for event in prof.events():
        # From the shapes: addmm (a layer's product with its bias) takes the bias first.
        shapes = {"aten::mm": event.input_shapes[:2], "aten::addmm": event.input_shapes[1:3]}.get(event.name)
        if shapes:
            (m, k), (_, n) = shapes
            counted += 2 * m * k * n
    assert counted > 0 and rainbow_step_flops(agent) == counted


def test_checkpoints_of_either_implementation_resume_with_either() -> None:
    # The passes keep Adam over one flat tensor, autograd one tensor per parameter: a state of either loads
    # into either, and the next steps agree to float rounding.
    cfg = RainbowConfig(hidden=12, n_atoms=11, learning_starts=8, batch_size=8, update_every=1)
    rng = np.random.default_rng(2)
    obs = rng.normal(size=(30, 5)).astype(np.float32)
    traj = Trajectory(
        obs,
        rng.integers(0, 3, 30),
        rng.random(30).astype(np.float32),
        np.roll(obs, -1, axis=0),
        rng.random(30) < 0.1,
        np.zeros(30, dtype=bool),
    )
    for saved_impl in ("passes", "autograd"):
        source = Rainbow((5,), 3, dataclasses.replace(cfg, implementation=saved_impl), seed=1)  # type: ignore[arg-type]
        source.observe(traj)
        for _ in range(3):
            source._step()
        state = source.state_dict()
        resumed = []
        for impl in ("passes", "autograd"):
            agent = Rainbow((5,), 3, dataclasses.replace(cfg, implementation=impl), seed=9)  # type: ignore[arg-type]
            agent.load_state_dict(state)
            resumed.append([agent._step() for _ in range(3)])
        np.testing.assert_allclose(resumed[0], resumed[1], rtol=1e-5)
