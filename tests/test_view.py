"""``grasp-affordance view`` and the rerun scene logger: recorded entities, arm poses, markers, colours, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rrd_reading import rrd_entities

from grasp_affordance.cli.main import main
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.grasps.hand import load_panda_hand
from grasp_affordance.kinematics import PandaKinematics
from grasp_affordance.models import rotation_about
from grasp_affordance.models.se3 import make_pose
from grasp_affordance.viz import (
    FIXED_RGB,
    MOVING_RGB,
    ArmLogger,
    gripper_strips,
    moving_colors,
    probability_colors,
)


@pytest.fixture(scope="module")
def small_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sets") / "lever.npz"
    argv = ["candidates", "--object", "lever", "--grasps", "3", "--ik-per-grasp", "2", "--out", str(out)]
    assert main(argv) == 0
    return out


def test_view_records_scene_grasps_and_the_arm_per_start(
    small_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "lever.rrd"
    assert main(["view", str(small_set), "--out", str(out)]) == 0
    assert "6 starts, 3 grasps" in capsys.readouterr().out
    chunks = rrd_entities(out)
    for geom in ("Lever_lever", "Lever_base", "table_collision"):
        assert all(c.is_static for c in chunks[f"/world/scene/{geom}"])
    assert all(c.is_static for c in chunks["/world/grasps"])
    for body in ("robot0_link1", "robot0_link7", "gripper0_right_gripper"):
        timed = [c for c in chunks[f"/world/robot/{body}"] if not c.is_static]
        assert timed and all("start" in c.timeline_names for c in timed)
        assert sum(c.num_rows for c in timed) == 6
    meshes = [p for p in chunks if p.startswith("/world/robot/robot0_link7/")]
    assert meshes and all(c.is_static for p in meshes for c in chunks[p])
    assert sum(c.num_rows for c in chunks["/world/current_start"] if not c.is_static) == 6
    assert not list(tmp_path.glob(".*tmp*"))


@pytest.fixture(scope="module")
def tiny_run(small_set: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One short training episode on the small set: a run directory with a checkpoint."""
    from grasp_affordance.runs.config import TrainConfig
    from grasp_affordance.runs.runner import train

    out = tmp_path_factory.mktemp("runs") / "run"
    cfg = TrainConfig(
        task="lever",
        candidates=str(small_set),
        episodes=1,
        eval_every=1,
        eval_starts=1,
        max_episode_steps=12,
        checkpoint_every=1,
    )
    train(cfg, out)
    return out


def test_view_colours_by_the_runs_learned_probability(
    small_set: Path, tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from grasp_affordance.cli.view import run_trainer

    cs = CandidateSet.load(small_set)
    out = tmp_path / "ranked.rrd"
    assert main(["view", str(small_set), "--run", str(tiny_run), "--out", str(out)]) == 0
    assert "learned initiation probability" in capsys.readouterr().out
    assert "/world/grasps" in rrd_entities(out)
    with pytest.raises(InputError, match="another candidate set"):
        run_trainer(tiny_run, cs.subset([0, 1]))


def test_arm_logger_poses_the_hand_at_the_grip_site() -> None:
    kin = PandaKinematics()
    q = kin.random_q(np.random.default_rng(0), 5, margin_rad=0.1)
    logger = ArmLogger(rr.RecordingStream("test_view", default_enabled=False))
    pos, rot = logger.body_poses(q)
    hand = logger.bodies.index(logger.model.body("gripper0_right_gripper").id)
    for i, T in enumerate(kin.fk_batch(q)):
        # robosuite puts the grip site 0.097 m along the hand frame's approach axis, with the same axes.
        np.testing.assert_allclose(pos[i, hand] + 0.097 * rot[i, hand][:, 2], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(rot[i, hand], T[:3, :3], atol=1e-9)


def test_gripper_strips_follow_the_pose_and_the_hand_geometry() -> None:
    hand = load_panda_hand()
    strip = gripper_strips(np.eye(4)[None])[0]
    np.testing.assert_allclose(strip[:, 2], [hand.tip_z_m, hand.palm_z_m, hand.palm_z_m, hand.tip_z_m])
    assert strip[3, 0] - strip[0, 0] == pytest.approx(hand.max_aperture_m)
    T = make_pose([0.1, -0.2, 1.0], rotation_about([1.0, 2.0, 3.0], 0.7))
    moved = gripper_strips(T[None])[0]
    np.testing.assert_allclose(moved, strip @ T[:3, :3].T + T[:3, 3], atol=1e-12)


def test_marker_colours() -> None:
    np.testing.assert_array_equal(moving_colors(np.array([True, False])), [MOVING_RGB, FIXED_RGB])
    rgb = probability_colors(np.array([0.0, 1.0, np.nan]))
    np.testing.assert_array_equal(rgb, [FIXED_RGB, MOVING_RGB, [128, 128, 128]])


def test_malformed_candidate_file_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"definitely not a zip archive")
    assert main(["view", str(bad), "--out", str(tmp_path / "out.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and err[0].startswith("grasp-affordance view: error: ") and "not a readable" in err[0]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.npz"]


def test_run_that_is_not_a_run_is_one_line_exit_2_and_writes_nothing(
    small_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["view", str(small_set), "--run", str(tmp_path / "nope"), "--out", str(tmp_path / "x.rrd")]) == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a run directory" in err[0]
    assert not (tmp_path / "x.rrd").exists()
