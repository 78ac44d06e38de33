"""``ManipulationTaskEnv``: a gymnasium env over one task and its candidate start configurations.

``reset(options={"start": i})`` starts from candidate ``i`` (sampled uniformly with the env's RNG when no start
is given): the arm is put at ``candidates.qpos[i]`` with open fingers and the 10 pregrasp steps close the
gripper. Observations are the 51-D vectors of ``grasp_affordance.envs.observation``; actions are 13-D in
[-1, 1] (``grasp_affordance.envs.controller``). An episode terminates on success or when an arm joint comes
within 0.1 rad of a limit (a failure), and is truncated at the 250-step horizon (pregrasp steps included):
240 ``step`` calls, the registered ids' ``spec.max_episode_steps``. With a ``config`` of another horizon, pass
``gym.make(..., max_episode_steps=agent_steps(config))`` so that gymnasium's TimeLimit agrees.
``info`` carries ``start``, ``success`` (also as ``is_success``, which SB3 and gymnasium-robotics read),
``object_qpos`` and ``joint_limit_hit``. ``step`` outside an episode raises :class:`EpisodeOverError`, a
``gymnasium.error.ResetNeeded``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from grasp_affordance.envs.articulated import ArticulatedEnv, EnvConfig, StepOutcome
from grasp_affordance.envs.candidates_task import DEFAULT_LIFT_HEIGHT_M, fitted_task
from grasp_affordance.envs.controller import ACTION_DIM
from grasp_affordance.envs.frames import CameraConfig, FrameRenderer
from grasp_affordance.envs.observation import OBS_DIM
from grasp_affordance.envs.registration import default_candidates_path
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.vocabulary import CANDIDATES_TASK, RewardName


class EpisodeOverError(InputError, gymnasium.error.ResetNeeded):
    """``step`` after the episode ended (or before any ``reset``): gymnasium's ``ResetNeeded``, and ours."""


class ManipulationTaskEnv(gymnasium.Env[NDArray[np.float32], NDArray[np.float32]]):
    """gymnasium face of a DOOR / LEVER / SLIDE robosuite env, or of the task a candidate set's object makes."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": EnvConfig().control_freq}  # noqa: RUF012 (gymnasium's class attribute)

    def __init__(
        self,
        task: str,
        candidates: CandidateSet | str | Path | None = None,
        reward: RewardName = "progress",
        config: EnvConfig | None = None,
        success_threshold: float | None = None,
        lift_height_m: float = DEFAULT_LIFT_HEIGHT_M,
        render_mode: str | None = None,
        camera: CameraConfig | None = None,
    ) -> None:
        """``task``: a built-in task, whose set must be of its object at its pose over its table, or
        ``"candidates"``, the task the set's own object makes (``grasp_affordance.envs.candidates_task``; then
        ``success_threshold`` [rad or m] and ``lift_height_m`` [m] set its success test);
        ``candidates``: a set or a ``.npz`` path (default for a built-in task: its shipped set);
        ``reward``: ``"progress"`` or ``"dense"``, used when ``config`` is not given; ``render_mode``: None or
        ``"rgb_array"`` (``render()`` returns the frame of ``camera``, see ``grasp_affordance.envs.frames``)."""
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.camera = camera or CameraConfig()
        """Image size and viewing direction of ``render()``."""
        self._frames: FrameRenderer | None = None
        env_config = config or EnvConfig(reward=reward)
        if task == CANDIDATES_TASK and candidates is None:
            raise InputError(
                f"task {CANDIDATES_TASK!r} is made from a candidate set: pass candidates=PATH.npz or a CandidateSet"
            )
        self.candidates, where = _load_candidates(task, candidates)
        spec = fitted_task(task, self.candidates, where, success_threshold, lift_height_m)
        self.robosuite_env = ArticulatedEnv(spec, env_config)
        self.task = task
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)
        self.start_index: int | None = None
        self._done = True

    @property
    def sim(self) -> Any:
        """robosuite's ``MjSim`` of the task (``.model._model`` / ``.data._data`` are the raw MuJoCo ones)."""
        return self.robosuite_env.sim

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        # Options are checked before anything changes (the seed included), so a refused reset leaves the env
        # exactly as it was.
        opts = dict(options or {})
        unknown = sorted(set(opts) - {"start"})
        if unknown:
            raise InputError(f"unknown reset options {unknown}; the only option is 'start'")
        start = opts.get("start")
        if start is not None and (
            isinstance(start, bool)
            or not isinstance(start, int | np.integer)
            or not 0 <= start < len(self.candidates)
        ):
            raise InputError(f"start must be an integer in [0, {len(self.candidates)}), got {start!r}")
        super().reset(seed=seed)
        if start is None:
            start = int(self.np_random.integers(len(self.candidates)))
        self.start_index = int(start)
        self.robosuite_env.start_episode(self.candidates.qpos[self.start_index])
        self._done = False
        env = self.robosuite_env
        info = self._info(env._check_success(), env.joint_limit_hit(), env.object_qpos)
        return env.observation(), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._done:
            raise EpisodeOverError("the episode is over (or never started); call reset() before step()")
        outcome: StepOutcome = self.robosuite_env.act(action)
        terminated = outcome.success or outcome.joint_limit_hit
        truncated = outcome.horizon_reached and not terminated
        self._done = terminated or truncated
        info = self._info(outcome.success, outcome.joint_limit_hit, outcome.object_qpos)
        return self.robosuite_env.observation(), outcome.reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        """The current frame ``(height, width, 3)`` uint8 with ``render_mode="rgb_array"``; None without one."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; make the env with render_mode='rgb_array'"
            )
            return None
        env = self.robosuite_env
        if self._frames is None:
            self._frames = FrameRenderer(
                env.sim.model._model, env.reader.object_body_id, env.reader.grip_site_id, self.camera
            )
        return self._frames.render(env.sim.data._data)

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        self.robosuite_env.close()

    def _info(self, success: bool, joint_limit_hit: bool, object_qpos: float) -> dict[str, Any]:
        return {
            "start": self.start_index,
            "success": bool(success),
            # The key Stable-Baselines3's EvalCallback and gymnasium-robotics read.
            "is_success": bool(success),
            "object_qpos": float(object_qpos),
            "joint_limit_hit": bool(joint_limit_hit),
        }


def _load_candidates(task: str, candidates: CandidateSet | str | Path | None) -> tuple[CandidateSet, str]:
    """The set, and how an error names it."""
    if isinstance(candidates, CandidateSet):
        return candidates, "the given candidate set"
    path = Path(candidates) if candidates is not None else default_candidates_path(task)
    if candidates is None and not path.is_file():
        raise InputError(
            f"no candidate set for task {task!r} at {str(path)!r}; generate it or pass candidates=PATH"
        )
    return CandidateSet.load(path), f"candidate set {str(candidates or path)!r}"


__all__ = ["EpisodeOverError", "ManipulationTaskEnv"]
