"""``grasp-affordance candidates``: a small set from the CLI, its stored command, the shipped sets, bad input."""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from grasp_affordance.cli.main import main
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.grasps.pointcloud import MISSING_OPEN3D
from grasp_affordance.kinematics import PandaKinematics
from grasp_affordance.models import OBJECT_NAMES, build_scene, get_object, robot_contacts

SHIPPED = Path(__file__).resolve().parents[1] / "candidates"
SMALL = ["--grasps", "3", "--ik-per-grasp", "2"]


@pytest.fixture(autouse=True)
def _private_mesh_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Mesh decompositions are cached under XDG_CACHE_HOME: keep them out of the user's home."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))


def _error_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"grasp-affordance {argv[0]}: error: ")
    return lines[0]


def test_small_set_from_the_cli_is_reproduced_bit_for_bit_by_its_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "lever.npz"
    assert main(["candidates", "--object", "lever", *SMALL, "--seed", "7", "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "3 grasps x 2 = 6 configurations" in summary and "% on the moving part" in summary
    first = CandidateSet.load(out)
    command = shlex.split(first.metadata["command"])
    assert command[:2] == ["grasp-affordance", "candidates"] and command[command.index("--seed") + 1] == "7"
    again = tmp_path / "again.npz"
    command[command.index("--out") + 1] = str(again)
    assert main(command[1:]) == 0
    second = CandidateSet.load(again)
    for name, value in first.arrays().items():
        np.testing.assert_array_equal(getattr(second, name), value, err_msg=name)
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["again.npz", "lever.npz"]


@pytest.mark.parametrize("task", OBJECT_NAMES)
def test_shipped_set_is_valid_and_touch_free(task: str) -> None:
    cs = CandidateSet.load(SHIPPED / f"{task}.npz")
    assert len(cs) == 250 and cs.n_grasps == 50
    assert np.all(np.bincount(cs.grasp_index)[np.unique(cs.grasp_index)] == 5)
    assert cs.metadata["object"]["builtin"] == task
    assert shlex.split(cs.metadata["command"])[:4] == ["grasp-affordance", "candidates", "--object", task]
    T = PandaKinematics().fk_batch(cs.qpos)
    assert np.abs(T - cs.T_world_grasp).max() < 1e-6
    scene = build_scene(get_object(task))
    assert all(robot_contacts(scene, q, max_depth_m=1e-3) == [] for q in cs.qpos)
    assert 0.0 < cs.moving_fraction < 1.0


def test_mesh_object_in_reach_gets_a_set(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mesh = tmp_path / "block.stl"
    trimesh.creation.box((0.04, 0.03, 0.06)).export(mesh)
    out = tmp_path / "out" / "block.npz"
    argv = ["candidates", "--mesh", str(mesh), "--position", "0", "0", "1.05", *SMALL, "--out", str(out)]
    argv += ["--table-position", "0", "0", "1.02", "--table-size", "0.3", "0.3", "0.02"]
    assert main(argv) == 0
    cs = CandidateSet.load(out)
    assert len(cs) == 6 and set(cs.grasp_geom) == {"block_mesh"}
    assert cs.metadata["object"]["source"] == str(mesh) and cs.metadata["object"]["source_sha256"]
    assert cs.metadata["table"]["top_center_world"] == [0.0, 0.0, 1.02]


FLAP = """<mujoco><worldbody><body><body name="object"><geom name="base" type="box" size="0.05 0.05 0.05"/>
<body name="flap" pos="0 0 0.1"><joint name="pin" type="hinge" axis="1 0 0" range="0 1"/>
<geom name="leaf" type="box" size="0.05 0.01 0.05"/></body></body></body></worldbody></mujoco>"""


def test_mjcf_object_gets_a_set_with_its_moving_part(tmp_path: Path) -> None:
    path = tmp_path / "flap.xml"
    path.write_text(FLAP)
    out = tmp_path / "flap.npz"
    argv = ["candidates", "--mjcf", str(path), "--position", "0", "-0.3", "1.0", *SMALL, "--out", str(out)]
    assert main(argv) == 0
    cs = CandidateSet.load(out)
    assert set(cs.grasp_geom) <= {"flap_base", "flap_leaf"}
    assert np.array_equal(cs.on_moving_part, cs.grasp_geom == "flap_leaf")
    assert cs.metadata["object"]["joint"] == "flap_pin"


def test_point_cloud_input_gets_a_set(tmp_path: Path) -> None:
    open3d = pytest.importorskip("open3d")
    box = trimesh.creation.box((0.04, 0.03, 0.06))
    cloud = open3d.geometry.PointCloud()
    cloud.points = open3d.utility.Vector3dVector(trimesh.sample.sample_surface_even(box, 1500, seed=0)[0])
    path = tmp_path / "block.ply"
    open3d.io.write_point_cloud(str(path), cloud)
    out = tmp_path / "cloud.npz"
    assert (
        main(
            [
                "candidates",
                "--point-cloud",
                str(path),
                "--position",
                "0",
                "0",
                "1.05",
                *SMALL,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    cs = CandidateSet.load(out)
    assert len(cs) == 6 and cs.metadata["object"]["class"] == "PointCloudObject"
    assert cs.metadata["object"]["kind"] == "point_cloud"
    # No object model to simulate, but the view draws the recorded cloud again from its file.
    assert main(["view", str(out), "--out", str(tmp_path / "cloud.rrd")]) == 0


def test_point_cloud_without_open3d_says_how_to_install_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "c.ply"
    path.write_text("ply\n")
    monkeypatch.setitem(sys.modules, "open3d", None)
    line = _error_line(capsys, ["candidates", "--point-cloud", str(path), "--position", "0", "0", "1"])
    assert MISSING_OPEN3D in line


EMPTY_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--mesh", "{tmp}/missing.stl", "--position", "0", "0", "1"], "does not exist"),
        (["--mesh", "{tmp}/garbage.stl", "--position", "0", "0", "1"], "could not be read|no faces"),
        (["--mesh", "{tmp}/empty.obj", "--position", "0", "0", "1"], "no faces"),
        (
            ["--mesh", "{tmp}/block.stl", "--position", "5", "5", "1"],
            r"out of the arm's reach.*-0\.56, 0, 0\.912",
        ),
        (["--object", "drawer"], "unknown object 'drawer'; known objects are door, lever, slide"),
        (["--object", "door", "--position", "0", "1"], "--position takes 3 finite numbers, got 2"),
        (["--object", "door", "--position"], "argument --position: expected at least one argument"),
        (
            ["--mesh", "{tmp}/block.stl", "--position", "0", "0", "1", "--orientation", "1", "0", "0"],
            "--orientation takes 4",
        ),
        (
            ["--mesh", "{tmp}/block.stl", "--position", "0", "0", "1", "--orientation", "0", "0", "0", "0"],
            "unit quaternion",
        ),
        (["--object", "lever", "--orientation", "2", "0", "0", "0"], r"unit quaternion .*norm 2"),
        (["--mesh", "{tmp}/block.stl"], "--position X Y Z is required"),
        (["--object", "door", "--table-size", "1", "1", "0.1"], "--table-size needs --table-position"),
        (["--object", "door", "--out", "{tmp}/set.csv"], r"--out must end in \.npz"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_leaves_no_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    (tmp_path / "garbage.stl").write_bytes(b"\x00\x01 not a mesh at all")
    (tmp_path / "empty.obj").write_text(EMPTY_OBJ)
    trimesh.creation.box((0.04, 0.04, 0.04)).export(tmp_path / "block.stl")
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = ["candidates", *(a.format(tmp=tmp_path) for a in args)]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "out" / "set.npz")]
    line = _error_line(capsys, argv)
    assert re.search(message, line), line
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "nothing may be left behind"


def test_moving_share_puts_that_share_of_grasps_on_the_moving_part(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "flap.xml"
    path.write_text(FLAP)
    out = tmp_path / "flap.npz"
    argv = ["candidates", "--mjcf", str(path), "--position", "0", "-0.3", "1.0", "--grasps", "4"]
    assert main([*argv, "--ik-per-grasp", "1", "--moving-share", "0.5", "--out", str(out)]) == 0
    cs = CandidateSet.load(out)
    assert cs.moving_fraction >= 0.5 and np.array_equal(cs.on_moving_part, cs.grasp_geom == "flap_leaf")
    command = shlex.split(cs.metadata["command"])
    assert command[command.index("--moving-share") + 1] == "0.5"
    assert cs.metadata["generator"]["candidates"]["moving_share"] == 0.5
    mesh = tmp_path / "block.stl"
    trimesh.creation.box((0.04, 0.03, 0.06)).export(mesh)
    line = _error_line(
        capsys, ["candidates", "--mesh", str(mesh), "--position", "0", "0", "1.05", "--moving-share", "0.3"]
    )
    assert "has no moving part" in line
    line = _error_line(capsys, [*argv, "--moving-share", "1.5"])
    assert "moving_share must be a fraction in [0, 1]" in line


def test_moving_grasps_keeps_exactly_that_many_grasps_on_the_moving_part(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "flap.xml"
    path.write_text(FLAP)
    argv = ["candidates", "--mjcf", str(path), "--position", "0", "-0.3", "1.0", "--grasps", "4"]
    for moving in (1, 3):
        out = tmp_path / f"flap{moving}.npz"
        assert main([*argv, "--ik-per-grasp", "1", "--moving-grasps", str(moving), "--out", str(out)]) == 0
        cs = CandidateSet.load(out)
        assert len(cs) == 4 and int(cs.on_moving_part.sum()) == moving
        command = shlex.split(cs.metadata["command"])
        assert command[command.index("--moving-grasps") + 1] == str(moving)
    line = _error_line(capsys, [*argv, "--moving-grasps", "5"])
    assert "moving_grasps must be an integer in [0, n_grasps = 4]" in line
    line = _error_line(capsys, [*argv, "--moving-grasps", "1", "--moving-share", "0.5"])
    assert "not both" in line
