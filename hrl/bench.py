"""``python -m hrl bench``: env steps/s and learner updates/s per domain and observation mode.

Env steps are option rollouts under a uniformly random policy (batched as the runner does); learner updates
are gradient steps of the shared Rainbow policy and of the IVF on replay filled with random transitions of
the domain's input shape; for vector inputs Rainbow is timed with its hand-written passes and with autograd,
side by side. Each figure is measured for about ``seconds`` of wall time on one torch thread, after one
untimed warm-up call. Wall time: on a shared machine the figures fall with the load.

Montezuma's pixel replay: bytes per row of real option executions (random policy, hindsight copies
included) stored whole and with each frame once.

Then whole Algorithm 1 sweeps: the first ``sweeps`` symbolic FourRooms sweeps with the defaults (weighted
initiation, the paper's one Rainbow update per 4 transitions with no cap), for each Rainbow width in
``sweep_widths``, in wall seconds. Beside each, the floor its Rainbow updates put on it: their matrix products
alone (counted from the network's shapes, :meth:`hrl.rainbow.agent.Rainbow.step_flops`) at this machine's best
rate for one large float32 product, measured first on one thread and on every core.

The ant maze adds four rows: ``AntMazeTask.step`` under uniformly random torques and MuJoCo alone
(``mj_step`` × frame skip on the same model and data), both in task steps of 0.1 s simulated time; the DSC
learners' gradient steps (the UVFA TD3 on ``s ⊕ g``, batch 256, and the twin goal-conditioned IVF, batch 32);
and whole DSC episodes (weighted initiation, 200 steps each, learning on), in env steps/s, which is where a
run's time goes.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.initiation import ActionSpec, InitiationValueFunction
from grasp_affordance.learning.networks import EncoderConfig, set_torch_threads
from hrl.accuracy.config import encoders_for, paper_initiation
from hrl.domain import OptionDomain
from hrl.rainbow.agent import Rainbow, RainbowConfig


def _rate(work: Callable[[], int], seconds: float) -> float:
    work()  # warm-up: emulators, torch kernels and allocations are made once, outside the timing
    done, start = 0, time.perf_counter()
    while True:
        done += work()
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return done / elapsed


def _env_rate(domain: OptionDomain, seconds: float, batch: int) -> float:
    rng = np.random.default_rng(0)
    starts = rng.integers(0, domain.n_starts, batch)
    options = rng.integers(0, domain.n_options, batch)

    def act(states: NDArray[Any], goals: NDArray[Any]) -> NDArray[np.int64]:
        return rng.integers(0, domain.n_actions, len(states))

    return _rate(lambda: sum(len(r) for r in domain.rollout(starts, options, act, rng)), seconds)


def _fill(
    buffer_add: Callable[..., Any], shape: tuple[int, ...], dtype: type[np.generic], n_actions: int
) -> None:
    rng = np.random.default_rng(0)
    n = 2048
    obs = (rng.random((n, *shape)) * (255 if dtype == np.uint8 else 1)).astype(dtype)
    buffer_add(
        obs,
        rng.integers(0, n_actions, n),
        rng.random(n).astype(np.float32),
        obs[::-1].copy(),
        np.zeros(n, np.float32),
    )


def _update_rates(domain: OptionDomain, seconds: float) -> tuple[float, float | None, float]:
    """Gradient steps/s of Rainbow (hand-written passes, then autograd where the passes apply, else ``None``)
    and of the IVF, on replay of the domain's input shape."""
    shape = (domain.state_shape[0] + domain.goal_shape[0], *domain.state_shape[1:])

    def rainbow_rate(implementation: Literal["passes", "autograd"]) -> tuple[Rainbow, float]:
        agent = Rainbow(
            shape,
            domain.n_actions,
            RainbowConfig(learning_starts=0, buffer_size=4096, implementation=implementation),
            input_dtype=domain.state_dtype,
        )
        _fill(agent.replay.add_batch, shape, domain.state_dtype, domain.n_actions)

        def rainbow_steps() -> int:
            agent._step()
            return 1

        return agent, _rate(rainbow_steps, seconds)

    agent, passes = rainbow_rate("passes")
    autograd = None if agent._passes is None else rainbow_rate("autograd")[1]
    cfg = encoders_for(paper_initiation(), len(shape) == 3).ivf
    ivf = InitiationValueFunction(
        shape, ActionSpec(domain.n_actions, discrete=True), agent.greedy, cfg, obs_dtype=domain.state_dtype
    )
    _fill(ivf.replay.add_batch, shape, domain.state_dtype, domain.n_actions)

    def ivf_steps() -> int:
        ivf._step()
        return 1

    return passes, autograd, _rate(ivf_steps, seconds)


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


def matmul_rate(seconds: float, size: int = 1024) -> tuple[float, int]:
    """The best float32 matrix-product rate of this machine [FLOP/s] and the torch thread count that gave it:
    ``(size × size)(size × size)`` products timed for ``seconds`` on one thread and on every core. Products
    as small as Rainbow's run slower, so this rate makes a floor, not an estimate. Leaves torch on one thread."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    out = torch.empty(size, size)

    def product() -> int:
        torch.mm(a, b, out=out)
        return 1

    best = (0.0, 1)
    for threads in sorted({1, os.cpu_count() or 1}):
        torch.set_num_threads(threads)
        best = max(best, (2 * size**3 * _rate(product, seconds), threads))
    torch.set_num_threads(1)
    return best


def _sweep_rows(
    n_sweeps: int, widths: tuple[int, ...], seconds: float, start_stride: int = 1
) -> Iterator[str]:
    """Wall seconds of the first ``n_sweeps`` symbolic FourRooms sweeps with the defaults (weighted initiation,
    no cap on the policy's updates), for each Rainbow width: one line per sweep, with the floor of its Rainbow
    updates' matrix products at :func:`matmul_rate`. ``start_stride`` thins the starts (tests)."""
    from hrl.accuracy.config import AccuracyConfig
    from hrl.accuracy.experiment import AccuracyExperiment
    from hrl.fourrooms.domain import FourRoomsConfig

    rate, threads = matmul_rate(seconds)
    yield (
        f"{'matmul peak':20s} {rate / 1e9:6.1f} GFLOP/s (float32 1024 x 1024 products, torch, {threads} "
        f"thread{'s' if threads > 1 else ''}): the rate the sweeps' floors assume"
    )
    for width in widths:
        rainbow = RainbowConfig(hidden=width, encoder=EncoderConfig(kind="mlp", hidden=(width,)))
        cfg = AccuracyConfig(
            env="fourrooms",
            method="weighted",
            rainbow=rainbow,
            fourrooms=FourRoomsConfig(obs="symbolic", start_stride=start_stride),
        )
        experiment = AccuracyExperiment(cfg)
        assert isinstance(experiment.agent, Rainbow)
        flops = experiment.agent.step_flops() or 0
        for sweep in range(1, n_sweeps + 1):
            start = time.perf_counter()
            row = experiment.episode()
            floor = row["policy_updates"] * flops / rate
            yield (
                f"{'fourrooms sweep':20s} width {width:4d} sweep {sweep}: {time.perf_counter() - start:6.1f} s "
                f"(rollouts {row['rollout_seconds']:.1f} s, {row['policy_updates']:.0f} rainbow updates, "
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

    def physics_steps() -> int:
        task.reset(rng)
        model, data = task.model, task.data
        for a in actions:
            data.ctrl[:] = a
            mujoco.mj_step(model, data, nstep=frame_skip)
        return len(actions)

    rows = (
        ("antmaze task", task_steps, f"AntMazeTask.step, random torques, {task.dt:g} s/step"),
        ("antmaze physics", physics_steps, f"mj_step x {frame_skip} alone, same model"),
    )
    try:
        for name, work, what in rows:
            wall, cpu = time.perf_counter(), time.process_time()
            steps = _rate(work, seconds)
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
    rewards = -np.ones(n, np.float32)
    chain.replay.add_batch(obs, actions, rewards, obs[::-1].copy(), np.zeros(n, np.float32))
    assert chain.ivf is not None
    ivf = chain.ivf
    ivf.replay.add_batch(obs, actions, np.zeros(n, np.float32), obs[::-1].copy(), np.zeros(n, np.float32))

    def td3_steps() -> int:
        chain.td3.update(chain.replay.sample(chain.cfg.td3.batch_size, rng))
        return 1

    def ivf_steps() -> int:
        ivf._step()
        return 1

    td3, value = _rate(td3_steps, seconds), _rate(ivf_steps, seconds)
    return f"{'antmaze dsc learners':20s} td3 {td3:6.1f} updates/s (batch 256)   ivf {value:6.1f} updates/s (batch 32)"


def _dsc_loop_row(seconds: float) -> str:
    """Env steps/s of whole DSC episodes (200 steps each) once the TD3 has started learning."""
    from hrl.dsc.config import DSCConfig
    from hrl.dsc.runner import DSCExperiment

    experiment = DSCExperiment(DSCConfig(initiation="weighted", episode_steps=200, true_start_every=1))
    episodes = iter(range(1, 10**9))
    try:
        wall, cpu = time.perf_counter(), time.process_time()
        steps = _rate(lambda: int(experiment.episode(next(episodes))[0]["steps"]), seconds)
        share = (time.process_time() - cpu) / (time.perf_counter() - wall)
    finally:
        experiment.task.close()
    return (
        f"{'antmaze dsc episodes':20s} env {steps:9.0f} steps/s (weighted, 2 TD3 updates per step)   "
        f"cpu share {share:.2f}"
    )


def run_benchmarks(
    seconds: float = 3.0,
    montezuma: bool = True,
    antmaze: bool = True,
    sweeps: int = 3,
    sweep_widths: tuple[int, ...] = (256, 64),
    replay_rollouts: int = 32,
) -> Iterator[str]:
    """Measure and yield one line per domain and observation mode, one per FourRooms sweep and width, and the
    ant maze's rows last."""
    set_torch_threads(1)
    from hrl.fourrooms.domain import FourRoomsConfig, FourRoomsDomain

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
        rainbow, autograd, ivf = _update_rates(domain, seconds)
        share = (time.process_time() - cpu) / (time.perf_counter() - wall)
        versus = "" if autograd is None else f" (autograd {autograd:.1f}, {rainbow / autograd:.2f}x)"
        yield (
            f"{name:20s} env {steps:9.0f} steps/s (random policy, batch {batch})   "
            f"rainbow {rainbow:6.1f} updates/s{versus}   ivf {ivf:6.1f} updates/s (batch 32)   "
            f"cpu share {share:.2f}"
        )
    yield from _sweep_rows(sweeps, sweep_widths, seconds)
    if antmaze:
        yield from _antmaze_rows(seconds)


__all__ = ["matmul_rate", "run_benchmarks"]
