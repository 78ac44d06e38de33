"""Throughput of training: the bare env, our TD3 update, our whole loop (with TD3's hand-written passes and with
its plain update), and Stable-Baselines3's TD3 on the same task, network and batch, measured in one process in
interleaved rounds.

Targets: the loop reaches at least 80 % of ``1 / (t_env + t_update)`` (it adds little beyond stepping the env
and updating TD3 once per step), and our TD3 update is at least 1.5 times as fast as SB3's. ``t_env`` is the
bare env's time per agent step, ``t_step + r · t_reset``: one ``env.step`` plus the reset (with its pregrasp
steps) amortised at the rate ``r`` of episodes per agent step that the loop itself ran, since the loop's policy
ends episodes at another rate than random actions do and the loop pays for every reset. The loop is timed with
the ``random`` learner, so that it measures the runner, not an initiation learner's refits.
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
import typing
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from grasp_affordance.bench import BenchResult, timed
from grasp_affordance.bench.td3 import UpdateTimer
from grasp_affordance.errors import InputError
from grasp_affordance.learning import TD3Config, set_torch_threads
from grasp_affordance.runs import RunDir, TrainConfig, Trainer, config_to_dict, make_env
from grasp_affordance.vocabulary import TASK_NAMES, TaskName, check_one_of

LOOP_TARGET = 0.8
"""The loop must reach this fraction of ``1 / (t_env + t_update)``."""
UPDATE_TARGET = 1.5
"""Our TD3 update must be this many times as fast as SB3's."""


@dataclass(frozen=True)
class TrainBenchResult(BenchResult):
    """Steps and updates per second of every part of training."""

    DERIVED = ("loop_env_s", "loop_bound_steps_per_s", "loop_target_met", "update_target_met")

    task: str
    """Task benchmarked."""
    steps: int
    """Agent steps timed per part, over all rounds."""
    batch: int
    """TD3 batch size."""
    torch_threads: int
    """Torch intra-op threads."""
    env_step_per_s: float
    """Bare ``env.step`` calls per second with uniform random actions."""
    env_per_s: float
    """Agent steps per second of the bare env under random actions, resets and pregrasp steps amortised."""
    reset_s: float
    """Time of one bare ``env.reset`` with its pregrasp steps [s]."""
    loop_episodes_per_step: float
    """Episodes the training loop ran per agent step (its rate of resets)."""
    td3_updates_per_s: float
    """Our TD3 updates per second (replay sampling included)."""
    sb3_updates_per_s: float
    """SB3 TD3 ``train`` updates per second on the same network and batch."""
    loop_steps_per_s: float
    """Agent steps per second of our training loop (one TD3 update per step, ``random`` learner), TD3 through
    its hand-written passes."""
    plain_loop_steps_per_s: float
    """The same loop with TD3's plain update (``implementation="autograd"``), timed in the same rounds."""
    loop_ratios: tuple[float, ...]
    """``loop / plain loop`` steps per second in each round: their spread is the noise of the comparison."""
    sb3_learn_steps_per_s: float
    """Agent steps per second of SB3's ``TD3.learn`` on our env (one update per step)."""

    @property
    def loop_env_s(self) -> float:
        """``t_env = t_step + r · t_reset``: the bare env's time per agent step at the loop's rate of resets [s]."""
        return 1.0 / self.env_step_per_s + self.loop_episodes_per_step * self.reset_s

    @property
    def loop_bound_steps_per_s(self) -> float:
        """``1 / (t_env + t_update)``: the loop's speed if it added nothing."""
        return 1.0 / (self.loop_env_s + 1.0 / self.td3_updates_per_s)

    @property
    def loop_target_met(self) -> bool:
        """The loop reaches ``LOOP_TARGET`` of its bound."""
        return self.loop_steps_per_s >= LOOP_TARGET * self.loop_bound_steps_per_s

    @property
    def update_target_met(self) -> bool:
        """Our update is ``UPDATE_TARGET`` times SB3's."""
        return self.td3_updates_per_s >= UPDATE_TARGET * self.sb3_updates_per_s

    def format(self) -> str:
        """The figures and the target checks as text."""
        bound = self.loop_bound_steps_per_s
        ratio = self.td3_updates_per_s / self.sb3_updates_per_s
        return "\n".join(
            [
                f"train benchmark: {self.task}, {self.steps} steps per part (medians over rounds), batch {self.batch}, "
                f"{self.torch_threads} torch thread(s)",
                f"  env.step (random actions)      {self.env_step_per_s:8.1f} steps/s",
                f"  env incl. resets + pregrasp    {self.env_per_s:8.1f} steps/s (random actions)",
                f"  env.reset + pregrasp           {self.reset_s * 1e3:8.1f} ms",
                f"  loop: episodes per agent step  {self.loop_episodes_per_step:8.4f}, so t_env = "
                f"{self.loop_env_s * 1e3:.2f} ms",
                f"  TD3 update, ours               {self.td3_updates_per_s:8.1f} updates/s",
                f"  TD3 update, SB3                {self.sb3_updates_per_s:8.1f} updates/s",
                f"  training loop, ours            {self.loop_steps_per_s:8.1f} steps/s (hand-written passes)",
                f"  training loop, plain update    {self.plain_loop_steps_per_s:8.1f} steps/s "
                f"(passes / plain {statistics.median(self.loop_ratios):.3f}x, rounds "
                f"{min(self.loop_ratios):.3f}-{max(self.loop_ratios):.3f}x)",
                f"  TD3.learn, SB3 on our env      {self.sb3_learn_steps_per_s:8.1f} steps/s",
                f"  loop >= {LOOP_TARGET:.0%} of 1/(t_env + t_update) = {bound:.1f} steps/s: "
                f"{self.loop_steps_per_s / bound:.0%}, {'met' if self.loop_target_met else 'NOT met'}",
                f"  update >= {UPDATE_TARGET}x SB3 at {self.torch_threads} thread(s): {ratio:.3f}x, "
                f"{'met' if self.update_target_met else 'NOT met'} (bench td3 --threads N for other counts)",
            ]
        )


class _BareEnv:
    """The env alone under uniform random actions, continued from chunk to chunk."""

    def __init__(self, config: TrainConfig, rng: np.random.Generator) -> None:
        self.env = make_env(config)
        self.rng = rng
        self.n_starts = len(self.env.unwrapped.candidates)  # type: ignore[attr-defined]
        self.done = True

    def chunk(self, steps: int) -> tuple[float, float, list[float]]:
        """``(env.step calls per s, agent steps per s with resets, reset times [s])`` over ``steps`` steps."""
        stepping = 0.0
        resets: list[float] = []
        start = time.perf_counter()
        for _ in range(steps):
            if self.done:
                t = time.perf_counter()
                self.env.reset(options={"start": int(self.rng.integers(self.n_starts))})
                resets.append(time.perf_counter() - t)
            action = self.rng.uniform(-1, 1, size=self.env.action_space.shape).astype(np.float32)
            t = time.perf_counter()
            _, _, terminated, truncated, _ = self.env.step(action)
            stepping += time.perf_counter() - t
            self.done = terminated or truncated
        return steps / stepping, steps / (time.perf_counter() - start), resets


class _OurLoop:
    """Our training loop (episodes, updates, metrics rows) with TD3's ``implementation``, past its random-action
    warm-up."""

    def __init__(
        self, config: TrainConfig, root: Path, implementation: Literal["passes", "autograd"]
    ) -> None:
        config = dataclasses.replace(
            config, td3=dataclasses.replace(config.td3, implementation=implementation)
        )
        self.run = RunDir.create(root / implementation, "bench", config_to_dict(config))
        self.trainer = Trainer(config, self.run)
        while self.trainer.total_steps < config.td3.learning_starts:
            self.trainer.train_episode()

    def chunk(self, steps: int) -> tuple[float, float]:
        """``(agent steps per s, episodes per agent step)`` over at least ``steps`` steps (whole episodes)."""
        first, start, episodes = self.trainer.total_steps, time.perf_counter(), 0
        while self.trainer.total_steps - first < steps:
            self.run.metrics.append([self.trainer.train_episode().row])
            episodes += 1
        done = self.trainer.total_steps - first
        return done / (time.perf_counter() - start), episodes / done


class _SB3Learn:
    """SB3's TD3 on our env with our TD3 settings, past its random-action warm-up."""

    def __init__(self, config: TrainConfig, buffer_size: int, seed: int) -> None:
        from stable_baselines3 import TD3 as SB3TD3
        from stable_baselines3.common.noise import NormalActionNoise

        td3 = config.td3
        self.env = make_env(config)
        act_dim = int(np.prod(self.env.action_space.shape or (1,)))
        self.model = SB3TD3(
            "MlpPolicy",
            self.env,
            learning_rate=td3.actor_lr,
            buffer_size=buffer_size,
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
        self.model.learn(total_timesteps=td3.learning_starts)

    def chunk(self, steps: int) -> float:
        """Agent steps per second of ``learn`` over ``steps`` steps."""
        _, seconds = timed(lambda: self.model.learn(total_timesteps=steps, reset_num_timesteps=False))
        return steps / seconds


def run_train_benchmark(
    steps: int = 2000,
    task: str = "door",
    candidates: str = "",
    seed: int = 0,
    batch: int = 256,
    repeats: int = 8,
) -> TrainBenchResult:
    """Time every part of training for ``steps`` agent steps each (``batch`` warm-up steps first).

    The machine may be shared, so the parts are timed in ``repeats`` rounds of ``steps / repeats`` steps, one
    part after the other within a round, and each figure is the median over the rounds: every part then sees
    the same spread of load, which keeps their ratios meaningful.
    """
    if min(steps, batch, repeats) < 1 or steps < repeats:
        raise InputError(f"need steps >= repeats >= 1 and batch >= 1, got {steps}, {repeats}, {batch}")
    buffer_size = batch + 2 * steps
    check_one_of("task", task, TASK_NAMES)
    config = TrainConfig(
        task=typing.cast(TaskName, task),
        learner="random",
        optimism="none",
        seed=seed,
        episodes=10**9,
        candidates=candidates,
        td3=dataclasses.replace(
            TD3Config(), batch_size=batch, learning_starts=batch, buffer_size=buffer_size
        ),
    )
    set_torch_threads(config.torch_threads)
    chunk = steps // repeats
    # Each part's figures, round by round, under the field of the result their median goes to.
    rounds: defaultdict[str, list[float]] = defaultdict(list)
    with tempfile.TemporaryDirectory() as tmp:
        bare = _BareEnv(config, np.random.default_rng(seed))
        loop = _OurLoop(config, Path(tmp), "passes")
        plain_loop = _OurLoop(config, Path(tmp), "autograd")
        sb3 = _SB3Learn(config, buffer_size, seed)
        obs_dim = int(np.prod(bare.env.observation_space.shape or (1,)))
        act_dim = int(np.prod(bare.env.action_space.shape or (1,)))
        updates = UpdateTimer(obs_dim, act_dim, batch, seed, replay_size=20_000)
        try:
            for round_ in range(repeats):
                step_rate, env_rate, resets = bare.chunk(chunk)
                rounds["env_step_per_s"].append(step_rate)
                rounds["env_per_s"].append(env_rate)
                rounds["reset_s"].extend(resets)
                rounds["td3_updates_per_s"].append(updates.time_ours(chunk))
                rounds["sb3_updates_per_s"].append(updates.time_sb3(chunk))
                # The two loops take turns going first, so that neither always follows the same part.
                if round_ % 2:
                    rounds["plain_loop_steps_per_s"].append(plain_loop.chunk(chunk)[0])
                loop_rate, episodes_per_step = loop.chunk(chunk)
                rounds["loop_steps_per_s"].append(loop_rate)
                rounds["loop_episodes_per_step"].append(episodes_per_step)
                if not round_ % 2:
                    rounds["plain_loop_steps_per_s"].append(plain_loop.chunk(chunk)[0])
                rounds["sb3_learn_steps_per_s"].append(sb3.chunk(chunk))
        finally:
            bare.env.close()
            loop.trainer.close()
            plain_loop.trainer.close()
            sb3.env.close()
    ratios = zip(rounds["loop_steps_per_s"], rounds["plain_loop_steps_per_s"], strict=True)
    return TrainBenchResult(
        task=task,
        steps=steps,
        batch=batch,
        torch_threads=torch.get_num_threads(),
        loop_ratios=tuple(a / b for a, b in ratios),
        **{k: statistics.median(v) for k, v in rounds.items()},
    )


__all__ = ["LOOP_TARGET", "UPDATE_TARGET", "TrainBenchResult", "run_train_benchmark"]
