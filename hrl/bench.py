"""``python -m hrl bench``: env steps/s and learner updates/s per domain and observation mode, each update
beside its floor.

First the floor's rate: this machine's best rate for one large float32 matrix product, measured on one thread
and on every core (:func:`matmul_rate`). Then per domain and observation mode: env steps, option rollouts under
a uniformly random policy (batched as the runner does); and the learners' gradient steps on replay filled with
random transitions of the domain's input shape: the shared Rainbow policy, the IVF (batch 32) and the
classifier's refits (the paper's 10 + 10 kept trajectories, rebuilt and trained one epoch at batch 32 each time;
steps/s over whole refits, of one classifier alone and of the domain's options together as the runner refits
them), each through its hand-written passes where they apply (vector inputs) with its autograd step, the
reference, measured beside them in the same run. Then the DSC's goal-conditioned TD3 on the ant's sizes
(batch 256). Each figure is measured for about ``seconds`` of wall time on one torch thread, after
one untimed warm-up call. Wall time: on a shared machine the figures fall with the load. So each update's
ratio to its floor is also given by CPU time, the process's CPU seconds per step against one thread's product
rate per CPU second (:func:`matmul_cpu_rate`), which other processes on the machine change far less.

Each learner's line gives its FLOPs per update, the matrix products and convolutions alone counted from the
networks' shapes (:mod:`hrl.flops`, TD3's by :func:`grasp_affordance.bench.td3.td3_update_flops`; a trained
pass costs about 3× its forward), and the ratio of its time per update to the floor, those FLOPs at the
product rate. Small products run below the large-product rate, so a ratio of 1 cannot be reached; it is a
floor, not an estimate. Beside it, each line gives the ratio of the step's products alone: one step's products
replayed at their own shapes and layouts (:mod:`grasp_affordance.bench.products`), so the step's time splits
into what its products cost here and what the rest of the step adds.

Montezuma's pixel replay: bytes per row of real option executions (random policy, hindsight copies
included) stored whole and with each frame once.

Then whole Algorithm 1 sweeps: the first ``sweeps`` symbolic FourRooms sweeps with the defaults (weighted
initiation, the paper's one Rainbow update per 4 transitions with no cap), for each Rainbow width in
``sweep_widths``, in wall seconds, each beside the floor its Rainbow updates put on it
(:func:`hrl.flops.rainbow_step_flops` at the product rate).

The ant maze adds four rows: ``AntMazeTask.step`` under uniformly random torques and MuJoCo alone
(``mj_step`` × frame skip on the same model and data), both in task steps of 0.1 s simulated time; the DSC
learners' gradient steps (the UVFA TD3 on ``s ⊕ g``, batch 256, and the twin goal-conditioned IVF, batch 32);
and whole DSC episodes (weighted initiation, 200 steps each, learning on), in env steps/s, which is where a
run's time goes, under both TD3 schedules (two updates per env step, the authors', and one, Table 2's) taking
turns, with their ratio.

``--json`` prints the figures (:func:`run_benchmarks`'s ``record``) as one JSON object on the last line.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, replace
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.bench.products import products_rate
from grasp_affordance.bench.td3 import matmul_cpu_rate, matmul_rate, td3_update_flops, work_rate, work_rates
from grasp_affordance.errors import InputError
from grasp_affordance.initiation import ActionSpec, BinaryClassifier, InitiationValueFunction, refit_together
from grasp_affordance.learning.networks import EncoderConfig, set_torch_threads
from hrl.accuracy.config import encoders_for, paper_initiation
from hrl.accuracy.experiment import classifier_view
from hrl.domain import OptionDomain
from hrl.flops import classifier_step_flops, ivf_step_flops, rainbow_step_flops
from hrl.rainbow.agent import Rainbow, RainbowConfig


def _env_rate(domain: OptionDomain, seconds: float, batch: int) -> float:
    rng = np.random.default_rng(0)
    starts = rng.integers(0, domain.n_starts, batch)
    options = rng.integers(0, domain.n_options, batch)

    def act(states: NDArray[Any], goals: NDArray[Any]) -> NDArray[np.int64]:
        return rng.integers(0, domain.n_actions, len(states))

    return work_rate(lambda: sum(len(r) for r in domain.rollout(starts, options, act, rng)), seconds)


def _fill(
    buffer_add: Callable[..., Any], shape: tuple[int, ...], dtype: type[np.generic], n_actions: int
) -> None:
    rng = np.random.default_rng(0)
    n = 2048
    obs = (rng.random((n, *shape)) * (255 if dtype == np.uint8 else 1)).astype(dtype)
    actions, rewards = rng.integers(0, n_actions, n), rng.random(n).astype(np.float32)
    buffer_add(obs, actions, rewards, obs[::-1].copy(), np.zeros(n, np.float32))


@dataclass(frozen=True)
class ProductRate:
    """The floor's rate: this machine's large float32 matrix products, measured in the same run."""

    flops_per_s: float
    """The best rate per wall second, on one thread or on every core (:func:`matmul_rate`)."""
    threads: int
    """The torch threads that gave :attr:`flops_per_s`."""
    flops_per_cpu_s: float
    """One thread's rate per second of its CPU time (:func:`matmul_cpu_rate`): the floor of a one-thread step
    timed by CPU time, which holds on a machine other processes share."""


@dataclass(frozen=True)
class UpdateRate:
    """Gradient steps of one learner on one input shape."""

    updates_per_s: float
    """Steps per wall second, replay sampling and the learner's bookkeeping included."""
    updates_per_cpu_s: float
    """Steps per second of this process's CPU time."""
    flops_per_update: float
    """FLOPs of one step's matrix products and convolutions, counted from the networks' shapes."""
    products_per_s: float
    """Steps per second if a step ran only its products (:func:`~grasp_affordance.bench.products.products_rate`:
    one step's products replayed at their shapes and layouts)."""

    def floor_ratio(self, peak: ProductRate) -> float:
        """Time per step over its floor, ``flops_per_update`` at the wall-clock product rate."""
        return peak.flops_per_s / (self.updates_per_s * self.flops_per_update)

    def cpu_floor_ratio(self, peak: ProductRate) -> float:
        """CPU time per step over its floor at one thread's product rate per CPU second."""
        return peak.flops_per_cpu_s / (self.updates_per_cpu_s * self.flops_per_update)

    def products_ratio(self, peak: ProductRate) -> float:
        """Time of a step's products alone over the floor: above 1 by what its small products lose."""
        return peak.flops_per_s / (self.products_per_s * self.flops_per_update)

    def as_dict(self, peak: ProductRate) -> dict[str, float]:
        """The figures and the three ratios at ``peak`` (for JSON)."""
        return {
            **asdict(self),
            "floor_ratio": self.floor_ratio(peak),
            "cpu_floor_ratio": self.cpu_floor_ratio(peak),
            "products_floor_ratio": self.products_ratio(peak),
        }

    def text(self, peak: ProductRate) -> str:
        """``updates/s, MFLOP per update, ratio to the floor, the products' own and by CPU time`` on one line."""
        return (
            f"{self.updates_per_s:8.1f} updates/s {self.flops_per_update / 1e6:8.2f} MFLOP/update "
            f"{self.floor_ratio(peak):6.1f}x floor (products alone {self.products_ratio(peak):.1f}x; "
            f"by CPU time {self.cpu_floor_ratio(peak):.1f}x)"
        )


def _measured(work: Callable[[], int], seconds: float, flops: Callable[[], float]) -> UpdateRate:
    """``work``'s steps/s, then its products' replayed alone; ``flops()`` is read after the first (a classifier
    has its network only once it has refit)."""
    steps = work_rates(work, seconds)
    return UpdateRate(steps.per_s, steps.per_cpu_s, flops(), products_rate(work, seconds))


CLASSIFIER_EXAMPLES = (10, 48)
"""Kept trajectories per class and states per trajectory of the timed classifier refits: the paper's 10 + 10
trajectories, 960 examples, 30 batches of 32 (every one holding both classes, so none is skipped)."""


Implementation = Literal["passes", "autograd"]
"""A learner's gradient steps through its hand-written passes or through autograd (the reference)."""


def _steps(step: Callable[[], object]) -> Callable[[], int]:
    """``step`` as :func:`work_rate`'s unit of work: one gradient step per call."""

    def one() -> int:
        step()
        return 1

    return one


def _rainbow_rate(
    domain: OptionDomain, shape: tuple[int, ...], seconds: float, implementation: Implementation
) -> tuple[Rainbow, UpdateRate]:
    """Rainbow's gradient steps on replay of ``shape``, and the agent (whose greedy policy the IVF evaluates)."""
    agent = Rainbow(
        shape,
        domain.n_actions,
        RainbowConfig(learning_starts=0, buffer_size=4096, implementation=implementation),
        input_dtype=domain.state_dtype,
    )
    _fill(agent.replay.add_batch, shape, domain.state_dtype, domain.n_actions)
    return agent, _measured(_steps(agent._step), seconds, lambda: rainbow_step_flops(agent))


def _ivf_rate(
    domain: OptionDomain,
    shape: tuple[int, ...],
    agent: Rainbow,
    seconds: float,
    implementation: Implementation,
) -> tuple[bool, UpdateRate]:
    """The IVF's gradient steps (batch 32) evaluating ``agent``'s greedy policy, and whether its passes apply."""
    initiation = encoders_for(paper_initiation(), len(shape) == 3)
    ivf = InitiationValueFunction(
        shape,
        ActionSpec(domain.n_actions, discrete=True),
        agent.greedy,
        initiation.ivf,
        obs_dtype=domain.state_dtype,
        implementation=implementation,
    )
    _fill(ivf.replay.add_batch, shape, domain.state_dtype, domain.n_actions)
    rate = _measured(_steps(ivf._step), seconds, lambda: ivf_step_flops(ivf, agent.online))
    return ivf._passes is not None, rate


def _classifier_rate(
    domain: OptionDomain,
    shape: tuple[int, ...],
    seconds: float,
    implementation: Implementation,
    options: int = 1,
) -> tuple[bool, UpdateRate]:
    """Steps/s over whole classifier refits (:data:`CLASSIFIER_EXAMPLES`, the network rebuilt each time as the
    paper's runs do), and whether its passes apply; with ``options`` > 1 that many classifiers refit together
    (:func:`~grasp_affordance.initiation.refit_together`), as the accuracy runner refits the options'."""
    cfg = encoders_for(paper_initiation(), len(shape) == 3).classifier
    view = classifier_view(domain.state_shape)
    classifiers = [
        BinaryClassifier(shape, cfg, seed=o, view=view, implementation=implementation) for o in range(options)
    ]
    rng = np.random.default_rng(0)
    per_class, length = CLASSIFIER_EXAMPLES
    scale = 255 if domain.state_dtype == np.uint8 else 1
    for classifier in classifiers:
        for examples in (classifier.positives, classifier.negatives):
            examples.extend(
                (rng.random((length, *shape)) * scale).astype(domain.state_dtype) for _ in range(per_class)
            )
    batches = -(-2 * per_class * length // cfg.batch_size) * cfg.epochs

    def classifier_steps() -> int:
        metrics = refit_together(classifiers)  # one classifier alone trains as its own update does
        return sum(batches - int(m["classifier_skipped_batches"]) for m in metrics)

    seen = torch.from_numpy(view(np.zeros((1, *shape), dtype=np.float32)))
    rate = _measured(classifier_steps, seconds, lambda: classifier_step_flops(classifiers[0], seen))
    return classifiers[0]._layers is not None, rate


def _update_rates(domain: OptionDomain, seconds: float) -> dict[str, UpdateRate]:
    """Gradient steps/s and FLOPs per step, on replay of the domain's input shape, of Rainbow (``rainbow``), of
    the IVF (``ivf``, batch 32, evaluating Rainbow's greedy policy) and of the classifier's refits
    (``classifier``), each in its default implementation; where a learner's hand-written passes apply, its
    autograd reference beside it in the same run (``rainbow_autograd``, ``ivf_autograd``,
    ``classifier_autograd``), and for the classifier the domain's options refitting together
    (``classifier_joint``)."""
    shape = (domain.state_shape[0] + domain.goal_shape[0], *domain.state_shape[1:])
    rates: dict[str, UpdateRate] = {}
    agent, rates["rainbow"] = _rainbow_rate(domain, shape, seconds, "passes")
    if agent._passes is not None:
        rates["rainbow_autograd"] = _rainbow_rate(domain, shape, seconds, "autograd")[1]
    passes, rates["ivf"] = _ivf_rate(domain, shape, agent, seconds, "passes")
    if passes:
        rates["ivf_autograd"] = _ivf_rate(domain, shape, agent, seconds, "autograd")[1]
    passes, rates["classifier"] = _classifier_rate(domain, shape, seconds, "passes")
    if passes:
        rates["classifier_autograd"] = _classifier_rate(domain, shape, seconds, "autograd")[1]
        joint = _classifier_rate(domain, shape, seconds, "passes", domain.n_options)[1]
        rates["classifier_joint"] = joint
    return rates


def _td3_rate(seconds: float) -> UpdateRate:
    """Updates/s and FLOPs per update of the DSC's goal-conditioned TD3 (the ant's ``s ⊕ g``, its actions,
    batch 256, :func:`hrl.dsc.config.dsc_td3`) on replay filled with random transitions."""
    from grasp_affordance.learning.td3 import TD3
    from hrl.antmaze.task import ANT_ACTION_DIM, ANT_STATE_DIM
    from hrl.dsc.config import dsc_td3

    cfg = replace(dsc_td3(), buffer_size=4096)
    agent = TD3(ANT_STATE_DIM + 2, ANT_ACTION_DIM, cfg)
    replay = agent.make_replay()
    rng = np.random.default_rng(0)
    n = cfg.buffer_size
    obs = rng.normal(size=(n, agent.obs_dim)).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, agent.act_dim)).astype(np.float32)
    replay.add_batch(obs, actions, -np.ones(n, np.float32), obs[::-1].copy(), np.zeros(n, np.float32))
    steps = _steps(lambda: agent.update(replay.sample(cfg.batch_size, rng)))
    return _measured(steps, seconds, lambda: td3_update_flops(agent, cfg.batch_size))


def _replay_row(domain: OptionDomain, n_rollouts: int) -> str:
    """Replay bytes per row on ``n_rollouts`` random-policy option executions (each stored with its hindsight
    copy, as the accuracy runs store them): rows kept whole against frames kept once."""
    from grasp_affordance.learning.frame_replay import FrameReplayBuffer
    from grasp_affordance.learning.replay import ReplayBuffer
    from hrl.accuracy.relabel import hindsight_trajectory, option_trajectory

    rng = np.random.default_rng(0)
    goals = domain.option_goals()
    starts = rng.integers(0, domain.n_starts, n_rollouts)
    options = rng.integers(0, domain.n_options, n_rollouts)
    trajectories = []
    for r in domain.rollout(starts, options, lambda s, g: rng.integers(0, domain.n_actions, len(s)), rng):
        trajectories += [option_trajectory(r, goals[r.option]), hindsight_trajectory(domain, r)]
    stored = [t for t in trajectories if t is not None and len(t)]
    n_rows = sum(len(t) for t in stored)
    shape = stored[0].observations.shape[1:]
    whole = ReplayBuffer(n_rows, shape, (), domain.state_dtype, np.int64)
    frames = FrameReplayBuffer(n_rows, shape, (), 2 * shape[0] * n_rows, domain.state_dtype, np.int64)
    start = time.perf_counter()
    for t in stored:
        frames.add_trajectory(t)
    frame_seconds = time.perf_counter() - start
    for t in stored:
        whole.add_trajectory(t)
    whole_b = 2 * np.prod(shape) * np.dtype(domain.state_dtype).itemsize
    frame_b = (frames.frames_held * np.prod(shape[1:]) * np.dtype(domain.state_dtype).itemsize) / n_rows
    frame_b += 2 * shape[0] * 8  # the frame ids of s and s'
    return (
        f"{'montezuma replay':20s} {n_rows} rows of {n_rollouts} executions + hindsight: whole rows "
        f"{whole_b / 1e3:.1f} kB/row, frames once {frame_b / 1e3:.2f} kB/row ({whole_b / frame_b:.1f}x less, "
        f"{frames.frames_held / n_rows:.2f} frames/row); frame adds {1e6 * frame_seconds / n_rows:.0f} us/row"
    )


def _sweep_rows(
    n_sweeps: int, widths: tuple[int, ...], peak: float, record: list[dict[str, float]], start_stride: int = 1
) -> Iterator[str]:
    """Wall seconds of the first ``n_sweeps`` symbolic FourRooms sweeps with the defaults (weighted initiation,
    no cap on the policy's updates), for each Rainbow width: one line per sweep, with the floor of its Rainbow
    updates' matrix products at the product rate ``peak`` [FLOP/s]. Each sweep's figures are appended to
    ``record``; ``start_stride`` thins the starts (tests)."""
    from hrl.accuracy.config import AccuracyConfig
    from hrl.accuracy.experiment import AccuracyExperiment
    from hrl.fourrooms.domain import FourRoomsConfig

    for width in widths:
        rainbow = RainbowConfig(hidden=width, encoder=EncoderConfig(kind="mlp", hidden=(width,)))
        fourrooms = FourRoomsConfig(obs="symbolic", start_stride=start_stride)
        cfg = AccuracyConfig(env="fourrooms", method="weighted", rainbow=rainbow, fourrooms=fourrooms)
        experiment = AccuracyExperiment(cfg)
        assert isinstance(experiment.agent, Rainbow)
        flops = rainbow_step_flops(experiment.agent)
        for sweep in range(1, n_sweeps + 1):
            start = time.perf_counter()
            row = experiment.episode()
            seconds = time.perf_counter() - start
            updates = row["policy_updates"]
            floor = updates * flops / peak
            record.append(
                dict(width=width, sweep=sweep, seconds=seconds, rainbow_updates=updates, floor_seconds=floor)
            )
            yield (
                f"{'fourrooms sweep':20s} width {width:4d} sweep {sweep}: {seconds:6.1f} s "
                f"(rollouts {row['rollout_seconds']:.1f} s, {updates:.0f} rainbow updates, "
                f"{row.get('ivf_updates', 0.0):.0f} ivf updates, {row['executed']:.0f} executions); "
                f"floor {floor:.1f} s: the updates' matrix products alone, {flops / 1e6:.1f} MFLOP each"
            )


def _antmaze_rows(seconds: float) -> Iterator[str]:
    """One line each for ``AntMazeTask.step`` and for its physics alone, in task steps/s."""
    import mujoco

    from hrl.antmaze.task import AntMazeTask

    task = AntMazeTask()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (500, task.action_dim))  # drawn up front: the timing is the simulator's
    frame_skip = task.config.frame_skip

    def task_steps() -> int:
        task.reset(rng)  # a fresh episode per chunk keeps the ant near the states training sees
        for a in actions:
            task.step(a)
        return len(actions)

    # The same torques the task applies: its actions scaled onto the motors' control range (D4RL's ±30 N·m).
    low, high = task.model.actuator_ctrlrange.T
    torques = (high + low) / 2 + (high - low) / 2 * actions

    def physics_steps() -> int:
        task.reset(rng)
        model, data = task.model, task.data
        for ctrl in torques:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, nstep=frame_skip)
        return len(actions)

    rows = (
        ("antmaze task", task_steps, f"AntMazeTask.step, random torques, {task.dt:g} s/step"),
        ("antmaze physics", physics_steps, f"mj_step x {frame_skip} alone, same model"),
    )
    try:
        for name, work, what in rows:
            wall, cpu = time.perf_counter(), time.process_time()
            steps = work_rate(work, seconds)
            share = (time.process_time() - cpu) / (time.perf_counter() - wall)
            yield f"{name:20s} env {steps:9.0f} steps/s ({what})   cpu share {share:.2f}"
    finally:
        task.close()
    yield _dsc_learner_row(seconds)
    yield _dsc_loop_row(seconds)


def _dsc_learner_row(seconds: float) -> str:
    """Gradient steps/s of the DSC learners on replay filled with random ant transitions."""
    from hrl.antmaze.task import ANT_ACTION_DIM, ANT_STATE_DIM
    from hrl.dsc.chain import SkillChain
    from hrl.dsc.config import DSCConfig

    chain = SkillChain(DSCConfig(initiation="ivf"), ANT_STATE_DIM, ANT_ACTION_DIM, np.zeros(2), seed=0)
    rng = np.random.default_rng(0)
    n, dim = 4096, ANT_STATE_DIM + 2
    obs = rng.normal(size=(n, dim)).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, ANT_ACTION_DIM)).astype(np.float32)
    chain.replay.add_batch(obs, actions, -np.ones(n, np.float32), obs[::-1].copy(), np.zeros(n, np.float32))
    ivf = chain.ivf
    assert ivf is not None
    ivf.replay.add_batch(obs, actions, np.zeros(n, np.float32), obs[::-1].copy(), np.zeros(n, np.float32))
    td3_steps = _steps(lambda: chain.td3.update(chain.replay.sample(chain.cfg.td3.batch_size, rng)))
    td3, value = work_rate(td3_steps, seconds), work_rate(_steps(ivf._step), seconds)
    return f"{'antmaze dsc learners':20s} td3 {td3:6.1f} updates/s (batch 256)   ivf {value:6.1f} updates/s (batch 32)"


def _dsc_loop_row(seconds: float) -> str:
    """Env steps/s of whole DSC episodes (200 steps each) once the TD3 has started learning, under each TD3
    schedule: two updates per env step (one per stored transition, the authors' code) and one (the paper's
    Table 2). The schedules take turns an episode at a time, so that load on the machine falls on both."""
    from hrl.dsc.config import TD3_SCHEDULES, DSCConfig, TD3Schedule
    from hrl.dsc.runner import DSCExperiment

    experiments = {
        schedule: DSCExperiment(
            DSCConfig(initiation="weighted", episode_steps=200, true_start_every=1, td3_updates=schedule)
        )
        for schedule in TD3_SCHEDULES
    }
    episodes = {schedule: iter(range(1, 10**9)) for schedule in TD3_SCHEDULES}
    steps = dict.fromkeys(TD3_SCHEDULES, 0)
    timed = dict.fromkeys(TD3_SCHEDULES, 0.0)

    def episode(schedule: TD3Schedule) -> int:
        return int(experiments[schedule].episode(next(episodes[schedule]))[0]["steps"])

    try:
        for schedule in TD3_SCHEDULES:  # untimed warm-up, as work_rate's
            episode(schedule)
        wall, cpu = time.perf_counter(), time.process_time()
        while min(timed.values()) < seconds:
            for schedule in TD3_SCHEDULES:
                start = time.perf_counter()
                steps[schedule] += episode(schedule)
                timed[schedule] += time.perf_counter() - start
        share = (time.process_time() - cpu) / (time.perf_counter() - wall)
    finally:
        for experiment in experiments.values():
            experiment.task.close()
    rate = {schedule: steps[schedule] / timed[schedule] for schedule in TD3_SCHEDULES}
    return (
        f"{'antmaze dsc episodes':20s} env {rate['transition']:9.0f} steps/s (weighted, 2 TD3 updates per step)   "
        f"{rate['step']:6.0f} (1 per step)   step / transition {rate['step'] / rate['transition']:.2f}x   "
        f"cpu share {share:.2f}"
    )


NAMED_ENTRIES: dict[str, tuple[str, str]] = {
    "rainbow_symbolic": ("fourrooms symbolic", "rainbow"),
    "rainbow_pixels": ("fourrooms pixels", "rainbow"),
    "ivf": ("fourrooms symbolic", "ivf"),
    "ivf_pixels": ("fourrooms pixels", "ivf"),
    "classifier": ("fourrooms symbolic", "classifier"),
    "classifier_pixels": ("fourrooms pixels", "classifier"),
    "classifier_joint": ("fourrooms symbolic", "classifier_joint"),
}
"""Top-level keys of the JSON record: ``(domain, learner)`` of ``domains`` each repeats (FourRooms, which every
run measures, so the keys are always there); ``td3`` sits beside them."""


def run_benchmarks(
    seconds: float = 3.0,
    montezuma: bool = True,
    antmaze: bool = True,
    sweeps: int = 3,
    sweep_widths: tuple[int, ...] = (256, 64),
    replay_rollouts: int = 32,
    record: dict[str, Any] | None = None,
) -> Iterator[str]:
    """Measure and yield the product-rate line, then per domain and observation mode one env line and one per
    learner, the TD3 line, one per FourRooms sweep and width, and the ant maze's rows last.

    ``record``, when given, is filled as the figures come (the ``--json`` object): ``matmul_peak_flops``,
    ``matmul_threads`` and ``matmul_peak_cpu_flops``; ``domains``: per domain its env steps/s and each learner's
    ``updates_per_s``, ``flops_per_update`` and ``floor_ratio`` (and their CPU-time forms, ``updates_per_cpu_s``
    and ``cpu_floor_ratio``); the :data:`NAMED_ENTRIES` and ``td3`` (the same three figures,
    with the ``input`` they were measured on); ``sweeps``: each timed sweep's seconds and floor. The ant maze's
    rows are printed only."""
    if not seconds > 0 or sweeps < 0 or replay_rollouts < 1 or min(sweep_widths, default=1) < 1:
        raise InputError("bench needs seconds > 0, sweeps >= 0, replay_rollouts >= 1 and widths >= 1")
    set_torch_threads(1)
    from hrl.fourrooms.domain import FourRoomsConfig, FourRoomsDomain

    record = {} if record is None else record
    peak = ProductRate(*matmul_rate(seconds), matmul_cpu_rate(seconds))
    record.update(
        matmul_peak_flops=peak.flops_per_s,
        matmul_threads=peak.threads,
        matmul_peak_cpu_flops=peak.flops_per_cpu_s,
        domains={},
    )
    yield (
        f"{'matmul peak':20s} {peak.flops_per_s / 1e9:6.1f} GFLOP/s (float32 1024 x 1024 products, torch, "
        f"{peak.threads} thread{'s' if peak.threads > 1 else ''}); one thread per CPU second "
        f"{peak.flops_per_cpu_s / 1e9:.1f} GFLOP/s: the rates every floor below assumes"
    )
    domains: list[tuple[str, Callable[[], OptionDomain], int]] = [
        ("fourrooms symbolic", lambda: FourRoomsDomain(FourRoomsConfig(obs="symbolic")), 1024),
        ("fourrooms pixels", lambda: FourRoomsDomain(FourRoomsConfig(obs="pixels")), 1024),
    ]
    if montezuma:
        from hrl.montezuma.config import MontezumaConfig
        from hrl.montezuma.domain import MontezumaDomain

        domains += [
            ("montezuma symbolic", lambda: MontezumaDomain(MontezumaConfig(obs="symbolic", horizon=50)), 16),
            ("montezuma pixels", lambda: MontezumaDomain(MontezumaConfig(obs="pixels", horizon=50)), 16),
        ]
    for name, make, batch in domains:
        domain = make()
        domain.start_states()  # builds any render tables outside the timing
        if name == "montezuma pixels":
            yield _replay_row(domain, replay_rollouts)
        wall, cpu = time.perf_counter(), time.process_time()
        steps = _env_rate(domain, seconds, batch)
        rates = _update_rates(domain, seconds)
        share = (time.process_time() - cpu) / (time.perf_counter() - wall)
        record["domains"][name] = {
            "env_steps_per_s": steps,
            "env_batch": batch,
            "cpu_share": share,
            **{kind: rate.as_dict(peak) for kind, rate in rates.items()},
        }
        yield f"{name:20s} env {steps:9.0f} steps/s (random policy, batch {batch})   cpu share {share:.2f}"
        notes = {
            "rainbow": "",
            "ivf": " (batch 32)",
            "classifier": f" (whole refits of {2 * CLASSIFIER_EXAMPLES[0] * CLASSIFIER_EXAMPLES[1]} examples, batch 32)",
        }
        for kind, note in notes.items():
            rate, autograd = rates[kind], rates.get(f"{kind}_autograd")
            yield f"  {kind:18s} {rate.text(peak)}{note}"
            if autograd is not None:
                yield (
                    f"  {kind + ' autograd':18s} {autograd.text(peak)}: the passes above are "
                    f"{rate.updates_per_s / autograd.updates_per_s:.2f}x its rate"
                )
        joint = rates.get("classifier_joint")
        if joint is not None:
            yield (
                f"  {'classifier joint':18s} {joint.text(peak)} (the {domain.n_options} options' refits "
                f"together): {joint.updates_per_s / rates['classifier'].updates_per_s:.2f}x one at a time"
            )
    for key, (name, kind) in NAMED_ENTRIES.items():
        record[key] = {**record["domains"][name][kind], "input": name}
    td3 = _td3_rate(seconds)
    record["td3"] = {**td3.as_dict(peak), "input": "dsc ant s+g"}
    yield f"{'td3':20s} {td3.text(peak)} (the DSC's goal-conditioned TD3 on the ant, batch 256)"
    record["sweeps"] = []
    yield from _sweep_rows(sweeps, sweep_widths, peak.flops_per_s, record["sweeps"])
    if antmaze:
        yield from _antmaze_rows(seconds)


__all__ = ["NAMED_ENTRIES", "ProductRate", "UpdateRate", "run_benchmarks"]
