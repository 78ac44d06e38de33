"""The joint refit of several classifiers against each classifier's own update (the reference)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from chain_mdp import ChainMDP, TabularPolicy

from grasp_affordance.initiation import (
    ActionSpec,
    BinaryClassifier,
    ClassifierConfig,
    Gestation,
    InitiationValueFunction,
    IVFConfig,
    UniformInitiation,
    WeightedClassifier,
    refit_together,
    update_together,
)
from grasp_affordance.learning import Trajectory


def _trajectories(n: int, seed: int) -> list[Trajectory]:
    mdp = ChainMDP(6, horizon=18)
    rng = np.random.default_rng(seed)
    p = np.array([0.5, 0.7, 0.3, 0.9, 0.6])
    return [mdp.rollout(int(rng.integers(5)), p, rng) for _ in range(n)]


def _classifiers(cfg: ClassifierConfig, n_trajectories: tuple[int, ...]) -> list[BinaryClassifier]:
    """Classifiers of different seeds and example counts, so their refits have different numbers of batches,
    short last batches, and (for a count of 1) nothing to train on."""
    out = []
    for i, n in enumerate(n_trajectories):
        c = BinaryClassifier((6,), cfg, seed=i)
        for t in _trajectories(n, seed=10 + i):
            c.observe(t)
        out.append(c)
    return out


def _assert_same(joint: list[BinaryClassifier], alone: list[BinaryClassifier]) -> None:
    for a, b in zip(joint, alone, strict=True):
        assert (a.net is None) == (b.net is None)
        if a.net is None or b.net is None:
            continue
        for (name, p), q in zip(a.net.state_dict().items(), b.net.state_dict().values(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5, msg=name)
        sa, sb = (c._optimizer.state_dict()["state"] for c in (a, b))  # type: ignore[union-attr]
        assert sa.keys() == sb.keys()
        for k in sa:
            assert sa[k]["step"].dtype == sb[k]["step"].dtype and float(sa[k]["step"]) == float(sb[k]["step"])
            for m in ("exp_avg", "exp_avg_sq"):
                torch.testing.assert_close(sa[k][m], sb[k][m], rtol=1e-4, atol=1e-7)
        assert a._rng.bit_generator.state == b._rng.bit_generator.state
        x = np.eye(6, dtype=np.float32)
        np.testing.assert_allclose(a.probability(x), b.probability(x), rtol=1e-4, atol=1e-5)


def _assert_same_metrics(joint: list[dict[str, float]], alone: list[dict[str, float]]) -> None:
    for a, b in zip(joint, alone, strict=True):
        assert list(a) == list(b)
        np.testing.assert_allclose(list(a.values()), list(b.values()), rtol=1e-4)


@pytest.mark.parametrize("reinitialize", [True, False])
def test_joint_refit_matches_each_classifier_refit_alone(reinitialize: bool) -> None:
    cfg = ClassifierConfig(hidden=(32, 16), batch_size=16, epochs=2, reinitialize=reinitialize)
    joint = _classifiers(cfg, (40, 12, 1, 25, 40))
    alone = copy.deepcopy(joint)
    for _ in range(
        2
    ):  # a second refit warm-starts from the first's network and Adam state unless reinitialized
        metrics = refit_together(joint)
        _assert_same_metrics(metrics, [c.update() for c in alone])
        _assert_same(joint, alone)
    assert [m["classifier_trained"] for m in metrics] == [1.0, 1.0, 0.0, 1.0, 1.0]


def test_joint_refit_of_weighted_classifiers_sharing_an_ivf() -> None:
    # A deterministic policy, so that every read of V picks the same actions.
    ivf_cfg = IVFConfig(hidden=(16,), learning_starts=32)
    ivf = InitiationValueFunction(
        (6,), ActionSpec(2, discrete=True), TabularPolicy(np.array([0.0, 1.0, 0.0, 1.0, 1.0])), ivf_cfg
    )
    for t in _trajectories(30, seed=0):
        ivf.observe(t)
    ivf.update()
    cfg = ClassifierConfig(hidden=(16,), batch_size=16)
    joint: list[BinaryClassifier] = []
    for i, n in enumerate((30, 18)):
        c = WeightedClassifier((6,), ivf, cfg, seed=i, owns_ivf=False)
        for t in _trajectories(n, seed=20 + i):
            c.observe(t)
        joint.append(c)
    alone = [copy.copy(c) for c in copy.deepcopy(joint)]
    for copied in alone:
        assert isinstance(copied, WeightedClassifier)
        copied.ivf, copied.values = ivf, ivf.value  # the copies read the same IVF, as the originals do
    _assert_same_metrics(refit_together(joint), [c.update() for c in alone])
    _assert_same(joint, alone)


def test_joint_refit_trains_the_other_implementation_alone() -> None:
    cfg = ClassifierConfig(hidden=(16,), batch_size=16)
    passes = _classifiers(cfg, (20,))
    reference = BinaryClassifier((6,), cfg, seed=1, implementation="autograd")
    for t in _trajectories(20, seed=11):
        reference.observe(t)
    joint = [*passes, reference]
    alone = copy.deepcopy(joint)
    _assert_same_metrics(refit_together(joint), [c.update() for c in alone])
    _assert_same(joint, alone)


def test_update_together_keeps_gestation_and_other_learners() -> None:
    classifiers = _classifiers(ClassifierConfig(hidden=(16,), batch_size=16), (20, 15))
    copies = copy.deepcopy(classifiers)
    joint = update_together([*(Gestation(c, period=3) for c in classifiers), UniformInitiation()])
    alone = [*(Gestation(c, period=3).update() for c in copies), UniformInitiation().update()]
    _assert_same_metrics(joint, alone)
    assert joint[0]["gestating"] == 1.0 and joint[2] == {"observed": 0.0}
    _assert_same(classifiers, copies)
