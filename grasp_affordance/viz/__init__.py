"""Rerun views (layer 6): scene meshes, gripper markers and the arm's link meshes in the tasks' world frame."""

from grasp_affordance.viz.scene_log import (
    FIXED_RGB,
    MOVING_RGB,
    WORLD,
    ArmLogger,
    gripper_strips,
    log_grasps,
    log_meshes,
    log_points,
    moving_colors,
    open_recording,
    probability_colors,
)

__all__ = [
    "FIXED_RGB",
    "MOVING_RGB",
    "WORLD",
    "ArmLogger",
    "gripper_strips",
    "log_grasps",
    "log_meshes",
    "log_points",
    "moving_colors",
    "open_recording",
    "probability_colors",
]
