"""MiniGrid FourRooms for the initiation-set accuracy experiment."""

from hrl.fourrooms.domain import (
    ENCODINGS,
    N_ACTIONS,
    OBS_MODES,
    Encoding,
    FourRoomsConfig,
    FourRoomsDomain,
    ObsMode,
    step_poses,
)
from hrl.fourrooms.layout import DIRECTIONS, OPTION_NAMES, ROOM_CENTRES, FourRoomsLayout, load_layout
from hrl.fourrooms.oracle import distances_to, shortest_path_actions
from hrl.fourrooms.render import IMAGE_SIZE, PoseImages, resize_bilinear, to_observation

__all__ = [
    "DIRECTIONS",
    "ENCODINGS",
    "IMAGE_SIZE",
    "N_ACTIONS",
    "OBS_MODES",
    "OPTION_NAMES",
    "ROOM_CENTRES",
    "Encoding",
    "FourRoomsConfig",
    "FourRoomsDomain",
    "FourRoomsLayout",
    "ObsMode",
    "PoseImages",
    "distances_to",
    "load_layout",
    "resize_bilinear",
    "shortest_path_actions",
    "step_poses",
    "to_observation",
]
