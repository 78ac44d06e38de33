"""Cost of one task env step against the raw physics it runs, for the lean and robosuite controllers.

An env step is 25 physics substeps (``mj_step1``, the controller, ``mj_step2``) plus the task's bookkeeping.
The raw physics is timed on the very states the lean env went through: every step's starting state is saved,
then restored and advanced 25 substeps with the torques the lean controller applied in that step held fixed,
so the contacts and solver work are the same. Rounds interleave the three timings (the machine may be shared)
and each figure is the median over rounds. Target: the lean step costs at most twice the physics.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.bench import BenchResult
from grasp_affordance.envs import TASK_ENVS, ArticulatedEnv, ControllerConfig, EnvConfig
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet

TARGET_RATIO = 2.0
"""The lean env step may cost at most this many times the physics it runs."""


@dataclass(frozen=True)
class EnvBenchResult(BenchResult):
    """Milliseconds per env step of each path, measured side by side."""

    DERIVED = ("lean_over_physics", "robosuite_over_lean")

    task: str
    """Task benchmarked."""
    steps: int
    """Env steps timed per path, over all rounds."""
    substeps: int
    """Physics substeps per env step."""
    lean_ms: float
    """One env step with the lean controller [ms]."""
    robosuite_ms: float
    """One env step with robosuite's controller [ms]."""
    physics_ms: float
    """The step's raw physics: its substeps' ``mj_step1`` + ``mj_step2`` with the torques held [ms]."""

    @property
    def lean_over_physics(self) -> float:
        """Lean step time over its physics."""
        return self.lean_ms / self.physics_ms

    @property
    def robosuite_over_lean(self) -> float:
        """How many times faster the lean step is than robosuite's."""
        return self.robosuite_ms / self.lean_ms

    def format(self) -> str:
        """The figures and the target check as text."""
        met = "met" if self.lean_over_physics <= TARGET_RATIO else "NOT met"
        return "\n".join(
            [
                f"env benchmark: {self.task}, {self.steps} steps per path (medians over rounds), "
                f"{self.substeps} substeps per step",
                f"  raw physics (mj_step1 + mj_step2)  {self.physics_ms:7.3f} ms/step",
                f"  env.step, lean controller          {self.lean_ms:7.3f} ms/step",
                f"  env.step, robosuite controller     {self.robosuite_ms:7.3f} ms/step",
                f"  lean <= {TARGET_RATIO:.1f}x physics: {self.lean_over_physics:.3f}x, {met}; "
                f"robosuite / lean: {self.robosuite_over_lean:.2f}x",
            ]
        )


class _Stepper:
    """One env of a controller backend, acting from the set's starts with smooth random actions."""

    def __init__(self, task: str, backend: str, candidates: CandidateSet, seed: int) -> None:
        config = EnvConfig(controller=ControllerConfig(backend=backend))  # type: ignore[arg-type]
        self.env: ArticulatedEnv = TASK_ENVS[task](config)
        self.candidates = candidates
        self.rng = np.random.default_rng(seed)
        self.model, self.data = self.env.sim.model._model, self.env.sim.data._data
        self.steps_left = 0

    def chunk(
        self, steps: int, record: bool = False
    ) -> tuple[float, list[tuple[NDArray[Any], NDArray[Any]]]]:
        """Seconds per step over ``steps`` steps (resets not timed), and with ``record`` each step's starting
        state and the torques it ended with."""
        spec = mujoco.mjtState.mjSTATE_PHYSICS
        size = mujoco.mj_stateSize(self.model, spec)
        recorded: list[tuple[NDArray[Any], NDArray[Any]]] = []
        elapsed = 0.0
        for _ in range(steps):
            if self.steps_left == 0 or self.env.done:
                self.env.start_episode(self.candidates.qpos[self.rng.integers(len(self.candidates))])
                self.steps_left = 60
            action = np.clip(self.rng.normal(0.0, 0.3, 13), -1.0, 1.0)
            action[12] = 1.0  # the gripper stays closed
            state = np.empty(size)
            if record:
                mujoco.mj_getState(self.model, self.data, state, spec)
            t = time.perf_counter()
            self.env.act(action)
            elapsed += time.perf_counter() - t
            self.steps_left -= 1
            if record:
                recorded.append((state, self.data.ctrl.copy()))
        return elapsed / steps, recorded

    def physics(self, recorded: list[tuple[NDArray[Any], NDArray[Any]]], substeps: int) -> float:
        """Seconds per step of the raw substeps from each recorded state, torques held."""
        spec = mujoco.mjtState.mjSTATE_PHYSICS
        elapsed = 0.0
        for state, ctrl in recorded:
            mujoco.mj_setState(self.model, self.data, state, spec)
            self.data.ctrl[:] = ctrl
            t = time.perf_counter()
            for _ in range(substeps):
                mujoco.mj_step1(self.model, self.data)
                mujoco.mj_step2(self.model, self.data)
            elapsed += time.perf_counter() - t
        return elapsed / len(recorded)


def run_env_benchmark(
    steps: int = 2000, task: str = "lever", candidates: str = "", seed: int = 0, repeats: int = 8
) -> EnvBenchResult:
    """Time ``steps`` env steps of each path in ``repeats`` interleaved rounds."""
    from grasp_affordance.envs import default_candidates_path

    if task not in TASK_ENVS:
        raise InputError(f"unknown task {task!r}; valid: {', '.join(TASK_ENVS)}")
    if steps < repeats or repeats < 1:
        raise InputError(f"need steps >= repeats >= 1, got {steps} and {repeats}")
    starts = CandidateSet.load(candidates or default_candidates_path(task))
    lean = _Stepper(task, "lean", starts, seed)
    reference = _Stepper(task, "robosuite", starts, seed)
    substeps = lean.env._substeps
    chunk = steps // repeats
    # Each path's seconds per step, round by round, under the field its median [ms] goes to.
    rounds: dict[str, list[float]] = {"lean_ms": [], "robosuite_ms": [], "physics_ms": []}
    try:
        lean.chunk(min(chunk, 50))  # compiles the controller's kernels
        for _ in range(repeats):
            seconds, recorded = lean.chunk(chunk, record=True)
            rounds["lean_ms"].append(seconds)
            rounds["physics_ms"].append(lean.physics(recorded, substeps))
            rounds["robosuite_ms"].append(reference.chunk(chunk)[0])
            # The physics replay moved the lean env's state: start its next round from a fresh episode.
            lean.steps_left = 0
    finally:
        lean.env.close()
        reference.env.close()
    ms = {k: 1e3 * statistics.median(v) for k, v in rounds.items()}
    return EnvBenchResult(task=task, steps=chunk * repeats, substeps=substeps, **ms)


def physics_ms(task: str, candidates: CandidateSet, seed: int = 0, steps: int = 300) -> float:
    """The raw physics of one lean env step [ms], timed as ``run_env_benchmark`` does over ``steps`` steps."""
    lean = _Stepper(task, "lean", candidates, seed)
    try:
        lean.chunk(50)  # compiles the controller's kernels
        return 1e3 * lean.physics(lean.chunk(steps, record=True)[1], lean.env._substeps)
    finally:
        lean.env.close()


__all__ = ["TARGET_RATIO", "EnvBenchResult", "physics_ms", "run_env_benchmark"]
