"""Kinematics of the robosuite Panda on Pinocchio: forward kinematics, IK with restarts, collision checks."""

from grasp_affordance.kinematics.collision import CollisionChecker
from grasp_affordance.kinematics.ik import IKConfig, IKResult, diverse_solutions, joint_distance_rad, solve_ik
from grasp_affordance.kinematics.model import MAX_FINGER_OPEN_M, PandaKinematics, as_config, as_pose

__all__ = [
    "MAX_FINGER_OPEN_M",
    "CollisionChecker",
    "IKConfig",
    "IKResult",
    "PandaKinematics",
    "as_config",
    "as_pose",
    "diverse_solutions",
    "joint_distance_rad",
    "solve_ik",
]
