"""The initiation learners' hand-written passes (grasp_affordance.learning.fast.dense) against their plain
autograd steps: same losses, parameters, Adam moments and priorities to float rounding."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from grasp_affordance.initiation import ActionSpec, BinaryClassifier, InitiationValueFunction, IVFConfig
from grasp_affordance.initiation.classifier import ClassifierConfig
from grasp_affordance.learning.networks import EncoderConfig

torch.set_num_threads(1)


def _policy(obs: torch.Tensor) -> torch.Tensor:
    return (obs[:, 0] > 0).long() + (obs[:, 1] > 0).long()


def _ivfs(encoder: str, readout: str, weights: bool) -> list[InitiationValueFunction]:
    cfg = IVFConfig(
        hidden=(12,),
        encoder=EncoderConfig(kind=encoder, hidden=(16,)),  # type: ignore[arg-type]
        batch_size=8,
        learning_starts=4,
        gamma=0.9,
        discrete_readout=readout,  # type: ignore[arg-type]
        importance_weights=weights,
    )
    return [
        InitiationValueFunction((6,), ActionSpec(3, discrete=True), _policy, cfg, seed=3, implementation=impl)
        for impl in ("autograd", "passes")
    ]


def _fill_ivf(ivf: InitiationValueFunction) -> None:
    rng = np.random.default_rng(7)
    n = 40
    obs = rng.normal(size=(n, 6)).astype(np.float32)
    rewards = (rng.random(n) < 0.3).astype(np.float32)
    ivf.replay.add_batch(obs, rng.integers(0, 3, n), rewards, np.roll(obs, -1, 0), rewards.copy())


@pytest.mark.parametrize(
    ("encoder", "readout", "weights"), [("mlp", "policy", True), ("flatten", "max", False)]
)
def test_ivf_passes_match_the_autograd_step(encoder: str, readout: str, weights: bool) -> None:
    ivfs = _ivfs(encoder, readout, weights)
    assert ivfs[0]._passes is None and ivfs[1]._passes is not None
    for ivf in ivfs:
        _fill_ivf(ivf)
    losses = [[float(ivf._step()) for _ in range(6)] for ivf in ivfs]
    np.testing.assert_allclose(losses[0], losses[1], rtol=1e-5)
    for net in ("q", "q_target"):
        reference, mine = (dict(getattr(ivf, net).named_parameters()) for ivf in ivfs)
        for name, p in reference.items():
            torch.testing.assert_close(mine[name], p, rtol=1e-5, atol=1e-6, msg=f"{net}.{name}")
    np.testing.assert_allclose(ivfs[1].replay.tree.nodes, ivfs[0].replay.tree.nodes, rtol=1e-5)
    # Checkpoints of either load into the other (Adam's moments regrouped) and continue alike.
    for source, sink in ((ivfs[0], ivfs[1]), (ivfs[1], ivfs[0])):
        sink.load_state_dict(source.state_dict())
    after = [[float(ivf._step()) for _ in range(3)] for ivf in ivfs]
    np.testing.assert_allclose(after[0], after[1], rtol=1e-5)


def test_ivf_keeps_autograd_where_the_passes_do_not_apply() -> None:
    twin = IVFConfig(hidden=(8,), n_critics=2)
    assert InitiationValueFunction((4,), ActionSpec(2, discrete=True), _policy, twin)._passes is None
    continuous = InitiationValueFunction((4,), ActionSpec(2), lambda s: s[:, :2], IVFConfig(hidden=(8,)))
    assert continuous._passes is None


def test_classifier_refits_match_the_autograd_refits() -> None:
    cfg = ClassifierConfig(
        hidden=(12,), encoder=EncoderConfig(kind="mlp", hidden=(16,)), batch_size=8, epochs=2
    )
    classifiers = [
        BinaryClassifier((6,), cfg, seed=2, view=lambda x: x[:, :4], implementation=impl)
        for impl in ("autograd", "passes")
    ]
    rng = np.random.default_rng(1)
    examples = [
        (rng.normal(size=(int(rng.integers(3, 9)), 6)).astype(np.float32), bool(rng.random() < 0.5))
        for _ in range(8)
    ]
    for c in classifiers:
        for states, success in examples:
            (c.positives if success else c.negatives).append(states)
    metrics = [
        [c.update() for _ in range(3)] for c in classifiers
    ]  # 3 refits from fresh networks, last batch short
    for reference, mine in zip(*metrics, strict=True):
        assert reference.keys() == mine.keys()
        for key, value in reference.items():
            assert mine[key] == pytest.approx(value, rel=1e-5), key
    states = rng.normal(size=(20, 6)).astype(np.float32)
    np.testing.assert_allclose(
        classifiers[1].probability(states), classifiers[0].probability(states), rtol=1e-5
    )
    classifiers[0].load_state_dict(classifiers[1].state_dict())
    np.testing.assert_allclose(
        classifiers[0].probability(states), classifiers[1].probability(states), rtol=1e-6
    )
