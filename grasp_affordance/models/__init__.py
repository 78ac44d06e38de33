"""Layer 1, the world as data: SE(3) helpers, the task objects and their collision geometry, the table, the arena,
the tactile Panda gripper and the offline MuJoCo scene."""

from grasp_affordance.models.arena import ROBOT_MOUNT_XPOS_WORLD, TaskArena, compose_task
from grasp_affordance.models.door import DoorObject
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.gripper import TACTILE_GRIPPER_NAME, TactilePandaGripper
from grasp_affordance.models.lever import LEVER_XML, LeverObject
from grasp_affordance.models.mesh_object import (
    MESH_SUFFIXES,
    ConvexDecompositionConfig,
    MeshObject,
    convex_parts,
    default_cache_dir,
)
from grasp_affordance.models.mjcf_object import MJCFObject
from grasp_affordance.models.registry import OBJECT_NAMES, get_object
from grasp_affordance.models.scene import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_OPEN_QPOS,
    GRIP_SITE_NAME,
    HAND_BODY_NAME,
    ROBOT_NAME,
    Contact,
    Scene,
    build_scene,
    robot_contacts,
    set_configuration,
)
from grasp_affordance.models.scene_object import (
    JOINT_KINDS,
    OBJECT_QUAT_WXYZ,
    SceneObject,
    geom_trimesh,
    object_geom_meshes,
)
from grasp_affordance.models.se3 import (
    FloatArray,
    invert,
    make_pose,
    matrix_to_quat,
    pose_error,
    quat_to_matrix,
    rotation_about,
    rotation_angle,
)
from grasp_affordance.models.slide import SLIDE_XML, SlideObject
from grasp_affordance.models.table import (
    DOOR_TABLE,
    LEVER_TABLE,
    SLIDE_TABLE,
    TABLE_BODY_NAME,
    TABLE_GEOM_NAME,
    Table,
)

__all__ = [
    "ARM_JOINT_NAMES",
    "DOOR_TABLE",
    "FINGER_JOINT_NAMES",
    "FINGER_OPEN_QPOS",
    "GRIP_SITE_NAME",
    "HAND_BODY_NAME",
    "JOINT_KINDS",
    "LEVER_TABLE",
    "LEVER_XML",
    "MESH_SUFFIXES",
    "OBJECT_NAMES",
    "OBJECT_QUAT_WXYZ",
    "ROBOT_MOUNT_XPOS_WORLD",
    "ROBOT_NAME",
    "SLIDE_TABLE",
    "SLIDE_XML",
    "TABLE_BODY_NAME",
    "TABLE_GEOM_NAME",
    "TACTILE_GRIPPER_NAME",
    "Contact",
    "ConvexDecompositionConfig",
    "DoorObject",
    "FloatArray",
    "GeomMesh",
    "LeverObject",
    "MJCFObject",
    "MeshObject",
    "Scene",
    "SceneObject",
    "SlideObject",
    "Table",
    "TactilePandaGripper",
    "TaskArena",
    "build_scene",
    "compose_task",
    "convex_parts",
    "default_cache_dir",
    "geom_trimesh",
    "get_object",
    "invert",
    "make_pose",
    "matrix_to_quat",
    "object_geom_meshes",
    "pose_error",
    "quat_to_matrix",
    "robot_contacts",
    "rotation_about",
    "rotation_angle",
    "set_configuration",
]
