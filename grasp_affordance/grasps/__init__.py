"""Grasp pipeline, layer 2: surface clouds, GPG local frames and hand search, the exact Panda-hand check, and
the candidate-set generator (grasps x diverse collision-free IK solutions)."""

from grasp_affordance.grasps.candidates import FORMAT_VERSION, CandidateSet
from grasp_affordance.grasps.cloud_object import ArmPointCheck, PointCloudObject
from grasp_affordance.grasps.generate import CandidateConfig, GenerationStats, Progress, generate_candidates
from grasp_affordance.grasps.hand import (
    JAW_FLIP,
    HandCollisionChecker,
    HandPart,
    PandaHand,
    gpg_to_site,
    load_panda_hand,
)
from grasp_affordance.grasps.hand_search import SlabHands, search_hands
from grasp_affordance.grasps.local_frame import LocalFrames, estimate_local_frames, hand_orientations
from grasp_affordance.grasps.pointcloud import (
    MISSING_OPEN3D,
    POINT_CLOUD_SUFFIXES,
    PointCloud,
    load_point_cloud,
    orient_outward,
    sample_grasps_from_points,
)
from grasp_affordance.grasps.sampler import (
    Grasps,
    GraspSamplerConfig,
    GraspStats,
    sample_grasps,
    search_grasps,
)
from grasp_affordance.grasps.surface import (
    GEOM_KINDS,
    SurfaceCloud,
    object_meshes,
    sample_surface,
    voxel_downsample,
)

__all__ = [
    "FORMAT_VERSION",
    "GEOM_KINDS",
    "JAW_FLIP",
    "MISSING_OPEN3D",
    "POINT_CLOUD_SUFFIXES",
    "ArmPointCheck",
    "CandidateConfig",
    "CandidateSet",
    "GenerationStats",
    "GraspSamplerConfig",
    "GraspStats",
    "Grasps",
    "HandCollisionChecker",
    "HandPart",
    "LocalFrames",
    "PandaHand",
    "PointCloud",
    "PointCloudObject",
    "Progress",
    "SlabHands",
    "SurfaceCloud",
    "estimate_local_frames",
    "generate_candidates",
    "gpg_to_site",
    "hand_orientations",
    "load_panda_hand",
    "load_point_cloud",
    "object_meshes",
    "orient_outward",
    "sample_grasps",
    "sample_grasps_from_points",
    "sample_surface",
    "search_grasps",
    "search_hands",
    "voxel_downsample",
]
