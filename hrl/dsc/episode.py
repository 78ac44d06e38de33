"""The env loop of deep skill chaining: one option execution, and one episode of executions chosen by the
policy over options, with the chain learning from each execution as it ends."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning import Trajectory
from hrl.antmaze import GoalTask
from hrl.dsc.chain import SkillChain, near, with_goal
from hrl.dsc.option import GLOBAL, Option


@dataclass
class Execution:
    """What one execution of an option did."""

    option: int
    """Index of the option executed (:data:`~hrl.dsc.option.GLOBAL` for the global one)."""
    goal_xy: NDArray[np.float64]
    """The subgoal it pursued (xy) [m]."""
    states: NDArray[np.float32]
    """``s_0 .. s_T``, ``(T + 1, D)``."""
    actions: NDArray[np.float32]
    """``(T, A)``."""
    success: bool
    """It ended in its termination region."""
    task_done: bool
    """Its last state reached the task goal."""

    def __len__(self) -> int:
        return len(self.actions)


@dataclass
class EpisodeResult:
    """One episode: its executions in order, and whether it reached the task goal."""

    success: bool
    steps: int
    executions: list[Execution] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)
    """Learning metrics of the episode (TD3 steps, IVF and classifier losses, options created)."""

    def path_xy(self) -> NDArray[np.float64]:
        """The agent's xy along the episode, ``(steps + 1, 2)``."""
        if not self.executions:
            return np.zeros((0, 2))
        parts = [self.executions[0].states[:1, :2]] + [e.states[1:, :2] for e in self.executions]
        return np.concatenate(parts).astype(np.float64)


def _transitions(
    states: NDArray[np.float32],
    actions: NDArray[np.float32],
    goal_xy: NDArray[Any],
    tolerance_m: float,
) -> Trajectory:
    """The execution as goal-conditioned transitions towards ``goal_xy``: reward −1 per step and 0 with a
    terminal on reaching it (the UVFA's), and the reach as the IVF's cumulant."""
    reached = near(states[1:], goal_xy, tolerance_m)
    return Trajectory(
        observations=with_goal(states[:-1], goal_xy),
        actions=actions,
        rewards=np.where(reached, 0.0, -1.0).astype(np.float32),
        next_observations=with_goal(states[1:], goal_xy),
        terminals=reached,
        successes=reached,
    )


def execute(
    task: GoalTask,
    chain: SkillChain,
    option: Option,
    state: NDArray[np.float32],
    steps_left: int,
    learn: bool,
) -> Execution:
    """Run ``option`` from ``state`` for at most ``min(option_horizon, steps_left)`` steps.

    It stops once its subgoal is reached inside its termination region, or the task goal is reached. The
    global option pursues its subgoal but stops only at the task goal, which is its success (the authors'
    code: its termination region is the task goal's). With ``learn`` the policy explores and takes its TD3
    steps as transitions arrive (pursued goal during the execution; the hindsight goal at its end, with steps
    of its own under ``td3_updates="transition"``), and the IVF and the option's learner take in the execution.
    """
    cfg = chain.cfg
    goal = chain.goal_for(option, state)
    horizon = min(cfg.option_horizon, steps_left)
    states = [np.asarray(state, dtype=np.float32)]
    actions: list[NDArray[np.float32]] = []
    success = task_done = False
    for _ in range(horizon):
        action = chain.act(with_goal(states[-1], goal)[0], option, explore=learn)
        nxt = task.step(action)
        actions.append(action)
        states.append(nxt)
        reached = bool(near(nxt, goal, cfg.tolerance_m)[0])
        task_done = bool(near(nxt, chain.goal_xy, cfg.tolerance_m)[0])
        if learn:
            chain.store(_transitions(np.stack(states[-2:]), action[None], goal, cfg.tolerance_m))
        if option.index == GLOBAL:
            success = task_done
        elif reached or task_done:
            success = bool(chain.in_region(option, nxt)[0])
        if (reached and success) or task_done:
            break
    if option.index != GLOBAL and not success:
        success = bool(chain.in_region(option, states[-1])[0])
    run = Execution(option.index, goal, np.stack(states), np.stack(actions), success, task_done)
    if learn:
        _learn(chain, option, run)
    return run


def _learn(chain: SkillChain, option: Option, run: Execution) -> dict[str, float]:
    cfg = chain.cfg
    pursued = _transitions(run.states, run.actions, run.goal_xy, cfg.tolerance_m)
    hindsight = _transitions(run.states, run.actions, run.states[-1, :2], cfg.tolerance_m)
    chain.store(hindsight, update=cfg.td3_updates == "transition")
    if chain.ivf is not None:
        chain.ivf.observe(pursued)
        chain.ivf.observe(hindsight)
    outcome = np.zeros(len(run), dtype=bool)
    outcome[-1] = run.success
    plain = Trajectory(
        observations=run.states[:-1],
        actions=run.actions,
        rewards=np.zeros(len(run), dtype=np.float32),
        next_observations=run.states[1:],
        terminals=np.zeros(len(run), dtype=bool),
        successes=outcome,
    )
    return chain.learn_execution(option, plain)


def run_episode(
    task: GoalTask,
    chain: SkillChain,
    state: NDArray[np.float32],
    true_start: NDArray[np.float32],
    learn: bool = True,
) -> EpisodeResult:
    """Executions chosen by the policy over options from ``state`` until the task goal or the episode's
    ``episode_steps``. With ``learn`` the chain learns from each execution and may grow after it (the growth
    test asks whether ``true_start`` is covered); after the episode the IVF takes its steps, then, with
    ``refit="episode"``, every classifier refits."""
    cfg = chain.cfg
    result = EpisodeResult(success=False, steps=0)
    created = 0
    td3_before = chain.td3.n_updates
    while result.steps < cfg.episode_steps:
        option = chain.choose(state)
        run = execute(task, chain, option, state, cfg.episode_steps - result.steps, learn)
        result.executions.append(run)
        result.steps += len(run)
        state = run.states[-1]
        if learn and chain.grow(true_start) is not None:
            created += 1
        if run.task_done:
            result.success = True
            break
    if learn:
        result.metrics.update(chain.update_ivf())
        result.metrics.update(chain.refit_all())
        result.metrics["td3_updates"] = float(chain.td3.n_updates - td3_before)
        result.metrics["options_created"] = float(created)
    return result


__all__ = ["EpisodeResult", "Execution", "execute", "run_episode"]
