"""Frames of a task: MuJoCo's offscreen renderer with a free camera that frames the object and the hand.

The camera looks at the midpoint of the object's moving body (or loose root body) and the grip site, from far
enough to hold both, at a fixed elevation and from the robot's side of the object, turned off the line between
them (``robot_side_azimuth_deg``): the side a robot grasps an object on faces it (a drawer's front, a door's
handle), so every task, built-in or made from a candidate set, shows what is grasped without a camera of its
own. Rendering needs an OpenGL backend: without a display,
``grasp_affordance.envs.gl_backend`` switches MuJoCo to OSMesa or EGL when the first renderer is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp_affordance.envs.gl_backend import ensure_headless_gl
from grasp_affordance.errors import GraspAffordanceError, InputError
from grasp_affordance.models.robot import BASE_BODY


@dataclass(frozen=True)
class CameraConfig:
    """Image size and viewing direction of task frames."""

    width: int = 480
    """Image width [px]; at most the model's offscreen buffer width (robosuite's arenas: 640)."""
    height: int = 360
    """Image height [px]; at most the model's offscreen buffer height (robosuite's arenas: 480)."""
    azimuth_deg: float | None = None
    """Camera direction about world z [deg] (MuJoCo's free-camera azimuth), or ``None``: from the robot's side of
    the object, ``robot_side_turn_deg`` off the line between them (``robot_side_azimuth_deg``)."""
    robot_side_turn_deg: float = 40.0
    """With ``azimuth_deg`` ``None``: how far the camera turns clockwise (seen from above) off the line from the
    object to the robot [deg]; straight from the robot's side the arm would hide what it grasps."""
    elevation_deg: float = -35.0
    """Camera pitch [deg]; negative looks down."""
    min_distance_m: float = 0.9
    """Closest the camera comes to the point it looks at [m]."""
    spread: float = 2.2
    """Camera distance per metre between object and hand, beyond ``min_distance_m``'s floor."""

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 16):
                raise InputError(f"camera {name} must be an integer >= 16 px, got {value!r}")
        azimuth_ok = self.azimuth_deg is None or np.isfinite(self.azimuth_deg)
        if not (azimuth_ok and -90.0 <= self.elevation_deg <= 90.0):
            raise InputError(
                f"camera azimuth must be None or finite and elevation within [-90, 90] deg, got "
                f"{self.azimuth_deg!r}, {self.elevation_deg!r}"
            )
        if not -90.0 < self.robot_side_turn_deg < 90.0:
            raise InputError(
                "camera robot_side_turn_deg must lie within (-90, 90) deg (further turns leave the robot's side), "
                f"got {self.robot_side_turn_deg!r}"
            )
        if not (self.min_distance_m > 0 and self.spread >= 0):
            raise InputError(
                f"camera min_distance_m must be > 0 and spread >= 0, got {self.min_distance_m!r}, {self.spread!r}"
            )


def robot_side_azimuth_deg(part: ArrayLike, robot: ArrayLike, turn_deg: float) -> float:
    """MuJoCo free-camera azimuth [deg] that puts a camera aimed at ``part`` on the robot's side of it, turned
    ``turn_deg`` clockwise (seen from above) off the line from ``part`` to ``robot`` (positions [m]).

    MuJoCo puts a free camera at ``lookat - distance * (cos el cos az, cos el sin az, sin el)``: it sits in the
    direction ``az + 180°`` from what it looks at.
    """
    p, r = np.asarray(part, dtype=np.float64), np.asarray(robot, dtype=np.float64)
    toward_robot = float(np.degrees(np.arctan2(r[1] - p[1], r[0] - p[0])))
    return (toward_robot - turn_deg + 180.0) % 360.0


class FrameRenderer:
    """RGB frames ``(height, width, 3)`` uint8 of one compiled task model."""

    def __init__(
        self, model: mujoco.MjModel, object_body: int, grip_site: int, config: CameraConfig | None = None
    ) -> None:
        self.config = config or CameraConfig()
        """Image size and viewing direction."""
        buffer = (int(model.vis.global_.offwidth), int(model.vis.global_.offheight))
        if self.config.width > buffer[0] or self.config.height > buffer[1]:
            raise InputError(
                f"frames of {self.config.width}x{self.config.height} px exceed the model's offscreen buffer "
                f"{buffer[0]}x{buffer[1]}; ask for at most that"
            )
        try:
            ensure_headless_gl()
            self._renderer = mujoco.Renderer(model, self.config.height, self.config.width)
        except Exception as exc:  # MuJoCo's GL contexts fail with many types when no backend works
            raise GraspAffordanceError(
                f"MuJoCo could not open an OpenGL context ({type(exc).__name__}: {exc}); without a display, "
                "install Debian's libosmesa6 (scripts/setup.sh does) or set MUJOCO_GL=egl"
            ) from None
        self._object, self._grip = object_body, grip_site
        self._robot = int(model.body(BASE_BODY).id)
        self.camera = mujoco.MjvCamera()
        """The free camera, re-aimed at every frame."""
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        if self.config.azimuth_deg is not None:
            self.camera.azimuth = self.config.azimuth_deg
        self.camera.elevation = self.config.elevation_deg
        # Collision geoms (group 0) coincide with the visual ones (group 1) and would flicker through them.
        self._options = mujoco.MjvOption()
        self._options.geomgroup[0] = 0

    def render(self, data: mujoco.MjData) -> NDArray[np.uint8]:
        """The frame at ``data``'s current kinematics."""
        target = np.asarray(data.xpos[self._object], dtype=np.float64)
        hand = np.asarray(data.site_xpos[self._grip], dtype=np.float64)
        self.camera.lookat[:] = 0.5 * (target + hand)
        if self.config.azimuth_deg is None:
            self.camera.azimuth = robot_side_azimuth_deg(
                target, data.xpos[self._robot], self.config.robot_side_turn_deg
            )
        apart = float(np.linalg.norm(target - hand))
        self.camera.distance = max(self.config.min_distance_m, self.config.spread * apart + 0.5)
        self._renderer.update_scene(data, self.camera, self._options)
        return np.asarray(self._renderer.render(), dtype=np.uint8)

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()


__all__ = ["CameraConfig", "FrameRenderer", "robot_side_azimuth_deg"]
