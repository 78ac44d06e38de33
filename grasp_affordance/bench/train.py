"""Throughput of training: the bare env, our TD3 update, our whole loop, and Stable-Baselines3's TD3 on the same
task, network and batch, measured in one process one after the other.

Targets: the loop reaches at least 80 % of ``1 / (t_env + t_update)`` (it adds little beyond stepping the env
and updating TD3 once per step), and our TD3 update is at least 1.5 times as fast as SB3's. ``t_env`` is the
env's time per agent step with resets and pregrasps amortised, since the loop pays for those too. The loop is
timed with the ``random`` learner, so that it measures the runner, not an initiation learner's refits.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from grasp_affordance.bench.td3 import run_td3_update_benchmark
from grasp_affordance.errors import InputError
from grasp_affordance.learning import TD3Config, set_torch_threads
from grasp_affordance.runs import RunDir, TrainConfig, Trainer, config_to_dict, make_env

LOOP_TARGET = 0.8
"""The loop must reach this fraction of ``1 / (t_env + t_update)``."""
UPDATE_TARGET = 1.5
"""Our TD3 update must be this many times as fast as SB3's."""


@dataclass(frozen=True)
class TrainBenchResult:
    """Steps and updates per second of every part of training."""

    task: str
    """Task benchmarked."""
    steps: int
    """Agent steps timed per measurement."""
    batch: int
    """TD3 batch size."""
    torch_threads: int
    """Torch intra-op threads."""
    env_step_per_s: float
    """Bare ``env.step`` calls per second with uniform random actions."""
    env_per_s: float
    """Agent steps per second of the bare env, resets and pregrasp steps amortised."""
    td3_updates_per_s: float
    """Our TD3 updates per second (replay sampling included)."""
    sb3_updates_per_s: float
    """SB3 TD3 ``train`` updates per second on the same network and batch."""
    loop_steps_per_s: float
    """Agent steps per second of our training loop (one TD3 update per step, ``random`` learner)."""
    sb3_learn_steps_per_s: float
    """Agent steps per second of SB3's ``TD3.learn`` on our env (one update per step)."""

    @property
    def loop_bound_steps_per_s(self) -> float:
        """``1 / (t_env + t_update)``: the loop's speed if it added nothing."""
        return 1.0 / (1.0 / self.env_per_s + 1.0 / self.td3_updates_per_s)

    @property
    def loop_target_met(self) -> bool:
        """The loop reaches ``LOOP_TARGET`` of its bound."""
        return self.loop_steps_per_s >= LOOP_TARGET * self.loop_bound_steps_per_s

    @property
    def update_target_met(self) -> bool:
        """Our update is ``UPDATE_TARGET`` times SB3's."""
        return self.td3_updates_per_s >= UPDATE_TARGET * self.sb3_updates_per_s

    def as_dict(self) -> dict[str, Any]:
        """The measurements and the target checks as a plain dict."""
        return {
            **asdict(self),
            "loop_bound_steps_per_s": self.loop_bound_steps_per_s,
            "loop_target_met": self.loop_target_met,
            "update_target_met": self.update_target_met,
        }

    def format(self) -> str:
        """The figures and the target checks as text."""
        bound = self.loop_bound_steps_per_s
        ratio = self.td3_updates_per_s / self.sb3_updates_per_s
        return "\n".join(
            [
                f"train benchmark: {self.task}, {self.steps} steps per measurement, batch {self.batch}, "
                f"{self.torch_threads} torch thread(s)",
                f"  env.step (random actions)      {self.env_step_per_s:8.1f} steps/s",
                f"  env incl. resets + pregrasp    {self.env_per_s:8.1f} steps/s",
                f"  TD3 update, ours               {self.td3_updates_per_s:8.1f} updates/s",
                f"  TD3 update, SB3                {self.sb3_updates_per_s:8.1f} updates/s",
                f"  training loop, ours            {self.loop_steps_per_s:8.1f} steps/s",
                f"  TD3.learn, SB3 on our env      {self.sb3_learn_steps_per_s:8.1f} steps/s",
                f"  loop >= {LOOP_TARGET:.0%} of 1/(t_env + t_update) = {bound:.1f} steps/s: "
                f"{self.loop_steps_per_s / bound:.0%}, {'met' if self.loop_target_met else 'NOT met'}",
                f"  update >= {UPDATE_TARGET}x SB3: {ratio:.2f}x, {'met' if self.update_target_met else 'NOT met'}",
            ]
        )


def _bare_env(config: TrainConfig, steps: int, rng: np.random.Generator) -> tuple[float, float]:
    env = make_env(config)
    try:
        n_starts = len(env.unwrapped.candidates)  # type: ignore[attr-defined]
        stepping = 0.0
        start = time.perf_counter()
        done, taken = True, 0
        while taken < steps:
            if done:
                env.reset(options={"start": int(rng.integers(n_starts))})
            action = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
            t = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            stepping += time.perf_counter() - t
            done = terminated or truncated
            taken += 1
        total = time.perf_counter() - start
    finally:
        env.close()
    return steps / stepping, steps / total


def _our_loop(config: TrainConfig, steps: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        run = RunDir.create(Path(tmp) / "run", "bench", config_to_dict(config))
        trainer = Trainer(config, run)
        try:
            while trainer.total_steps < config.td3.learning_starts:
                trainer.train_episode()
            first, start = trainer.total_steps, time.perf_counter()
            while trainer.total_steps - first < steps:
                run.metrics.append([trainer.train_episode().row])
            return (trainer.total_steps - first) / (time.perf_counter() - start)
        finally:
            trainer.close()


def _sb3_learn(config: TrainConfig, steps: int, seed: int) -> float:
    from stable_baselines3 import TD3 as SB3TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    class _Clock(BaseCallback):  # type: ignore[misc]
        def __init__(self, warmup: int) -> None:
            super().__init__()
            self.warmup = warmup
            self.started: tuple[int, float] | None = None

        def _on_step(self) -> bool:
            if self.started is None and self.num_timesteps >= self.warmup:
                self.started = (self.num_timesteps, time.perf_counter())
            return True

    td3 = config.td3
    env = make_env(config)
    act_dim = int(np.prod(env.action_space.shape or (1,)))
    model = SB3TD3(
        "MlpPolicy",
        env,
        learning_rate=td3.actor_lr,
        buffer_size=td3.learning_starts + steps + 1,
        learning_starts=td3.learning_starts,
        batch_size=td3.batch_size,
        tau=td3.tau,
        gamma=td3.gamma,
        train_freq=1,
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(act_dim), td3.exploration_sigma * np.ones(act_dim)),
        policy_delay=td3.policy_delay,
        target_policy_noise=td3.policy_noise,
        target_noise_clip=td3.noise_clip,
        policy_kwargs={"net_arch": list(td3.hidden)},
        seed=seed,
        device="cpu",
    )
    clock = _Clock(td3.learning_starts)
    try:
        model.learn(total_timesteps=td3.learning_starts + steps, callback=clock)
    finally:
        env.close()
    assert clock.started is not None
    first, start = clock.started
    return (model.num_timesteps - first) / (time.perf_counter() - start)


def run_train_benchmark(
    steps: int = 2000, task: str = "door", candidates: str = "", seed: int = 0, batch: int = 256
) -> TrainBenchResult:
    """Time every part of training for ``steps`` agent steps each (the loop after ``batch`` warm-up steps)."""
    if steps < 1 or batch < 1:
        raise InputError(f"steps and batch must be at least 1, got {steps} and {batch}")
    config = TrainConfig(
        task=task,
        learner="random",
        optimism="none",
        seed=seed,
        episodes=10**9,
        candidates=candidates,
        td3=dataclasses.replace(
            TD3Config(), batch_size=batch, learning_starts=batch, buffer_size=batch + 2 * steps
        ),
    )
    set_torch_threads(config.torch_threads)
    rng = np.random.default_rng(seed)
    env_step_rate, env_rate = _bare_env(config, steps, rng)
    updates = run_td3_update_benchmark(batch=batch, n_updates=min(steps, 500), seed=seed)
    loop = _our_loop(config, steps)
    sb3_learn = _sb3_learn(config, steps, seed)
    return TrainBenchResult(
        task=task,
        steps=steps,
        batch=batch,
        torch_threads=torch.get_num_threads(),
        env_step_per_s=env_step_rate,
        env_per_s=env_rate,
        td3_updates_per_s=updates.ours_updates_per_s,
        sb3_updates_per_s=updates.sb3_updates_per_s,
        loop_steps_per_s=loop,
        sb3_learn_steps_per_s=sb3_learn,
    )


__all__ = ["LOOP_TARGET", "UPDATE_TARGET", "TrainBenchResult", "run_train_benchmark"]
