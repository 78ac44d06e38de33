"""Time our TD3 update against Stable-Baselines3's TD3 on the same network sizes, batch and replay size.

Both sides sample from a filled replay buffer inside the timed loop, as they do in training. Each side is
timed ``repeats`` times, alternating, and the median rate is reported (the machine may be shared).

Beside them, the floor under our update: the floating-point operations of its matrix products, counted from
the networks' shapes (:func:`td3_update_flops`), at the machine's best rate for one large float32 product
(:func:`matmul_rate`), measured in the same run. Our rate's ratio to that floor says how far the update is
from its products alone.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from grasp_affordance.bench import BenchResult, timed
from grasp_affordance.errors import InputError
from grasp_affordance.learning.networks import StackedMLP, set_torch_threads
from grasp_affordance.learning.td3 import TD3, TD3Config

TARGET_RATIO = 1.5
"""Our updates/s over SB3's that the implementation aims for."""


@dataclass(frozen=True)
class TD3BenchmarkResult(BenchResult):
    """Gradient-update throughput of our TD3 and of SB3's."""

    DERIVED = ("floor_ratio",)

    obs_dim: int
    """Observation size."""
    act_dim: int
    """Action size."""
    batch: int
    """Transitions per update."""
    n_updates: int
    """Updates per timed repeat."""
    repeats: int
    """Timed repeats per side (the median is reported)."""
    torch_threads: int
    """``torch.get_num_threads()`` during the run."""
    ours_updates_per_s: float
    """Median updates per second of :class:`TD3` (replay sampling included)."""
    autograd_updates_per_s: float
    """Median updates per second of :class:`TD3` with ``implementation="autograd"``, the plain update."""
    sb3_updates_per_s: float
    """Median updates per second of ``stable_baselines3.TD3.train`` (replay sampling included)."""
    ratio: float
    """``ours / sb3``."""
    flops_per_update: float
    """Matrix-product FLOPs of one of our updates (:func:`td3_update_flops`)."""
    matmul_peak_flops: float
    """The machine's best float32 product rate in this run [FLOP/s] (:func:`matmul_rate`)."""
    matmul_threads: int
    """Torch threads that gave ``matmul_peak_flops``."""

    @property
    def floor_ratio(self) -> float:
        """Our time per update over its floor, ``flops_per_update / matmul_peak_flops``."""
        return self.matmul_peak_flops / (self.ours_updates_per_s * self.flops_per_update)

    def format(self) -> list[str]:
        """Human-readable lines, with the ≥ 1.5× target check."""
        verdict = "meets" if self.ratio >= TARGET_RATIO else "misses"
        return [
            f"TD3 update, obs {self.obs_dim}, act {self.act_dim}, batch {self.batch}, "
            f"{self.n_updates} updates × {self.repeats} repeats, {self.torch_threads} torch thread(s)",
            f"  ours  {self.ours_updates_per_s:8.1f} updates/s (hand-written passes)",
            f"  ours  {self.autograd_updates_per_s:8.1f} updates/s (implementation='autograd', the plain update)",
            f"  SB3   {self.sb3_updates_per_s:8.1f} updates/s",
            f"  floor {self.flops_per_update / 1e6:8.1f} MFLOP per update at {self.matmul_peak_flops / 1e9:.1f} "
            f"GFLOP/s ({self.matmul_threads} thread(s)): ours runs {self.floor_ratio:.1f}x its products alone",
            f"  ratio {self.ratio:8.3f}× ({verdict} the {TARGET_RATIO}× target)",
        ]


class _BoxEnv(gym.Env[np.ndarray, np.ndarray]):
    """Only the spaces SB3 needs to build its networks; the benchmark never steps it."""

    def __init__(self, obs_dim: int, act_dim: int) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)


def run_td3_update_benchmark(
    obs_dim: int = 51,
    act_dim: int = 13,
    batch: int = 256,
    n_updates: int = 300,
    seed: int = 0,
    repeats: int = 5,
    replay_size: int = 20_000,
    threads: int | None = None,
    matmul_seconds: float = 1.0,
) -> TD3BenchmarkResult:
    """Updates per second of our TD3 and SB3's TD3 (net_arch [256, 256], policy delay 2, same batch), and the
    floor of our update's products at the product rate :func:`matmul_rate` measures for ``matmul_seconds``
    per thread count.

    ``threads``: torch intra-op threads during the measurement (default: as torch is set, one per core).
    """
    if min(obs_dim, act_dim, batch, n_updates, repeats, replay_size) < 1:
        raise InputError("obs_dim, act_dim, batch, n_updates, repeats and replay_size must all be >= 1")
    if not matmul_seconds > 0:
        raise InputError(f"matmul_seconds must be > 0, got {matmul_seconds}")
    before = torch.get_num_threads()
    if threads is not None:
        set_torch_threads(threads)
    try:
        peak, peak_threads = matmul_rate(matmul_seconds)
        timer = UpdateTimer(obs_dim, act_dim, batch, seed, replay_size)
        ours_rates, autograd_rates, sb3_rates = [], [], []
        for _ in range(repeats):
            ours_rates.append(timer.time_ours(n_updates))
            autograd_rates.append(timer.time_ours(n_updates, reference=True))
            sb3_rates.append(timer.time_sb3(n_updates))
        ours_rate = statistics.median(ours_rates)
        sb3_rate = statistics.median(sb3_rates)
        return TD3BenchmarkResult(
            obs_dim=obs_dim,
            act_dim=act_dim,
            batch=batch,
            n_updates=n_updates,
            repeats=repeats,
            torch_threads=torch.get_num_threads(),
            ours_updates_per_s=ours_rate,
            autograd_updates_per_s=statistics.median(autograd_rates),
            sb3_updates_per_s=sb3_rate,
            ratio=ours_rate / sb3_rate,
            flops_per_update=td3_update_flops(timer.ours, batch),
            matmul_peak_flops=peak,
            matmul_threads=peak_threads,
        )
    finally:
        torch.set_num_threads(before)


@dataclass(frozen=True)
class WorkRate:
    """Units of work per second by two clocks."""

    per_s: float
    """Per wall second: what a user waits for; on a shared machine it falls with the load."""
    per_cpu_s: float
    """Per second of this process's CPU time (all its threads): on a shared machine it stays near what the
    process would do with its cores to itself, up to what the others' use of the caches costs it."""


def work_rates(work: Callable[[], int], seconds: float) -> WorkRate:
    """Units of ``work`` per wall second and per CPU second: ``work()`` returns how many it did; called once
    to warm up (kernels, allocations, emulators are made once, outside the timing), then until ``seconds`` of
    wall time have passed."""
    work()
    done, start, cpu = 0, time.perf_counter(), time.process_time()
    while True:
        done += work()
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            # A CPU clock ticks in steps (1-10 ms on some systems): at least one tick, never a division by 0.
            used = max(time.process_time() - cpu, 1e-9)
            return WorkRate(done / elapsed, done / used)


def work_rate(work: Callable[[], int], seconds: float) -> float:
    """Units of ``work`` per wall second (:func:`work_rates`)."""
    return work_rates(work, seconds).per_s


def _product(size: int) -> Callable[[], int]:
    """One float32 ``(size × size)(size × size)`` product per call."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    out = torch.empty(size, size)

    def product() -> int:
        torch.mm(a, b, out=out)
        return 1

    return product


def matmul_rate(seconds: float, size: int = 1024) -> tuple[float, int]:
    """The best float32 matrix-product rate of this machine [FLOP/s] and the torch thread count that gave it:
    ``(size × size)(size × size)`` products timed for ``seconds`` on one thread and on every core. The small
    products of the learners run slower, so this rate makes a floor, not an estimate. Leaves torch's thread
    count as it found it."""
    product = _product(size)
    before = torch.get_num_threads()
    best = (0.0, 1)
    try:
        for threads in sorted({1, os.cpu_count() or 1}):
            torch.set_num_threads(threads)
            best = max(best, (2 * size**3 * work_rate(product, seconds), threads))
    finally:
        torch.set_num_threads(before)
    return best


def matmul_cpu_rate(seconds: float, size: int = 1024) -> float:
    """The float32 product rate of one thread per second of its CPU time [FLOP/s]: the floor's rate for
    one-thread work timed by CPU time, which a shared machine lowers far less than the wall-clock rate. Leaves
    torch's thread count as it found it."""
    product = _product(size)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        return 2 * size**3 * work_rates(product, seconds).per_cpu_s
    finally:
        torch.set_num_threads(before)


def _layer_flops(net: StackedMLP) -> list[int]:
    """``2 · in · out`` of each layer of one member of ``net``: its forward FLOPs per input row."""
    return [2 * w.shape[1] * w.shape[2] for w in net.weights]


def td3_update_flops(agent: TD3, batch: int) -> float:
    """Floating-point operations in the matrix products of one update of ``agent`` through its hand-written
    passes on ``batch`` rows (2·m·k·n per ``(m × k)(k × n)`` product; elementwise work, Adam, the Polyak update
    and replay sampling are left out), averaged over the policy delay.

    Every update: the target actor forward on ``s'``, the twin target critics forward on ``(s', a')``, the
    twin critics forward on ``(s, a)`` and backward (every layer's weight gradient, each as large as its
    forward, and every layer's input gradient but the first's). Every ``policy_delay``-th update also: the
    actor forward on ``s``, the first critic forward on ``(s, π(s))`` and its input gradient (every layer's,
    the first only for the action columns), the actor backward (weights, and inputs but the first layer's).
    A training pass thus costs about 3× its forward. A floor: no implementation of this update does fewer.
    """
    critic, actor = _layer_flops(agent.critic.heads), _layer_flops(agent.actor.body)
    n_critics = agent.critic.n_critics
    first_hidden = agent.critic.heads.weights[0].shape[2]
    critic_step = sum(actor) + 2 * n_critics * sum(critic) + n_critics * (2 * sum(critic) - critic[0])
    actor_step = (
        sum(actor)
        + sum(critic)
        + (sum(critic) - critic[0] + 2 * agent.act_dim * first_hidden)
        + (2 * sum(actor) - actor[0])
    )
    return batch * (critic_step + actor_step / agent.cfg.policy_delay)


class UpdateTimer:
    """Our TD3 and SB3's TD3 built once on the same sizes, each sampling from the same filled replay contents."""

    def __init__(self, obs_dim: int, act_dim: int, batch: int, seed: int, replay_size: int) -> None:
        from stable_baselines3 import TD3 as SB3TD3
        from stable_baselines3.common.logger import configure

        self.batch = batch
        self.rng = np.random.default_rng(seed)
        obs = self.rng.normal(size=(replay_size, obs_dim)).astype(np.float32)
        next_obs = self.rng.normal(size=(replay_size, obs_dim)).astype(np.float32)
        actions = self.rng.uniform(-1, 1, size=(replay_size, act_dim)).astype(np.float32)
        rewards = self.rng.normal(size=replay_size).astype(np.float32)
        terminals = self.rng.random(replay_size) < 0.01

        cfg = TD3Config(batch_size=batch, buffer_size=replay_size)
        self.ours = TD3(obs_dim, act_dim, dataclasses.replace(cfg, implementation="passes"), seed=seed)
        self.reference = TD3(obs_dim, act_dim, dataclasses.replace(cfg, implementation="autograd"), seed=seed)
        self.replay = self.ours.make_replay()
        self.replay.add_batch(obs, actions, rewards, next_obs, terminals)

        self.sb3 = SB3TD3(
            "MlpPolicy",
            _BoxEnv(obs_dim, act_dim),
            buffer_size=replay_size,
            batch_size=batch,
            policy_kwargs={"net_arch": [256, 256]},
            seed=seed,
            device="cpu",
        )
        self.sb3.set_logger(configure(folder=None, format_strings=[]))
        buf = self.sb3.replay_buffer
        assert buf is not None
        buf.observations[:, 0] = obs
        buf.next_observations[:, 0] = next_obs
        buf.actions[:, 0] = actions
        buf.rewards[:, 0] = rewards
        buf.dones[:, 0] = terminals
        buf.full = True
        # The first updates of each side allocate their buffers and warm the caches.
        self.time_ours(2)
        self.time_ours(2, reference=True)
        self.time_sb3(2)

    def time_ours(self, n_updates: int, reference: bool = False) -> float:
        """Our updates per second over ``n_updates`` updates, replay sampling included: the hand-written passes,
        or with ``reference`` the plain update."""
        agent = self.reference if reference else self.ours
        start = time.perf_counter()
        for _ in range(n_updates):
            agent.update(self.replay.sample(self.batch, self.rng))
        return n_updates / (time.perf_counter() - start)

    def time_sb3(self, n_updates: int) -> float:
        """SB3's ``TD3.train`` updates per second over ``n_updates`` updates, replay sampling included."""
        _, seconds = timed(lambda: self.sb3.train(gradient_steps=n_updates, batch_size=self.batch))
        return n_updates / seconds


__all__ = [
    "TARGET_RATIO",
    "TD3BenchmarkResult",
    "UpdateTimer",
    "WorkRate",
    "matmul_cpu_rate",
    "matmul_rate",
    "run_td3_update_benchmark",
    "td3_update_flops",
    "work_rate",
    "work_rates",
]
