"""``ArticulatedEnv``: the robosuite 1.5 environment shared by DOOR, LEVER, SLIDE and the tasks built from a
candidate set.

One Panda (``TactilePandaGripper``, OSC pose with variable kp) and one object at its pose, built by
``compose_task``: a jointed object welded to the world (a ``joint`` task: open it past a threshold) or a rigid
one loose on the table (a ``lift`` task: raise it). The XML is compiled once: resets only call ``sim.reset``
(``hard_reset=False``) and write the start configuration. An episode is started with
``start_episode(arm_qpos)``: reset, write the arm joints and open fingers, re-target the controller (goal =
current pose, nullspace target = ``arm_qpos``), then run the pregrasp steps, which count toward the horizon. Rewards, success and termination follow the paper's code.

With the default ``lean`` controller an env step runs its 25 physics substeps itself (``mj_step1``, the arm and
gripper commands of :mod:`grasp_affordance.envs.osc`, ``mj_step2``) and keeps robosuite's step bookkeeping
(timestep, horizon, ``_post_action``); with ``backend="robosuite"`` robosuite's own step and controller run,
with the fork's torque rate limiter added after them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.robots.robot_model import RobotModel
from robosuite.utils.binding_utils import MjSim

from grasp_affordance.envs.compiled_model import compile_model
from grasp_affordance.envs.controller import ControllerConfig, pregrasp_action
from grasp_affordance.envs.observation import TIP_FORCE_MODES, ObservationReader, TipForces
from grasp_affordance.envs.osc import LeanGripper, LeanOSC
from grasp_affordance.errors import InputError
from grasp_affordance.models import (
    FINGER_OPEN_QPOS,
    GRIP_SITE_NAME,
    ROBOT_NAME,
    TACTILE_GRIPPER_NAME,
    TaskArena,
    compose_task,
)
from grasp_affordance.models.scene_object import SceneObject
from grasp_affordance.vocabulary import REWARD_NAMES, RewardName, check_one_of

Measure = Literal["joint", "lift"]
"""What a task's object coordinate q is: the object joint's position ([rad] hinge, [m] slide), or for a loose
rigid object the height [m] of its root body above where it rests at the start."""
MEASURES: tuple[Measure, ...] = ("joint", "lift")


@dataclass(frozen=True)
class TaskSpec:
    """What makes a task: its object, what its coordinate q measures, when it is solved, the dense goal."""

    name: str
    """Task name (``"door"``, ``"lever"``, ``"slide"``, ``"candidates"``)."""
    make_object: Callable[[], SceneObject]
    """Builds the task's object at its pose."""
    success_threshold: float
    """Success when q passes this, going from q's rest value (0 for a joint, clipped into its range; 0 for a
    lift) toward it: [rad] hinge, [m] slide or lift height."""
    dense_goal: float
    """The value of q the dense reward ``-|goal - q|`` aims at (same unit)."""
    measure: Measure = "joint"
    """``joint`` (the object's joint, an articulated object welded to the world) or ``lift`` (a rigid object
    loose on a free joint; q is its height above its start)."""

    def __post_init__(self) -> None:
        check_one_of("task measure", self.measure, MEASURES)
        if not (np.isfinite(self.success_threshold) and np.isfinite(self.dense_goal)):
            raise InputError(
                f"success_threshold and dense_goal must be finite, got {self.success_threshold!r}, "
                f"{self.dense_goal!r}"
            )
        if self.measure == "lift" and not self.success_threshold > 0:
            raise InputError(f"a lift task's success height must be > 0 m, got {self.success_threshold!r}")


def joint_rest(joint_range: tuple[float, float]) -> float:
    """Where an object joint rests at a task's start: position 0, clipped into ``joint_range``."""
    lo, hi = joint_range
    return float(min(max(0.0, lo), hi))


def default_success_threshold(joint_range: tuple[float, float]) -> float:
    """Halfway from the joint's rest position to its farther limit ([rad] hinge, [m] slide)."""
    lo, hi = joint_range
    rest = joint_rest(joint_range)
    far = hi if hi - rest >= rest - lo else lo
    return rest + 0.5 * (far - rest)


def opening_direction(obj: SceneObject, threshold: float) -> float:
    """+1 when opening ``obj``'s joint toward the success ``threshold`` raises q, -1 when it lowers it (a threshold
    below the joint's rest); ``InputError`` naming the valid values unless ``threshold`` lies inside the joint's
    range and off its rest (and for an object without a joint)."""
    if obj.joint_range is None:
        raise InputError(f"object {obj.name!r} has no joint for a joint task; a rigid object lifts")
    lo, hi = obj.joint_range
    rest = joint_rest(obj.joint_range)
    unit = "rad" if obj.joint_kind == "hinge" else "m"
    if not (lo < threshold < hi) or threshold == rest:
        raise InputError(
            f"success threshold {threshold:g} {unit} does not fit joint {obj.joint_name!r}: give a value in "
            f"({lo:g}, {hi:g}) {unit} other than its rest position {rest:g} (default "
            f"{default_success_threshold(obj.joint_range):g})"
        )
    return 1.0 if threshold > rest else -1.0


@dataclass(frozen=True)
class EnvConfig:
    """Episode settings of the tasks (the paper's values by default)."""

    reward: RewardName = "progress"
    """``"progress"`` (1 on success steps, else the clipped gain over the episode's running max of q) or
    ``"dense"`` (``-|goal - q|``)."""
    horizon: int = 250
    """Env steps per episode, the pregrasp steps included."""
    pregrasp_steps: int = 10
    """Steps at the start of each episode that close the gripper while holding the pose."""
    joint_limit_margin_rad: float = 0.1
    """The episode fails when an arm joint comes this close to one of its limits [rad]."""
    progress_clip: float = 0.5
    """Upper clip of the per-step progress reward."""
    control_freq: int = 20
    """Env steps per second [Hz]; the physics runs at 500 Hz."""
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    """Arm controller and action scaling."""
    tip_forces: TipForces = "symlog"
    """Fingertip forces in the observation: ``symlog`` of newtons (bounded network inputs; see
    ``grasp_affordance.envs.observation``) or ``raw`` newtons as the authors fed them."""

    def __post_init__(self) -> None:
        check_one_of("reward", self.reward, REWARD_NAMES)
        if not 0 <= self.pregrasp_steps < self.horizon:
            raise InputError(
                f"need 0 <= pregrasp_steps < horizon, got {self.pregrasp_steps} and {self.horizon}"
            )
        if not self.joint_limit_margin_rad >= 0:
            raise InputError(f"joint_limit_margin_rad must be >= 0, got {self.joint_limit_margin_rad!r}")
        if not self.progress_clip > 0:
            raise InputError(f"progress_clip must be > 0, got {self.progress_clip!r}")
        check_one_of("tip_forces", self.tip_forces, TIP_FORCE_MODES)
        if self.control_freq <= 0 or 500 % self.control_freq:
            raise InputError(f"control_freq must divide the 500 Hz physics rate, got {self.control_freq!r}")


@dataclass(frozen=True)
class StepOutcome:
    """What one env step did to the task."""

    reward: float
    """Reward of the step."""
    success: bool
    """Object coordinate beyond the task's threshold."""
    joint_limit_hit: bool
    """An arm joint within the margin of its limit (a failure)."""
    object_qpos: float
    """Object coordinate after the step (joint position, or lift height [m])."""
    horizon_reached: bool
    """The episode used all its steps."""


def _no_robot_only_model(self: RobotModel, mujoco_model: Any = None) -> None:
    """Stands in for ``RobotModel.set_mujoco_model`` while the task's robots load (see ``_load_robots``)."""


class ArticulatedEnv(ManipulationEnv):  # type: ignore[misc]
    """robosuite task env for one object (jointed, or loose to lift); see the module docstring for the episode
    protocol."""

    def __init__(self, spec: TaskSpec, config: EnvConfig | None = None) -> None:
        self.task_spec = spec
        self.config = config or EnvConfig()
        self.obj = spec.make_object()
        self._opening = 1.0 if spec.measure == "lift" else opening_direction(self.obj, spec.success_threshold)
        """+1 when opening raises q, -1 when it lowers it (a joint whose threshold lies below its rest)."""
        self._q_max = 0.0
        self.last_outcome: StepOutcome | None = None
        super().__init__(
            robots=ROBOT_NAME,
            gripper_types=TACTILE_GRIPPER_NAME,
            controller_configs=self.config.controller.robosuite_config(),
            initialization_noise=None,
            use_camera_obs=False,
            has_renderer=False,
            has_offscreen_renderer=False,
            control_freq=self.config.control_freq,
            horizon=self.config.horizon,
            ignore_done=False,
            hard_reset=False,
        )
        # As in the paper's runs: resets never randomise (robosuite would otherwise draw zero-magnitude
        # joint noise from NumPy's global generator on every reset).
        self.deterministic_reset = True

    # robosuite hooks
    def _load_model(self) -> None:
        super()._load_model()
        self.model = compose_task(
            TaskArena(self.obj.table),
            self.robots[0].robot_model,
            self.obj,
            free_object=self.task_spec.measure == "lift",
        )

    def _load_robots(self) -> None:
        # robosuite also compiles each robot's model on its own (for whole-body IK, which these tasks never use):
        # about a second of mesh processing per env. The compile is skipped for this call only.
        compile_alone = RobotModel.set_mujoco_model
        RobotModel.set_mujoco_model = _no_robot_only_model  # type: ignore[method-assign]
        try:
            super()._load_robots()
        finally:
            RobotModel.set_mujoco_model = compile_alone  # type: ignore[method-assign]

    def _initialize_sim(self, xml_string: str | None = None) -> None:
        # robosuite's own, with the model from the compiled-model cache.
        xml = xml_string or self.model.get_xml()
        for processor in self._xml_processors:
            xml = processor(xml)
        self.sim = MjSim(compile_model(xml))
        self.sim.forward()
        self.initialize_time(self.control_freq)

    def _setup_references(self) -> None:
        super()._setup_references()
        raw = self.sim.model._model
        self.reader = ObservationReader(raw, self.obj, self.config.tip_forces, self.task_spec.measure)
        arm = self.robots[0]
        self.arm_qpos_adr = np.asarray(arm._ref_joint_pos_indexes, dtype=np.int64)
        self.arm_limits_rad = np.array([raw.jnt_range[j] for j in arm._ref_joint_indexes], dtype=np.float64)
        self.finger_qpos_adr = np.asarray(arm._ref_gripper_joint_pos_indexes["right"], dtype=np.int64)
        names = arm._ref_actuators_indexes_dict
        arm_actuators = tuple(raw.actuator(int(i)).name for i in names["right"])
        self.osc = LeanOSC(
            raw,
            site_name=GRIP_SITE_NAME,
            # robosuite's controller frame: the arm's mount site ``<prefix>right_center``.
            base_site_name=f"{arm.robot_model.naming_prefix}right_center",
            joint_names=tuple(raw.joint(int(j)).name for j in arm._ref_joint_indexes),
            actuator_names=arm_actuators,
            config=self.config.controller,
        )
        """The lean arm controller (used with the ``lean`` backend)."""
        self.gripper_command = LeanGripper(
            raw, tuple(raw.actuator(int(i)).name for i in names["right_gripper"])
        )
        self._substeps = int(self.control_timestep / self.model_timestep)

    def _setup_observables(self) -> OrderedDict[str, Any]:
        # The observation is read directly from MuJoCo's arrays (``observation``); robosuite's observables
        # would be refreshed every physics substep for nothing.
        return OrderedDict()

    def _pre_action(self, action: ArrayLike, policy_step: bool = False) -> None:
        # robosuite backend: robosuite's controller writes the clipped torques, then the fork's rate limit (the
        # lean controller's limiter, which that backend leaves otherwise unused).
        super()._pre_action(action, policy_step)
        limiter = self.osc.rate_limiter
        if limiter is not None:
            ctrl = self.sim.data._data.ctrl
            ctrl[self.osc.actuators] = limiter(ctrl[self.osc.actuators])

    def _advance(self, action: NDArray[np.float64]) -> None:
        """One env step from a robosuite action, with the configured controller: robosuite's ``step``, or its
        bookkeeping around the lean controller's substeps."""
        if self.config.controller.backend == "robosuite":
            self.step(action)
            return
        if self.done:
            raise ValueError("executing action in terminated episode")
        self.timestep += 1
        model, data = self.sim.model._model, self.sim.data._data
        for i in range(self._substeps):
            mujoco.mj_step1(model, data)
            if i == 0:
                self.osc.set_goal(data, action)
                self.gripper_command.set_goal(data, float(action[-1]))
            self.osc.apply(data)
            mujoco.mj_step2(model, data)
        self.cur_time += self.control_timestep
        self._post_action(action)

    def reward(self, action: ArrayLike | None = None) -> float:
        """Reward of the current state against the running max of the opening (not updated here)."""
        q = self.object_qpos
        if self.config.reward == "dense":
            return -abs(self.task_spec.dense_goal - q)
        if self._check_success():
            return 1.0
        return float(np.clip(max(0.0, self._opening * q - self._q_max), 0.0, self.config.progress_clip))

    def _check_success(self) -> bool:
        q = self.object_qpos
        if self.task_spec.measure == "lift":
            return q >= self.task_spec.success_threshold
        return self._opening * q > self._opening * self.task_spec.success_threshold

    def _post_action(self, action: ArrayLike) -> tuple[float, bool, dict[str, Any]]:
        reward, done, info = super()._post_action(action)
        q = self.object_qpos
        self._q_max = max(self._q_max, self._opening * q)
        self.last_outcome = StepOutcome(
            reward=float(reward),
            success=self._check_success(),
            joint_limit_hit=self.joint_limit_hit(),
            object_qpos=q,
            horizon_reached=bool(done),
        )
        return reward, done, info

    # task API
    @property
    def object_qpos(self) -> float:
        """The object coordinate q: joint position ([rad] hinge, [m] slide) or lift height [m]."""
        return self.reader.object_coordinate(self.sim.data._data)

    @property
    def running_max_qpos(self) -> float:
        """Largest opening of the episode so far, q times the opening direction (+1 or -1; the progress
        reward's reference)."""
        return self._q_max

    def joint_limit_hit(self) -> bool:
        """Whether an arm joint is within ``joint_limit_margin_rad`` of a limit."""
        q = self.sim.data._data.qpos[self.arm_qpos_adr]
        m = self.config.joint_limit_margin_rad
        return bool(np.any(q < self.arm_limits_rad[:, 0] + m) or np.any(q > self.arm_limits_rad[:, 1] - m))

    def observation(self) -> NDArray[np.float32]:
        """The 51-D observation (see ``grasp_affordance.envs.observation``)."""
        return self.reader.read(self.sim.data._data)

    def place(self, arm_qpos: ArrayLike) -> None:
        """Reset the sim and put the arm at ``arm_qpos`` [rad] with open fingers, at rest, controller re-targeted."""
        q = np.asarray(arm_qpos, dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise InputError(f"arm_qpos must be 7 finite joint angles [rad], got shape {q.shape}")
        self.reset()
        model, data = self.sim.model._model, self.sim.data._data
        data.qpos[self.arm_qpos_adr] = q
        data.qpos[self.finger_qpos_adr] = FINGER_OPEN_QPOS
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        self.osc.reset(data, q)  # the robosuite backend uses its rate limiter (see ``_pre_action``)
        if self.config.controller.backend == "lean":
            self.gripper_command.reset()
        else:
            arm = self.robots[0]
            arm.part_controllers["right"].update_initial_joints(q)
            arm.gripper["right"].current_action = np.zeros(arm.gripper["right"].dof)
        self._q_max = self._opening * self.object_qpos
        self.last_outcome = None

    def start_episode(self, arm_qpos: ArrayLike) -> None:
        """``place`` the arm, then run the pregrasp steps (their rewards and outcomes are discarded)."""
        self.place(arm_qpos)
        grip = self.config.controller.to_robosuite(pregrasp_action())
        for _ in range(self.config.pregrasp_steps):
            self._advance(grip)

    def act(self, agent_action: ArrayLike) -> StepOutcome:
        """One env step from an agent action in [-1, 1]^13."""
        self.last_outcome = None
        self._advance(self.config.controller.to_robosuite(agent_action))
        if self.last_outcome is None:
            raise RuntimeError("robosuite stepped without calling _post_action")
        return self.last_outcome


__all__ = [
    "MEASURES",
    "ArticulatedEnv",
    "EnvConfig",
    "Measure",
    "StepOutcome",
    "TaskSpec",
    "default_success_threshold",
    "joint_rest",
    "opening_direction",
]
