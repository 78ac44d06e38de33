"""Hand-written MLP passes, flat parameters and the direct Adam step: each equals what it replaces."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from grasp_affordance.errors import InputError
from grasp_affordance.learning import (
    CriticEnsemble,
    FlattenEncoder,
    MLPPass,
    StackedMLP,
    adam_step,
    flatten_parameters,
    seeded_torch,
)


def _net(n: int = 3, layer_norm: bool = False) -> StackedMLP:
    with seeded_torch(0):
        net = StackedMLP(n, 5, (7, 4), 2, layer_norm=layer_norm)
    with torch.no_grad():  # gains and offsets away from their initial 1 and 0, so the test can see them
        for p in (*net.norm_gains, *net.norm_offsets):
            p.add_(torch.randn(p.shape) * 0.3)
    return net


@pytest.mark.parametrize("layer_norm", [False, True])
def test_forward_equals_the_module(layer_norm: bool) -> None:
    net = _net(layer_norm=layer_norm)
    x = torch.randn(6, 5)
    full, first = MLPPass(net, 6), MLPPass(net, 6, members=1)
    full.load(x)
    first.load(x[:, :3], x[:, 3:])
    torch.testing.assert_close(full.forward(), net(x))
    torch.testing.assert_close(first.forward(), net(x, members=1))


@pytest.mark.parametrize("layer_norm", [False, True])
def test_backward_writes_autograd_gradients(layer_norm: bool) -> None:
    net = _net(layer_norm=layer_norm)
    x, d_out = torch.randn(6, 5), torch.randn(3, 6, 2)
    expected = torch.autograd.grad((net(x) * d_out).sum(), list(net.parameters()))
    p = MLPPass(net, 6)
    p.load(x)
    p.forward()
    p.backward(d_out)
    for param, grad in zip(net.parameters(), expected, strict=True):
        assert param.grad is not None
        torch.testing.assert_close(param.grad, grad)
    # A second step overwrites the gradients instead of adding to them.
    p.backward(d_out)
    for param, grad in zip(net.parameters(), expected, strict=True):
        torch.testing.assert_close(param.grad, grad)


@pytest.mark.parametrize("layer_norm", [False, True])
@pytest.mark.parametrize("members", [1, 3])
def test_input_grad_equals_autograd_and_selects_columns(members: int, layer_norm: bool) -> None:
    net = _net(layer_norm=layer_norm)
    x = torch.randn(6, 5, requires_grad=True)
    d_out = torch.randn(members, 6, 2)
    (expected,) = torch.autograd.grad((net(x, members=members) * d_out).sum(), [x])
    p = MLPPass(net, 6, members=members)
    p.load(x.detach())
    p.forward()
    torch.testing.assert_close(p.input_grad(d_out).sum(dim=0), expected)
    torch.testing.assert_close(p.input_grad(d_out, slice(-2, None)).sum(dim=0), expected[:, -2:])
    assert all(param.grad is None for param in net.parameters())


def test_chained_inputs_share_columns() -> None:
    with seeded_torch(1):
        actor, critic = StackedMLP(1, 3, (8,), 2), StackedMLP(2, 5, (8,), 1)
    critic_pass = MLPPass(critic, 4)
    actor_pass = MLPPass(actor, 4, inputs=critic_pass.inputs[:, :3])
    s = torch.randn(4, 3)
    critic_pass.load(s)
    torch.tanh(actor_pass.forward()[0], out=critic_pass.inputs[:, 3:])
    a = torch.tanh(actor(s)[0])
    torch.testing.assert_close(critic_pass.forward(), critic(torch.cat([s, a], dim=1)))


def test_pass_contracts() -> None:
    net = _net()
    with pytest.raises(InputError, match="members"):
        MLPPass(net, 4, members=4)
    with pytest.raises(InputError, match="batch"):
        MLPPass(net, 0)
    with pytest.raises(InputError, match="inputs must be"):
        MLPPass(net, 4, inputs=torch.zeros(4, 6))
    p = MLPPass(net, 4)
    with pytest.raises(InputError, match="rows"):
        p.load(torch.zeros(3, 5))
    with pytest.raises(InputError, match="columns"):
        p.load(torch.zeros(4, 4), torch.zeros(4, 2))
    with pytest.raises(InputError, match="all 3 members"):
        MLPPass(net, 4, members=2).backward(torch.zeros(2, 4, 2))


def test_flat_parameters_are_shared_with_the_module() -> None:
    with seeded_torch(2):
        critic = CriticEnsemble(FlattenEncoder((3,)), act_dim=1, hidden=(6,))
    obs, act = torch.randn(5, 3), torch.randn(5, 1)
    before = critic(obs, act).detach()
    state = {k: v.clone() for k, v in critic.state_dict().items()}
    flat = flatten_parameters(critic)
    assert flat.numel() == sum(p.numel() for p in critic.parameters())
    torch.testing.assert_close(critic(obs, act), before)
    with torch.no_grad():
        flat.mul_(0.0)
    assert torch.count_nonzero(critic(obs, act)) == 0
    critic.load_state_dict(state)
    torch.testing.assert_close(critic(obs, act), before)
    assert flat.grad is not None
    with torch.no_grad():
        next(critic.parameters()).grad.fill_(1.0)  # type: ignore[union-attr]
    assert flat.grad.sum() > 0
    with pytest.raises(InputError, match="no parameters"):
        flatten_parameters(nn.ReLU())


@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
@pytest.mark.parametrize("sizes", [(50,), (50, 7, 1)])
def test_adam_step_equals_torch_adam(weight_decay: float, sizes: tuple[int, ...]) -> None:
    torch.manual_seed(3)
    starts = [torch.randn(n) for n in sizes]
    mine = [s.clone().requires_grad_() for s in starts]
    theirs = [s.clone().requires_grad_() for s in starts]
    opt_mine = torch.optim.Adam(mine, lr=1e-2, fused=True, weight_decay=weight_decay)
    opt_theirs = torch.optim.Adam(theirs, lr=1e-2, fused=True, weight_decay=weight_decay)
    for _ in range(4):
        for m, t in zip(mine, theirs, strict=True):
            grad = torch.randn(m.shape)
            m.grad, t.grad = grad.clone(), grad.clone()
        adam_step(opt_mine)
        opt_theirs.step()
        assert all(torch.equal(m, t) for m, t in zip(mine, theirs, strict=True))
    for i in range(len(sizes)):
        state_mine, state_theirs = opt_mine.state_dict()["state"][i], opt_theirs.state_dict()["state"][i]
        assert all(torch.equal(state_mine[k], state_theirs[k]) for k in ("step", "exp_avg", "exp_avg_sq"))


def test_adam_step_falls_back_to_step_for_other_optimisers() -> None:
    a, b = torch.ones(3, requires_grad=True), torch.ones(2, requires_grad=True)
    a.grad, b.grad = torch.ones(3), torch.ones(2)
    opt = torch.optim.Adam([a, b], lr=0.1, foreach=True)
    adam_step(opt)
    adam_step(opt)
    assert float(opt.state[a]["step"]) == 2.0 and torch.all(a < 1.0) and torch.all(b < 1.0)
