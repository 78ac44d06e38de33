"""Layer 3, the tasks: robosuite 1.5 environments DOOR, LEVER and SLIDE and the task any candidate set makes of
its own object, with their gymnasium ids (``grasp_affordance/Door-v0``, ``…/Lever-v0``, ``…/Slide-v0``,
``…/FromCandidates-v0``), registered on import."""

from grasp_affordance.envs.articulated import (
    MEASURES,
    ArticulatedEnv,
    EnvConfig,
    Measure,
    StepOutcome,
    TaskSpec,
    joint_rest,
)
from grasp_affordance.envs.candidates_task import (
    DEFAULT_LIFT_HEIGHT_M,
    candidates_task,
    check_builtin_candidates,
    default_success_threshold,
    task_of_candidates,
)
from grasp_affordance.envs.controller import (
    ACTION_DIM,
    BACKENDS,
    DELTA_POSE,
    FORK_TORQUE_RATE_LIMIT,
    GRIPPER,
    STIFFNESS,
    ControllerConfig,
    TorqueRateLimiter,
    pregrasp_action,
)
from grasp_affordance.envs.door import DOOR_TASK, DoorEnv
from grasp_affordance.envs.frames import CameraConfig, FrameRenderer
from grasp_affordance.envs.gym_env import EpisodeOverError, ManipulationTaskEnv
from grasp_affordance.envs.lever import LEVER_TASK, LeverEnv
from grasp_affordance.envs.observation import (
    OBS_DIM,
    OBSERVATION_LAYOUT,
    PROPRIO_DIM,
    TIP_FORCE_MODES,
    TIP_FORCE_SENSORS,
    TIP_FORCES,
    ObservationReader,
    TipForces,
    arm_qpos_from_obs,
    symlog,
    tip_forces_newton,
)
from grasp_affordance.envs.osc import NULLSPACE_KP, LeanGripper, LeanOSC
from grasp_affordance.envs.registration import (
    ENV_IDS,
    FROM_CANDIDATES_ENV_ID,
    TASK_ENVS,
    TASK_NAMES,
    TASK_SPECS,
    TaskEnvFactory,
    agent_steps,
    default_candidates_path,
    register_envs,
    task_env_class,
)
from grasp_affordance.envs.slide import SLIDE_TASK, SlideEnv

register_envs()

__all__ = [
    "ACTION_DIM",
    "BACKENDS",
    "DEFAULT_LIFT_HEIGHT_M",
    "DELTA_POSE",
    "DOOR_TASK",
    "ENV_IDS",
    "FORK_TORQUE_RATE_LIMIT",
    "FROM_CANDIDATES_ENV_ID",
    "GRIPPER",
    "LEVER_TASK",
    "MEASURES",
    "NULLSPACE_KP",
    "OBSERVATION_LAYOUT",
    "OBS_DIM",
    "PROPRIO_DIM",
    "SLIDE_TASK",
    "STIFFNESS",
    "TASK_ENVS",
    "TASK_NAMES",
    "TASK_SPECS",
    "TIP_FORCES",
    "TIP_FORCE_MODES",
    "TIP_FORCE_SENSORS",
    "ArticulatedEnv",
    "CameraConfig",
    "ControllerConfig",
    "DoorEnv",
    "EnvConfig",
    "EpisodeOverError",
    "FrameRenderer",
    "LeanGripper",
    "LeanOSC",
    "LeverEnv",
    "ManipulationTaskEnv",
    "Measure",
    "ObservationReader",
    "SlideEnv",
    "StepOutcome",
    "TaskEnvFactory",
    "TaskSpec",
    "TipForces",
    "TorqueRateLimiter",
    "agent_steps",
    "arm_qpos_from_obs",
    "candidates_task",
    "check_builtin_candidates",
    "default_candidates_path",
    "default_success_threshold",
    "joint_rest",
    "pregrasp_action",
    "register_envs",
    "symlog",
    "task_env_class",
    "task_of_candidates",
    "tip_forces_newton",
]
