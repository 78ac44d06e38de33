"""Where the task camera stands: on the robot's side of the object, where the part the robot grasps faces, for
the built-in objects and a user's drawer alike."""

from __future__ import annotations

import ctypes.util

import mujoco
import numpy as np
import pytest

from grasp_affordance.envs import CameraConfig, FrameRenderer, ManipulationTaskEnv
from grasp_affordance.envs.frames import robot_side_azimuth_deg
from grasp_affordance.errors import InputError
from grasp_affordance.models.robot import BASE_POS_WORLD

HEADLESS_GL = bool(ctypes.util.find_library("OSMesa") or ctypes.util.find_library("EGL"))
TURN = CameraConfig().robot_side_turn_deg
# docs/examples/cabinet.xml placed as in the README's tutorial: the drawer's origin, and its bar handle 0.185 m
# in front of it along -x, facing the robot.
DRAWER = np.array([-0.05, -0.1, 0.87])
HANDLE_X = -0.05 - 0.185


def camera_position(lookat: np.ndarray, azimuth_deg: float, config: CameraConfig) -> np.ndarray:
    """Where MuJoCo itself puts the free camera (the middle of its two eyes), at the closest distance."""
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.azimuth, camera.elevation, camera.distance = (
        azimuth_deg,
        config.elevation_deg,
        config.min_distance_m,
    )
    scene = mujoco.MjvScene(model, maxgeom=1)
    everything = mujoco.mjtCatBit.mjCAT_ALL
    mujoco.mjv_updateScene(model, mujoco.MjData(model), mujoco.MjvOption(), None, camera, everything, scene)
    return 0.5 * (scene.camera[0].pos + scene.camera[1].pos)


def test_the_camera_stands_on_the_robots_side_turned_off_the_line_to_it() -> None:
    config = CameraConfig()
    # The built-in door, lever and slide, the tutorial's drawer, and places all around the robot.
    parts = [
        np.array([-0.2, -0.35, 1.1]),
        np.array([-0.6, -0.5, 1.325]),
        np.array([-0.4, -0.5, 0.86]),
        DRAWER,
    ]
    parts += [
        BASE_POS_WORLD + np.array([0.6 * np.cos(a), 0.6 * np.sin(a), 0.0])
        for a in np.linspace(0, 2 * np.pi, 9)[:-1]
    ]
    for part in parts:
        camera = camera_position(part, robot_side_azimuth_deg(part, BASE_POS_WORLD, TURN), config)
        seen_from, robot = (camera - part)[:2], (BASE_POS_WORLD - part)[:2]
        cos_off = seen_from @ robot / np.linalg.norm(seen_from) / np.linalg.norm(robot)
        assert cos_off == pytest.approx(np.cos(np.radians(TURN)))  # the robot's side, TURN off its line
        assert np.cross(robot, seen_from) < 0  # turned clockwise, seen from above
        assert camera[2] > part[2]  # looking down on it


def test_a_drawer_that_faces_the_robot_is_seen_from_its_front() -> None:
    config = CameraConfig()
    camera = camera_position(DRAWER, robot_side_azimuth_deg(DRAWER, BASE_POS_WORLD, TURN), config)
    assert camera[0] < HANDLE_X  # in front of the handle, not behind the cabinet
    # The fixed direction every task had before stood behind it.
    assert camera_position(DRAWER, 240.0, config)[0] > DRAWER[0] + 0.15
    with pytest.raises(InputError, match="robot_side_turn_deg must lie within"):
        CameraConfig(robot_side_turn_deg=90.0)


@pytest.mark.skipif(
    not HEADLESS_GL, reason="needs libOSMesa or libEGL (scripts/setup.sh installs libosmesa6)"
)
def test_the_renderer_aims_from_the_robots_side_unless_given_an_azimuth() -> None:
    env = ManipulationTaskEnv("door")
    task = env.robosuite_env
    model, data = task.sim.model._model, task.sim.data._data
    try:
        env.reset(seed=0, options={"start": 0})
        for azimuth, expected in ((None, None), (123.0, 123.0)):
            camera = CameraConfig(width=32, height=24, azimuth_deg=azimuth)
            frames = FrameRenderer(model, task.reader.object_body_id, task.reader.grip_site_id, camera)
            try:
                frames.render(data)
                part = data.xpos[task.reader.object_body_id]
                wanted = robot_side_azimuth_deg(part, BASE_POS_WORLD, TURN) if expected is None else expected
                assert frames.camera.azimuth == pytest.approx(wanted)
            finally:
                frames.close()
    finally:
        env.close()
