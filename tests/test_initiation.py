"""Initiation learners: Eq. 1, bonuses, gestation, sampling, the factory, IVF correctness on known chains, growth of
the initiation set with an improving policy, and exact resume of every learner."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import torch
from chain_mdp import (
    ChainMDP,
    CorridorMDP,
    PracticePolicy,
    TabularPolicy,
    accuracy_experiment,
    success_probability,
)

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import (
    COUNT_BONUS_SCALES,
    LEARNER_NAMES,
    ActionSpec,
    BinaryClassifier,
    ClassifierConfig,
    CompetenceProgressBonus,
    CountBonus,
    Gestation,
    InitiationLearner,
    InitiationValueFunction,
    IVFConfig,
    LearnerConfig,
    SharedIVF,
    UniformInitiation,
    WeightedClassifier,
    WeightedConfig,
    eq1_weights,
    make_learner,
    sample_start,
)
from grasp_affordance.learning import EncoderConfig, Trajectory, set_torch_threads

SMALL_IVF = IVFConfig(hidden=(32, 32), lr=1e-3, learning_starts=32)
SMALL_CLASSIFIER = ClassifierConfig(hidden=(32, 32), epochs=3)
DISCRETE = ActionSpec(2, discrete=True)


@pytest.fixture(autouse=True, scope="module")
def _one_thread() -> Iterator[None]:
    # Small networks run fastest on one thread; a second one only contends with the other test workers.
    before = torch.get_num_threads()
    set_torch_threads(1)
    yield
    set_torch_threads(before)


def _trajectories(p_right: list[float], n: int, seed: int, n_states: int = 6) -> list[Trajectory]:
    mdp = ChainMDP(n_states, horizon=3 * n_states)
    rng = np.random.default_rng(seed)
    return [mdp.rollout(int(rng.integers(n_states - 1)), np.array(p_right), rng) for _ in range(n)]


# ---------------------------------------------------------------- Eq. 1 and the bonuses


def test_eq1_weights_follow_their_definition() -> None:
    labels = np.array([True, False, True, False])
    values = np.array([0.75, 0.75, 0.125, 0.125])  # exact in binary, so 1 - V is exact too
    np.testing.assert_array_equal(eq1_weights(labels, values), [0.75, 0.25, 0.125, 0.875])
    np.testing.assert_array_equal(
        eq1_weights(labels, values, improvement_prior=True), [1.0, 0.25, 1.0, 0.875]
    )
    with pytest.raises(InputError):
        eq1_weights(labels, values[:3])


def test_weighted_classifier_weights_come_from_its_ivf() -> None:
    p = [0.0, 1.0, 0.0, 1.0, 1.0]  # deterministic, so that every readout of V picks the same actions
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.array(p)), SMALL_IVF, seed=0)
    for t in _trajectories(p, 20, seed=0):
        ivf.observe(t)
    ivf.update()
    states = ChainMDP(6, 18).observe(np.array([0, 1, 2, 3, 4, 2]))
    labels = np.array([True, False, True, False, True, True])
    plain = WeightedClassifier((6,), ivf, SMALL_CLASSIFIER)
    np.testing.assert_array_equal(
        plain.example_weights(states, labels), eq1_weights(labels, ivf.value(states))
    )
    competence = CompetenceProgressBonus(ivf)
    optimistic = WeightedClassifier(
        (6,), ivf, SMALL_CLASSIFIER, WeightedConfig(True), weight_bonus=competence
    )
    v = np.clip(ivf.value(states) + np.abs(ivf.value(states) - ivf.target_value(states)), 0, 1)
    np.testing.assert_array_equal(
        optimistic.example_weights(states, labels), eq1_weights(labels, v, improvement_prior=True)
    )


def test_count_bonus_decays_as_inverse_sqrt_of_executions() -> None:
    authors, paper = CountBonus(0.5), CountBonus(0.5, offset=0.0)
    states = np.zeros((1, 3))
    for n in range(6):
        assert authors(states, starts=np.array([2]))[0] == pytest.approx(0.5 / np.sqrt(n + 1))
        assert paper(states, starts=np.array([2]))[0] == pytest.approx(0.5 / np.sqrt(max(n, 1)))
        for b in (authors, paper):
            b.observe(Trajectory(**_chain_fields(), start_index=2))
    assert authors(states, starts=np.array([7]))[0] == 0.5  # another start is untouched


def _chain_fields() -> dict[str, Any]:
    t = _trajectories([1.0] * 5, 1, seed=0)[0]
    return {
        f: getattr(t, f)
        for f in ("observations", "actions", "rewards", "next_observations", "terminals", "successes")
    }


def test_count_bonus_shares_counts_through_key_of_start() -> None:
    bonus = CountBonus(1.0, key_of_start=np.array([0, 0, 1]))
    bonus.observe(Trajectory(**_chain_fields(), start_index=1))
    bonus.observe(Trajectory(**_chain_fields(), start_index=-1))  # not from the start set: not counted
    # Starts 0 and 1 share grasp 0, executed once; start 2 is grasp 1, never executed.
    np.testing.assert_allclose(bonus(np.zeros((3, 3)), starts=np.arange(3)), [1 / np.sqrt(2)] * 2 + [1.0])
    with pytest.raises(InputError, match="starts"):
        bonus(np.zeros((2, 3)))
    with pytest.raises(InputError, match="key_of_start"):
        bonus.observe(Trajectory(**_chain_fields(), start_index=5))


def test_competence_bonus_is_the_ivf_change() -> None:
    p = [1.0, 0.0, 1.0, 1.0, 1.0]
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.array(p)), SMALL_IVF, seed=1)
    states = ChainMDP(6, 18).observe(np.arange(5))
    bonus = CompetenceProgressBonus(ivf, scale=2.0)
    np.testing.assert_array_equal(bonus(states), np.zeros(5))
    for t in _trajectories(p, 20, seed=1):
        ivf.observe(t)
    ivf.update()
    expected = 2.0 * np.abs(ivf.value(states) - ivf.target_value(states))
    np.testing.assert_array_equal(bonus(states), expected)
    assert expected.max() > 0


# ---------------------------------------------------------------- gestation, sampling, uniform, factory


def test_gestation_holds_until_five_successes() -> None:
    inner = BinaryClassifier((6,), SMALL_CLASSIFIER)
    learner = Gestation(inner, period=5)
    states = ChainMDP(6, 18).observe(np.arange(5))
    failures = _trajectories([0.0] * 5, 10, seed=0)
    successes = _trajectories([1.0] * 5, 5, seed=0)
    for t in failures + successes[:4]:
        learner.observe(t)
    learner.update()
    assert learner.gestating and inner.fitted
    np.testing.assert_array_equal(learner.scores(states), np.ones(5))
    assert learner.decide(states).all()
    learner.observe(successes[4])
    assert not learner.gestating
    np.testing.assert_array_equal(learner.scores(states), inner.scores(states))
    with pytest.raises(InputError):
        Gestation(inner, period=-1)


def test_sample_start_is_proportional_uniform_on_zeros_and_max() -> None:
    rng = np.random.default_rng(0)
    draws = np.bincount([sample_start(np.array([1.0, 0.0, 3.0]), rng) for _ in range(4000)], minlength=3)
    np.testing.assert_allclose(draws / 4000, [0.25, 0.0, 0.75], atol=0.02)
    zeros = np.bincount([sample_start(np.zeros(4), rng) for _ in range(4000)], minlength=4)
    np.testing.assert_allclose(zeros / 4000, 0.25, atol=0.03)
    ties = {sample_start(np.array([0.2, 0.9, 0.9]), rng, mode="max") for _ in range(50)}
    assert ties == {1, 2}
    for bad in (np.array([]), np.array([0.5, -0.1]), np.array([np.nan]), np.ones((2, 2))):
        with pytest.raises(InputError):
            sample_start(bad, rng)
    with pytest.raises(InputError, match="proportional"):
        sample_start(np.ones(2), rng, mode="softmax")  # type: ignore[arg-type]


def test_uniform_learner_admits_everything() -> None:
    learner = UniformInitiation()
    learner.observe(_trajectories([0.0] * 5, 1, seed=0)[0])
    states = np.zeros((4, 6))
    np.testing.assert_array_equal(learner.scores(states), np.ones(4))
    assert learner.decide(states).all() and learner.update() == {"observed": 1.0}
    assert isinstance(learner, InitiationLearner)


def test_factory_names_errors_and_wrapping() -> None:
    policy = TabularPolicy(np.full(5, 0.5))
    with pytest.raises(InputError, match="random, binary, ivf, weighted"):
        make_learner("svm", "none", (6,))
    with pytest.raises(InputError, match="none, count, competence"):
        make_learner("ivf", "ucb", (6,), policy, action=DISCRETE)
    with pytest.raises(InputError, match="IVF"):
        make_learner("binary", "competence", (6,))
    with pytest.raises(InputError, match="policy"):
        make_learner("weighted", "none", (6,))
    with pytest.raises(InputError, match="optimism"):
        make_learner("random", "count", (6,))
    assert isinstance(make_learner("random", "none", (6,)), UniformInitiation)
    for name in LEARNER_NAMES[1:]:
        learner = make_learner(name, "count", (6,), policy, action=DISCRETE)
        assert isinstance(learner, Gestation) and isinstance(learner, InitiationLearner)
        bonus = learner.learner.bonus  # type: ignore[attr-defined]
        assert isinstance(bonus, CountBonus) and bonus.scale == COUNT_BONUS_SCALES[name]
    bare = make_learner(
        "ivf", "competence", (6,), policy, action=DISCRETE, cfg=LearnerConfig(gestation_period=0)
    )
    assert isinstance(bare, InitiationValueFunction) and isinstance(bare.bonus, CompetenceProgressBonus)
    weighted = make_learner(
        "weighted", "competence", (6,), policy, action=DISCRETE, cfg=LearnerConfig(gestation_period=0)
    )
    assert isinstance(weighted, WeightedClassifier)
    assert weighted.bonus is None and isinstance(weighted.weight_bonus, CompetenceProgressBonus)


@pytest.mark.parametrize(
    "make",
    [
        lambda: ClassifierConfig(examples="all"),  # type: ignore[arg-type]
        lambda: ClassifierConfig(threshold=1.5),
        lambda: IVFConfig(gamma=2.0),
        lambda: IVFConfig(min_updates=10, max_updates=5),
        lambda: IVFConfig(discrete_readout="mean"),  # type: ignore[arg-type]
        lambda: LearnerConfig(gestation_period=-1),
        lambda: ActionSpec(0),
        lambda: CountBonus(-1.0),
    ],
)
def test_configs_reject_bad_values(make: Any) -> None:
    with pytest.raises(InputError):
        make()


def test_bad_states_raise_input_error() -> None:
    classifier = BinaryClassifier((6,), SMALL_CLASSIFIER)
    with pytest.raises(InputError, match="shape"):
        classifier.scores(np.zeros((3, 5)))
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.full(5, 0.5)), SMALL_IVF)
    with pytest.raises(InputError, match="shape"):
        ivf.value(np.zeros((3, 5)))
    assert ivf.value(np.zeros((3, 6))).shape == (3,)


# ---------------------------------------------------------------- classifier behaviour


def test_classifier_keeps_the_last_trajectories_and_chosen_states() -> None:
    classifier = BinaryClassifier((6,), ClassifierConfig(max_negative_trajectories=3, examples="start"))
    failures = _trajectories([0.0] * 5, 5, seed=0)
    for t in failures:
        classifier.observe(t)
    assert len(classifier.negatives) == 3
    np.testing.assert_array_equal(classifier.negatives[0], failures[2].observations[:1])
    assert classifier.probability(np.zeros((2, 6))).tolist() == [0.0, 0.0]  # untrained, failures only
    only_successes = BinaryClassifier((6,), SMALL_CLASSIFIER)
    only_successes.observe(_trajectories([1.0] * 5, 1, seed=0)[0])
    assert only_successes.update() == {"classifier_trained": 0.0}
    assert only_successes.probability(np.zeros((2, 6))).tolist() == [1.0, 1.0]


def _one_state_trajectory(state: int, success: bool, n: int = 1) -> Trajectory:
    obs = np.tile(np.eye(6, dtype=np.float32)[state], (n, 1))
    flags = np.zeros(n, dtype=bool)
    flags[-1] = success
    return Trajectory(obs, np.zeros((n, 1), np.float32), flags.astype(np.float32), obs, flags, flags)


def test_classifier_skips_batches_of_one_class() -> None:
    # 1 positive example among 201: of the 7 batches of 32 per epoch, only the one holding it trains.
    classifier = BinaryClassifier((6,), ClassifierConfig(hidden=(8,), epochs=3))
    classifier.observe(_one_state_trajectory(0, success=True))
    classifier.observe(_one_state_trajectory(1, success=False, n=200))
    metrics = classifier.update()
    assert metrics["classifier_trained"] == 1.0 and metrics["classifier_skipped_batches"] == 18.0
    assert classifier._optimizer is not None  # three Adam steps: one per epoch
    assert classifier._optimizer.state_dict()["state"][0]["step"].item() == 3.0
    # No batch of both classes at all (fewer examples than two batches, split so): nothing is trained.
    lonely = BinaryClassifier((6,), ClassifierConfig(hidden=(8,), batch_size=1))
    lonely.observe(_one_state_trajectory(0, success=True))
    lonely.observe(_one_state_trajectory(1, success=False))
    assert lonely.update() == {"classifier_trained": 0.0, "classifier_skipped_batches": 2.0}
    assert lonely.net is None


@pytest.mark.parametrize("reinitialize", [True, False])
def test_refit_from_scratch_or_warm_start(reinitialize: bool) -> None:
    classifier = BinaryClassifier((6,), ClassifierConfig(hidden=(16,), reinitialize=reinitialize))
    for t in _trajectories([0.5] * 5, 30, seed=2):
        classifier.observe(t)
    assert classifier.update()["classifier_trained"] == 1.0
    assert classifier._optimizer is not None
    steps = classifier._optimizer.state_dict()["state"][0]["step"].item()
    rebuilt = copy.deepcopy(classifier)
    rebuilt.net = rebuilt._flat = None  # the network is built anew, not redrawn in place
    classifier.update()
    rebuilt.update()
    # From scratch, Adam starts again; the network redrawn in place is the one built anew with the same seed.
    assert rebuilt._optimizer is not None
    second = rebuilt._optimizer.state_dict()["state"][0]["step"].item()
    assert classifier._optimizer.state_dict()["state"][0]["step"].item() == second + (
        0 if reinitialize else steps
    )
    if reinitialize:
        assert rebuilt.net is not None and classifier.net is not None
        for p, q in zip(classifier.net.parameters(), rebuilt.net.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_binary_classifier_learns_a_fixed_policy_initiation_set() -> None:
    # With a fixed policy the classifier is sound: states 3, 4 succeed, 0, 1 fail.
    p = [0.0, 0.0, 0.0, 1.0, 1.0]
    classifier = BinaryClassifier((6,), ClassifierConfig(hidden=(32,), epochs=20, examples="start"))
    mdp = ChainMDP(6, 18)
    rng = np.random.default_rng(0)
    for s in [0, 1, 3, 4] * 10:
        classifier.observe(mdp.rollout(s, np.array(p), rng))
    classifier.update()
    np.testing.assert_array_equal(
        classifier.decide(mdp.observe(np.array([0, 1, 3, 4]))), [False, False, True, True]
    )


# ---------------------------------------------------------------- the IVF on known problems


def _fit_ivf(ivf: InitiationValueFunction, trajectories: list[Trajectory], rounds: int) -> None:
    for t in trajectories:
        ivf.observe(t)
    for _ in range(rounds):
        ivf.update()


def test_ivf_converges_to_success_probabilities_of_a_stochastic_policy() -> None:
    p = np.array([0.6, 0.5, 0.8, 0.7])
    truth = success_probability(p)
    cfg = IVFConfig(hidden=(32, 32), lr=1e-3, batch_size=64, min_updates=500, max_updates=500)
    ivf = InitiationValueFunction((5,), DISCRETE, TabularPolicy(p, seed=1), cfg, seed=0)
    mdp = ChainMDP(5, horizon=40)
    rng = np.random.default_rng(0)
    _fit_ivf(ivf, [mdp.rollout(int(rng.integers(4)), p, rng) for _ in range(300)], rounds=5)
    # The readout samples a ~ π(s); its average over many draws is V(s) = Σ_a π(a|s) Q(s, a).
    values = ivf.value(mdp.observe(np.repeat(np.arange(4), 500))).reshape(4, 500).mean(axis=1)
    np.testing.assert_allclose(values, truth, atol=0.05)


def test_continuous_ivf_converges_for_a_deterministic_policy() -> None:
    p = np.array([0.3, 0.9, 0.6, 0.8])
    truth = success_probability(p)
    cfg = IVFConfig(hidden=(32, 32), lr=1e-3, batch_size=64, min_updates=500, max_updates=500, n_critics=2)
    ivf = InitiationValueFunction((5,), ActionSpec(1), TabularPolicy(p, continuous=True), cfg, seed=0)
    mdp = ChainMDP(5, horizon=40)
    rng = np.random.default_rng(1)
    _fit_ivf(ivf, [mdp.rollout(int(rng.integers(4)), p, rng, continuous=True) for _ in range(500)], rounds=5)
    np.testing.assert_allclose(ivf.value(mdp.observe(np.arange(4))), truth, atol=0.05)


def test_ivf_values_are_success_probabilities_within_the_horizon_when_time_outs_are_terminal() -> None:
    # Start 3's corridor is longer than the horizon: even its "good" branch times out, so its truth is 0.
    mdp = CorridorMDP(p_goal=np.array([0.9, 0.5, 0.2, 0.7]), lengths=np.array([3, 5, 4, 10]), horizon=8)
    rng = np.random.default_rng(0)
    trajectories = [mdp.rollout(int(rng.integers(4)), rng) for _ in range(400)]
    assert not any(t.terminals[-1] for t in trajectories if not t.success)  # the time-outs are not terminal
    values = {}
    for timeout_terminal in (True, False):
        cfg = IVFConfig(
            hidden=(32, 32),
            lr=1e-3,
            batch_size=64,
            min_updates=400,
            max_updates=400,
            timeout_terminal=timeout_terminal,
        )
        policy = lambda obs: torch.zeros((len(obs), 1))  # noqa: E731 (the action has no effect)
        ivf = InitiationValueFunction((mdp.n_states,), ActionSpec(1), policy, cfg, seed=0)
        _fit_ivf(ivf, trajectories, rounds=8)
        values[timeout_terminal] = ivf.value(np.eye(mdp.n_states, dtype=np.float32)[:4])
    np.testing.assert_allclose(values[True], mdp.success_probability(), atol=0.1)
    # Bootstrapping through the time-outs with gamma 1 reads the never-trained state after each one instead.
    assert np.abs(values[False] - mdp.success_probability()).max() > 0.1


def test_ivf_update_schedule_follows_its_settings() -> None:
    cfg = IVFConfig(hidden=(8,), learning_starts=20, updates_per_transition=0.5, min_updates=3, max_updates=7)
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.full(5, 1.0)), cfg)
    short = _trajectories([1.0] * 5, 1, seed=0)[0]
    ivf.observe(short)
    assert len(ivf.replay) == len(short) <= 20 and ivf.n_updates_due() == 0
    assert ivf.update() == {"ivf_updates": 0.0} and ivf.pending == 0
    for t in _trajectories([0.5] * 5, 10, seed=1):
        ivf.observe(t)
    due = ivf.n_updates_due()
    assert due == min(7, max(3, int(np.ceil(ivf.pending * 0.5))))
    ivf.update()
    assert ivf.n_updates == due


def test_ivf_relabels_with_the_cumulant_and_reads_max_or_policy() -> None:
    cfg = IVFConfig(hidden=(8,), discrete_readout="max")
    policy = TabularPolicy(np.full(5, 0.0))
    ivf = InitiationValueFunction((6,), DISCRETE, policy, cfg)
    trajectory = _trajectories([1.0] * 5, 1, seed=3)[0]
    ivf.observe(trajectory)
    batch = ivf.replay.storage.gather(np.arange(len(trajectory)))
    np.testing.assert_array_equal(batch.rewards.numpy(), trajectory.successes.astype(np.float32))
    assert batch.terminals.numpy()[-1] == 1.0
    states = ChainMDP(6, 18).observe(np.arange(5))
    with torch.no_grad():
        q = torch.sigmoid(ivf.q(torch.from_numpy(states)))[0]
    np.testing.assert_allclose(ivf.value(states), q.max(dim=1).values.numpy(), rtol=1e-6)
    on_policy = InitiationValueFunction((6,), DISCRETE, policy, IVFConfig(hidden=(8,)))
    on_policy.q.load_state_dict(ivf.q.state_dict())
    np.testing.assert_allclose(on_policy.value(states), q[:, 0].numpy(), rtol=1e-6)  # π always picks "left"


# ---------------------------------------------------------------- the initiation set grows with the policy


def _growth_run(name: str, optimism: str) -> tuple[list[int], list[int], float]:
    """Algorithm 1 on an 8-state chain whose policy starts competent only at the two states next to the subgoal."""
    mdp = ChainMDP(8, horizon=24)
    policy = PracticePolicy(np.array([0.1] * 5 + [0.9] * 2), step=0.005, p_max=0.9, seed=0)
    cfg = LearnerConfig(
        classifier=SMALL_CLASSIFIER,
        ivf=IVFConfig(hidden=(32, 32), lr=1e-3, learning_starts=32, max_updates=64),
    )
    learner = make_learner(name, optimism, (8,), policy, action=DISCRETE, seed=0, cfg=cfg)
    records = accuracy_experiment(learner, policy, mdp, rounds=80, seed=0)
    learned = [r.learned_size for r in records]
    true = [r.true_size for r in records]
    return learned, true, float(np.mean([r.accuracy for r in records[-10:]]))


@pytest.mark.parametrize("name", ["ivf", "weighted"])
def test_ivf_and_weighted_initiation_sets_grow_with_the_policy(name: str) -> None:
    # With the competence-progress bonus, as the paper's accuracy experiments (Sec. 4.1).
    learned, true, accuracy = _growth_run(name, "competence")
    assert true[0] == 2 and np.mean(true[-10:]) >= 6  # the policy improved where it was admitted...
    assert (
        min(learned[5:20]) < 6 <= np.mean(learned[-10:])
    )  # ...the learned set, small after gestation, grew...
    assert accuracy >= 0.9  # ...and follows the truth


def test_binary_initiation_set_stays_small() -> None:
    learned, true, accuracy = _growth_run("binary", "none")
    assert np.mean(learned[-10:]) <= 3.5
    assert np.mean(true[-10:]) > np.mean(learned[-10:]) + 1 and accuracy < 0.8  # stale, pessimistic labels


# ---------------------------------------------------------------- exact resume


@pytest.mark.parametrize(
    ("name", "optimism"),
    [("random", "none"), ("binary", "count"), ("ivf", "competence"), ("weighted", "count")],
)
def test_state_dict_round_trip_and_resume_are_exact(name: str, optimism: str) -> None:
    cfg = LearnerConfig(
        classifier=ClassifierConfig(hidden=(16,)),
        ivf=IVFConfig(hidden=(16,), learning_starts=8),
        gestation_period=2,
    )
    policy = TabularPolicy(np.array([0.0, 1.0, 1.0, 1.0, 1.0]))  # deterministic: no policy state to restore

    def build(seed: int) -> InitiationLearner:
        return make_learner(name, optimism, (6,), policy, action=DISCRETE, seed=seed, cfg=cfg)

    mdp = ChainMDP(6, 18)
    rng = np.random.default_rng(0)
    trajectories = [mdp.rollout(s, policy.p_right, rng) for s in [0, 1, 2, 3, 4, 0, 2, 1, 3, 0]]
    states, starts = mdp.observe(np.arange(5)), np.arange(5)

    original = build(seed=0)
    for t in trajectories[:6]:
        original.observe(t)
    original.update()
    snapshot = copy.deepcopy(original.state_dict())
    scores_at_snapshot = original.scores(states, starts=starts)

    def continue_run(learner: InitiationLearner) -> tuple[dict[str, float], np.ndarray]:
        for t in trajectories[6:]:
            learner.observe(t)
        return learner.update(), learner.scores(states, starts=starts)

    first = continue_run(original)
    resumed = build(seed=123)
    resumed.load_state_dict(snapshot)
    np.testing.assert_array_equal(resumed.scores(states, starts=starts), scores_at_snapshot)
    second = continue_run(resumed)
    assert first[0] == second[0]
    np.testing.assert_array_equal(first[1], second[1])


def test_weighted_classifier_can_share_an_ivf_it_does_not_own() -> None:
    p = [0.0, 1.0, 1.0, 1.0, 1.0]
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.array(p)), SMALL_IVF)
    learner = WeightedClassifier((6,), ivf, ClassifierConfig(hidden=(16,), batch_size=4), owns_ivf=False)
    for t in _trajectories(p, 10, seed=0):
        learner.observe(t)
    assert len(ivf.replay) == 0 and len(learner.positives) + len(learner.negatives) == 10
    assert learner.positives and learner.negatives
    metrics = learner.update()
    assert "ivf_updates" not in metrics and ivf.n_updates == 0 and metrics["classifier_trained"] == 1.0
    state = learner.state_dict()
    assert state["ivf"] is None
    with pytest.raises(InputError, match="owns the IVF"):
        WeightedClassifier((6,), ivf, SMALL_CLASSIFIER).load_state_dict(state)


def test_factory_builds_option_learners_on_a_shared_ivf() -> None:
    p = [0.0, 1.0, 1.0, 1.0, 1.0]
    ivf = InitiationValueFunction((6,), DISCRETE, TabularPolicy(np.array(p)), SMALL_IVF)
    cfg = LearnerConfig(classifier=SMALL_CLASSIFIER, gestation_period=0)
    view = make_learner("ivf", "competence", (6,), cfg=cfg, shared_ivf=ivf)
    assert isinstance(view, SharedIVF) and isinstance(ivf.bonus, CompetenceProgressBonus)
    states = np.eye(6, dtype=np.float32)
    np.testing.assert_array_equal(view.scores(states), ivf.scores(states))
    for t in _trajectories(p, 4, seed=0):
        view.observe(t)
    assert len(ivf.replay) == 0 and view.update() == {} and view.state_dict() == {}

    def halves(x: Any) -> Any:
        return np.full(len(x), 0.5)

    weighted = make_learner("weighted", "none", (6,), cfg=cfg, shared_ivf=ivf, values=halves)
    assert isinstance(weighted, WeightedClassifier) and not weighted.owns_ivf and weighted.ivf is ivf
    np.testing.assert_array_equal(weighted.example_weights(states, np.ones(6, dtype=bool)), 0.5)
    with pytest.raises(InputError, match="no per-option count bonus"):
        make_learner("ivf", "count", (6,), cfg=cfg, shared_ivf=ivf)
    with pytest.raises(InputError, match="or shared_ivf"):
        make_learner("weighted", "none", (6,), cfg=cfg)


# ---------------------------------------------------------------- images with stacked goals (as the hrl experiments use them)


def test_image_goal_stacked_ivf_and_weighted_classifier_smoke() -> None:
    # As in the accuracy experiments: the goal image is stacked onto the state's frames, one IVF reads it all and
    # the option's classifier sees the last frame of the state only.
    obs_shape = (3, 84, 84)  # two frames, then the goal
    cnn = EncoderConfig(kind="cnn", cnn_layers=((8, 8, 4), (16, 4, 2)), cnn_features=32)
    ivf_cfg = IVFConfig(hidden=(16,), encoder=cnn, batch_size=4, learning_starts=0, max_updates=3)

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return torch.zeros(obs.shape[0], dtype=torch.long)

    ivf = InitiationValueFunction(
        obs_shape, ActionSpec(3, discrete=True), policy, ivf_cfg, obs_dtype=np.uint8
    )
    clf_cfg = ClassifierConfig(
        hidden=(16,),
        batch_size=4,
        encoder=EncoderConfig(kind="cnn", cnn_layers=((8, 8, 4),), cnn_features=16),
    )
    learner = WeightedClassifier(obs_shape, ivf, clf_cfg, view=lambda x: x[:, 1:2])
    rng = np.random.default_rng(0)
    goal = rng.integers(0, 255, (1, 84, 84), dtype=np.uint8)
    for success in (True, False):
        frames = rng.integers(0, 255, (6, 2, 84, 84), dtype=np.uint8)
        inputs = np.concatenate([frames, np.broadcast_to(goal, (6, *goal.shape))], axis=1)
        hits = np.zeros(5, dtype=bool)
        hits[-1] = success
        learner.observe(
            Trajectory(inputs[:-1], rng.integers(0, 3, 5), hits.astype(np.float32), inputs[1:], hits, hits)
        )
    metrics = learner.update()
    assert metrics["ivf_updates"] == 3.0 and metrics["classifier_trained"] == 1.0
    assert ivf.value(inputs[:3]).shape == (3,)
    p = learner.probability(inputs[:3])
    assert p.shape == (3,) and np.all((p >= 0) & (p <= 1))


@pytest.mark.parametrize(("name", "optimism"), [("binary", "count"), ("ivf", "count"), ("weighted", "count")])
def test_scores_are_probability_plus_bonus_and_gestation_forwards_probability(
    name: str, optimism: str
) -> None:
    cfg = LearnerConfig(
        classifier=ClassifierConfig(hidden=(16,)),
        ivf=IVFConfig(hidden=(16,), learning_starts=8),
        gestation_period=2,
    )
    policy = TabularPolicy(np.array([0.0, 1.0, 1.0, 1.0, 1.0]))
    learner = make_learner(name, optimism, (6,), policy, action=DISCRETE, seed=0, cfg=cfg)
    mdp = ChainMDP(6, 18)
    rng = np.random.default_rng(0)
    states, starts = mdp.observe(np.arange(5)), np.arange(5)
    # While gestating every state is admitted with score 1, but the probability is the learner's own estimate.
    assert isinstance(learner, Gestation) and learner.gestating
    np.testing.assert_array_equal(learner.scores(states, starts=starts), np.ones(5))
    np.testing.assert_array_equal(learner.probability(states), learner.learner.probability(states))
    for s in [0, 1, 2, 3, 4, 0, 2, 1, 3, 0]:
        learner.observe(mdp.rollout(s, policy.p_right, rng))
    learner.update()
    assert isinstance(learner, Gestation) and not learner.gestating
    inner = learner.learner
    p = learner.probability(states)
    np.testing.assert_array_equal(p, inner.probability(states))
    assert np.all((p >= 0) & (p <= 1))
    # Table 3 scales, c / sqrt(N + 1) with N the executions from each start: 3, 2, 2, 2, 1.
    expected_bonus = COUNT_BONUS_SCALES[name] / np.sqrt(np.array([3, 2, 2, 2, 1]) + 1.0)
    np.testing.assert_allclose(learner.scores(states, starts=starts) - p, expected_bonus, rtol=1e-6)
