"""Frames of the tasks (``render_mode="rgb_array"``) and the headless choice of MuJoCo's GL backend."""

from __future__ import annotations

import ctypes.util
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from test_candidates_task import block, home_set

from grasp_affordance.cli.main import main
from grasp_affordance.envs import ENV_IDS, FROM_CANDIDATES_ENV_ID, CameraConfig, ManipulationTaskEnv
from grasp_affordance.envs.gl_backend import headless_backend
from grasp_affordance.errors import InputError

HEADLESS_GL = bool(ctypes.util.find_library("OSMesa") or ctypes.util.find_library("EGL"))


def test_no_display_picks_osmesa_then_egl() -> None:
    assert headless_backend({}, lambda name: f"lib{name}.so", "linux") == "osmesa"
    assert headless_backend({}, lambda name: "libEGL.so" if name == "EGL" else None, "linux") == "egl"
    assert headless_backend({}, lambda name: None, "linux") is None


def test_a_display_or_another_system_keeps_mujocos_choice() -> None:
    found = lambda name: f"lib{name}.so"  # noqa: E731
    assert headless_backend({"DISPLAY": ":0"}, found, "linux") is None
    assert headless_backend({"WAYLAND_DISPLAY": "wayland-0"}, found, "linux") is None
    assert headless_backend({}, found, "darwin") is None


def test_render_mode_and_camera_are_checked() -> None:
    with pytest.raises(InputError, match="render_mode must be None or 'rgb_array'"):
        ManipulationTaskEnv("door", render_mode="human")
    with pytest.raises(InputError, match="integer >= 16 px"):
        CameraConfig(width=4)


@pytest.mark.skipif(
    not HEADLESS_GL, reason="needs libOSMesa or libEGL (scripts/setup.sh installs libosmesa6)"
)
def test_every_task_renders_rgb_frames_that_follow_the_state(tmp_path: Path) -> None:
    camera = CameraConfig(width=160, height=120)
    made = [gymnasium.make(ENV_IDS["door"], render_mode="rgb_array", camera=camera)]
    made.append(
        gymnasium.make(
            FROM_CANDIDATES_ENV_ID,
            candidates=home_set(block(tmp_path)),
            render_mode="rgb_array",
            camera=camera,
        )
    )
    try:
        for env in made:
            env.reset(seed=0, options={"start": 0})
            first = env.render()
            assert isinstance(first, np.ndarray) and first.shape == (120, 160, 3) and first.dtype == np.uint8
            assert first.std() > 10  # a scene, not a blank image
            for _ in range(3):
                env.step(np.ones(13, dtype=np.float32))
            after = env.render()
            assert after is not None and np.abs(after.astype(int) - first).mean() > 0.5  # the arm moved
        from mujoco import gl_context

        # Without a display the renderer runs on the headless backend, not on MuJoCo's GLFW default.
        if headless_backend() is not None:
            assert not gl_context.GLContext.__module__.startswith("mujoco.glfw")
    finally:
        for env in made:
            env.close()


def test_render_without_a_mode_is_none() -> None:
    env = ManipulationTaskEnv("lever")
    try:
        env.reset(options={"start": 0})
        assert env.render() is None
    finally:
        env.close()


@pytest.mark.skipif(
    not HEADLESS_GL, reason="needs libOSMesa or libEGL (scripts/setup.sh installs libosmesa6)"
)
def test_view_records_rollout_frames_and_writes_a_picture(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from matplotlib.image import imread
    from rerun.chunk import RrdReader
    from test_candidates_task import drawer
    from test_cli_train import TINY

    path = home_set(drawer(tmp_path)).save(tmp_path / "drawer.npz")
    run = tmp_path / "run"
    assert main(["train", "--candidates", str(path), "--out", str(run), *TINY]) == 0
    out, picture, video = tmp_path / "drawer.rrd", tmp_path / "drawer.png", tmp_path / "drawer.mp4"
    argv = ["view", str(path), "--out", str(out), "--rollouts", "0", "1", "--rollout-steps", "3"]
    assert main([*argv, "--run", str(run), "--picture", str(picture), "--video", str(video)]) == 0
    printed = capsys.readouterr().out
    assert "rollouts from starts 0, 1:" in printed and "picture of starts 0, 1" in printed
    import cv2

    reader = cv2.VideoCapture(str(video))
    count = 0
    while reader.read()[0]:
        count += 1
    assert count == 2 * 4  # two starts, the reset frame and three steps each
    frames = [c for c in RrdReader(out).stream() if c.entity_path == "/rollouts/start_1"]
    assert sum(c.num_rows for c in frames) == 4 and all("frame" in c.timeline_names for c in frames)
    assert imread(picture).shape[:2] == (300, 800)  # two starts side by side
    for bad, expected in (
        (["--rollouts", "7"], "--rollouts starts must lie in [0, 2)"),
        (["--rollouts", "0", "--rollout-steps", "0"], "--rollout-steps takes a count >= 1"),
        (["--picture", str(tmp_path / "x.jpg")], "--picture must end in .png"),
        (["--video", str(tmp_path / "x.avi")], "--video must end in .mp4"),
    ):
        assert main(["view", str(path), "--out", str(tmp_path / "bad.rrd"), *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and expected in err, err
    assert not (tmp_path / "bad.rrd").exists()


@pytest.mark.skipif(not HEADLESS_GL, reason="no headless GL library (libosmesa6 or libEGL) installed")
def test_a_process_that_rendered_can_still_start_task_workers() -> None:
    import os
    import subprocess
    import sys

    # MuJoCo imported before robosuite settles on GLFW, so the first frame switches to a headless backend;
    # the workers such a process starts (a sweep) then import robosuite afresh, which picks EGL for itself,
    # and they must not inherit PyOpenGL's platform from the switch.
    code = (
        "import mujoco, subprocess, sys, gymnasium, grasp_affordance.envs as e\n"
        "env = gymnasium.make(e.ENV_IDS['door'], render_mode='rgb_array', camera=e.CameraConfig(width=32, height=24))\n"
        "env.reset(seed=0, options={'start': 0}); env.render()\n"
        "child = 'import gymnasium, grasp_affordance.envs as e; gymnasium.make(e.ENV_IDS[\"door\"]).reset(seed=0)'\n"
        "sys.exit(subprocess.run([sys.executable, '-c', child]).returncode)\n"
    )
    keep = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", "MUJOCO_GL", "DISPLAY")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=keep, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
