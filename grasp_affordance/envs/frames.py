"""Frames of a task: MuJoCo's offscreen renderer with a free camera that frames the object and the hand.

The camera looks at the midpoint of the object's moving body (or loose root body) and the grip site, from far
enough to hold both, at a fixed azimuth and elevation; so every task, built-in or made from a candidate set,
gets a useful view without a camera of its own. Rendering needs an OpenGL backend: without a display,
``grasp_affordance.envs.gl_backend`` switches MuJoCo to OSMesa or EGL when the first renderer is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from grasp_affordance.envs.gl_backend import ensure_headless_gl
from grasp_affordance.errors import GraspAffordanceError, InputError


@dataclass(frozen=True)
class CameraConfig:
    """Image size and viewing direction of task frames."""

    width: int = 480
    """Image width [px]; at most the model's offscreen buffer width (robosuite's arenas: 640)."""
    height: int = 360
    """Image height [px]; at most the model's offscreen buffer height (robosuite's arenas: 480)."""
    azimuth_deg: float = 240.0
    """Camera direction about world z [deg] (MuJoCo's free-camera azimuth; 240 looks from in front of the robot,
    on its right, where the tasks' objects stand)."""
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
        if not (np.isfinite(self.azimuth_deg) and -90.0 <= self.elevation_deg <= 90.0):
            raise InputError(
                f"camera azimuth must be finite and elevation within [-90, 90] deg, got {self.azimuth_deg!r}, "
                f"{self.elevation_deg!r}"
            )
        if not (self.min_distance_m > 0 and self.spread >= 0):
            raise InputError(
                f"camera min_distance_m must be > 0 and spread >= 0, got {self.min_distance_m!r}, {self.spread!r}"
            )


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
        self.camera = mujoco.MjvCamera()
        """The free camera, re-aimed at every frame."""
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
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
        apart = float(np.linalg.norm(target - hand))
        self.camera.distance = max(self.config.min_distance_m, self.config.spread * apart + 0.5)
        self._renderer.update_scene(data, self.camera, self._options)
        return np.asarray(self._renderer.render(), dtype=np.uint8)

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()


__all__ = ["CameraConfig", "FrameRenderer"]
