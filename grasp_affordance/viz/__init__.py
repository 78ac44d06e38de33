"""Rerun views (layer 6): where a recording goes, scene meshes, gripper markers, the arm's link meshes, the
object with its joint moving, and the live recording of a training run, all in the tasks' world frame."""

from grasp_affordance.viz.object_log import SCENE, ObjectLogger
from grasp_affordance.viz.recording import (
    DEFAULT_VIEWER_URL,
    VIEWER_PORT,
    WORLD,
    check_listening,
    close_recording,
    open_recording,
    viewer_url,
)
from grasp_affordance.viz.scene_log import (
    FIXED_RGB,
    MOVING_RGB,
    ArmLogger,
    gripper_strips,
    log_grasps,
    log_meshes,
    log_points,
    moving_colors,
    probability_colors,
)
from grasp_affordance.viz.training_log import EPISODE_TIMELINE, STEP_TIMELINE, RerunHook

__all__ = [
    "DEFAULT_VIEWER_URL",
    "EPISODE_TIMELINE",
    "FIXED_RGB",
    "MOVING_RGB",
    "SCENE",
    "STEP_TIMELINE",
    "VIEWER_PORT",
    "WORLD",
    "ArmLogger",
    "ObjectLogger",
    "RerunHook",
    "check_listening",
    "close_recording",
    "gripper_strips",
    "log_grasps",
    "log_meshes",
    "log_points",
    "moving_colors",
    "open_recording",
    "probability_colors",
    "viewer_url",
]
