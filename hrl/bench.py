"""``python -m hrl bench``: env steps/s and learner updates/s per domain and observation mode.

Env steps are option rollouts under a uniformly random policy (batched as the runner does); learner updates
are gradient steps of the shared Rainbow policy and of the IVF on replay filled with random transitions of
the domain's input shape. Each figure is measured for about ``seconds`` of wall time on one torch thread,
after one untimed warm-up call. Wall time: on a shared machine the figures fall with the load.

The ant maze adds two env rows and no learner columns (its learners are TD3 and a continuous IVF, not
Rainbow): ``AntMazeTask.step`` under uniformly random torques, and MuJoCo alone (``mj_step`` × frame skip on
the same model and data), both in task steps of 0.1 s simulated time.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.initiation import ActionSpec, InitiationValueFunction
from grasp_affordance.learning.networks import set_torch_threads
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


def _update_rates(domain: OptionDomain, seconds: float) -> tuple[float, float]:
    shape = (domain.state_shape[0] + domain.goal_shape[0], *domain.state_shape[1:])
    agent = Rainbow(
        shape,
        domain.n_actions,
        RainbowConfig(learning_starts=0, buffer_size=4096),
        input_dtype=domain.state_dtype,
    )
    _fill(agent.replay.add_batch, shape, domain.state_dtype, domain.n_actions)
    cfg = encoders_for(paper_initiation(), len(shape) == 3).ivf
    ivf = InitiationValueFunction(
        shape, ActionSpec(domain.n_actions, discrete=True), agent.greedy, cfg, obs_dtype=domain.state_dtype
    )
    _fill(ivf.replay.add_batch, shape, domain.state_dtype, domain.n_actions)

    def rainbow_steps() -> int:
        agent._step()
        return 1

    def ivf_steps() -> int:
        ivf._step()
        return 1

    return _rate(rainbow_steps, seconds), _rate(ivf_steps, seconds)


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


def run_benchmarks(seconds: float = 3.0, montezuma: bool = True, antmaze: bool = True) -> Iterator[str]:
    """Measure and yield one line per domain and observation mode (and two for the ant maze, last)."""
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
        wall, cpu = time.perf_counter(), time.process_time()
        steps = _env_rate(domain, seconds, batch)
        rainbow, ivf = _update_rates(domain, seconds)
        share = (time.process_time() - cpu) / (time.perf_counter() - wall)
        yield (
            f"{name:20s} env {steps:9.0f} steps/s (random policy, batch {batch})   "
            f"rainbow {rainbow:6.1f} updates/s   ivf {ivf:6.1f} updates/s (batch 32)   cpu share {share:.2f}"
        )
    if antmaze:
        yield from _antmaze_rows(seconds)


__all__ = ["run_benchmarks"]
