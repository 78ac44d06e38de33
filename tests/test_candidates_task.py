"""A candidate set's scene record, the built-in tasks' refusal of other objects' sets, and the task any set makes
of its own object (an articulated MJCF object, a rigid mesh to lift) through ``FromCandidates-v0``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
import trimesh
from test_cli_train import TINY

from grasp_affordance.cli.main import main
from grasp_affordance.envs import (
    ENV_IDS,
    FROM_CANDIDATES_ENV_ID,
    OBSERVATION_LAYOUT,
    ManipulationTaskEnv,
    default_success_threshold,
    task_of_candidates,
)
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.models import (
    OBJECT_NAMES,
    MeshObject,
    MJCFObject,
    SceneObject,
    Table,
    build_scene,
    get_object,
    object_from_metadata,
    robot_contacts,
    same_object,
    scene_metadata,
    set_configuration,
)
from grasp_affordance.runs import RunDir

SHIPPED = Path(__file__).resolve().parents[1] / "candidates"
HOME = np.array([0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])
TABLE = Table(top_center_world=(0.0, -0.3, 0.8), full_size_m=(0.3, 0.3, 0.05))
DRAWER = """<mujoco><worldbody><body><body name="object">
<geom name="case" type="box" size="0.08 0.08 0.01" pos="0 0 -0.05"/>
<body name="drawer"><joint name="rail" type="slide" axis="1 0 0" range="{lo} {hi}"/>
<geom name="front" type="box" size="0.01 0.06 0.04" pos="0.07 0 0"/>
<site name="handle" pos="0.09 0 0" size="0.005"/></body></body></body></worldbody></mujoco>"""


@pytest.fixture(autouse=True)
def _private_mesh_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Mesh decompositions are cached under XDG_CACHE_HOME: keep them out of the user's home."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))


def drawer(tmp_path: Path, lo: float = 0.0, hi: float = 0.2) -> MJCFObject:
    path = tmp_path / f"drawer_{lo}_{hi}.xml"
    path.write_text(DRAWER.format(lo=lo, hi=hi))
    return MJCFObject.from_file(path, (0.0, -0.3, 0.9), (1.0, 0.0, 0.0, 0.0), TABLE, name="drawer")


def block(tmp_path: Path) -> MeshObject:
    path = tmp_path / "block.stl"
    trimesh.creation.box((0.04, 0.03, 0.06)).export(path)
    # Resting on the table top (z = 0.8) with its 6 cm side up.
    return MeshObject.from_file(path, (0.0, -0.3, 0.83), (1.0, 0.0, 0.0, 0.0), TABLE, name="block")


def home_set(obj: SceneObject) -> CandidateSet:
    """Two starts near the Panda's home pose, checked free of contact with ``obj``, with its scene record."""
    scene = build_scene(obj)
    configs = [HOME, HOME + 0.05]
    poses = []
    for q in configs:
        assert robot_contacts(scene, q) == []
        set_configuration(scene, q)
        poses.append(scene.T_world_grip())
    return CandidateSet(
        qpos=np.array(configs),
        T_world_grasp=np.array(poses),
        grasp_index=np.arange(2),
        on_moving_part=np.zeros(2, dtype=bool),
        grasp_geom=np.array(["none"] * 2),
        grasp_body=np.array(["none"] * 2),
        ik_pos_err_m=np.zeros(2),
        ik_rot_err_rad=np.zeros(2),
        metadata=scene_metadata(obj),
    )


def one_line(exc: pytest.ExceptionInfo[InputError]) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


# -- the scene record ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", OBJECT_NAMES)
def test_shipped_sets_rebuild_their_own_builtin_object(name: str) -> None:
    meta = CandidateSet.load(SHIPPED / f"{name}.npz").metadata
    assert same_object(object_from_metadata(meta), get_object(name)) is None
    assert task_of_candidates(meta) == name


def test_record_round_trips_every_kind_of_object(tmp_path: Path) -> None:
    moved = dataclasses.replace(get_object("lever"), position=(-0.6, -0.4, 1.3))
    for obj in (moved, drawer(tmp_path), block(tmp_path)):
        meta = json.loads(json.dumps(scene_metadata(obj)))  # as stored in a file
        back = object_from_metadata(meta)
        assert same_object(back, obj) is None
        assert (back.joint_name, back.moving_body_name, back.handle_site_name) == (
            obj.joint_name,
            obj.moving_body_name,
            obj.handle_site_name,
        )
    assert scene_metadata(moved)["object"]["builtin"] is None
    assert task_of_candidates(scene_metadata(moved)) == "candidates"


def test_a_set_rebuilds_its_own_object(tmp_path: Path) -> None:
    obj = drawer(tmp_path)
    back = home_set(obj).scene_object()
    assert isinstance(back, MJCFObject) and same_object(back, obj) is None


def test_a_missing_or_changed_source_is_one_line(tmp_path: Path) -> None:
    obj = block(tmp_path)
    meta = scene_metadata(obj)
    obj.mesh_file.write_bytes(obj.mesh_file.read_bytes() + b"\n")
    with pytest.raises(InputError, match="changed since the candidate set was made") as exc:
        object_from_metadata(meta)
    one_line(exc)
    obj.mesh_file.unlink()
    with pytest.raises(InputError, match="is missing; restore it") as exc:
        object_from_metadata(meta)
    one_line(exc)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda m: m.pop("object"), "records no object"),
        (lambda m: m["object"].update(kind="teapot"), "valid kinds"),
        (lambda m: m["object"].update(kind="point_cloud"), "point cloud"),
        (lambda m: m.pop("object_pose"), "object_pose"),
        (lambda m: m.pop("table"), "'table'"),
        (lambda m: m["object"].pop("source_sha256"), "source_sha256"),
    ],
)
def test_incomplete_records_name_what_is_missing(change: Any, match: str) -> None:
    meta = json.loads(json.dumps(scene_metadata(get_object("door"))))
    change(meta)
    with pytest.raises(InputError, match=match) as exc:
        object_from_metadata(meta)
    one_line(exc)


# -- built-in tasks refuse other objects' sets --------------------------------------------------------------
@pytest.mark.parametrize(
    ("obj", "what"),
    [
        (get_object("lever"), "object Lever"),
        (dataclasses.replace(get_object("door"), position=(-0.12, -0.3, 1.1)), "object position"),
        (dataclasses.replace(get_object("door"), table=None), "table"),
    ],
)
def test_builtin_task_refuses_a_set_of_another_object_pose_or_table(obj: SceneObject, what: str) -> None:
    cs = CandidateSet(**home_set(get_object("door")).arrays(), metadata=scene_metadata(obj))
    with pytest.raises(InputError, match=what) as exc:
        gymnasium.make(ENV_IDS["door"], candidates=cs)
    assert "FromCandidates-v0" in one_line(exc)


def test_builtin_task_takes_no_candidates_task_settings() -> None:
    with pytest.raises(InputError, match="own success test"):
        ManipulationTaskEnv("door", success_threshold=0.2)


# -- the task of a set's own object -------------------------------------------------------------------------
def test_articulated_object_opens_past_its_default_threshold(tmp_path: Path) -> None:
    obj = drawer(tmp_path)
    env = gymnasium.make(FROM_CANDIDATES_ENV_ID, candidates=home_set(obj))
    try:
        task_env = env.unwrapped.robosuite_env  # type: ignore[attr-defined]
        assert (
            task_env.task_spec.success_threshold == pytest.approx(0.1) == default_success_threshold((0, 0.2))
        )
        obs, info = env.reset(seed=0, options={"start": 1})
        assert obs.shape == (51,) and not info["success"] and abs(info["object_qpos"]) < 1e-3
        model, data = task_env.sim.model._model, task_env.sim.data._data
        site = data.site_xpos[model.site("drawer_handle").id]
        np.testing.assert_allclose(obs[OBSERVATION_LAYOUT["handle_pos"]], site, atol=1e-6)
        data.qpos[task_env.reader.object_qpos_adr] = 0.15
        _, reward, terminated, _, info = env.step(np.zeros(13, dtype=np.float32))
        assert info["success"] and terminated and reward == 1.0
    finally:
        env.close()


def test_a_joint_that_opens_downward_counts_progress_downward(tmp_path: Path) -> None:
    obj = drawer(tmp_path, lo=-0.2, hi=0.0)
    env = ManipulationTaskEnv("candidates", candidates=home_set(obj))
    try:
        task_env = env.robosuite_env
        assert task_env.task_spec.success_threshold == pytest.approx(-0.1)
        env.reset(options={"start": 0})
        data = task_env.sim.data._data
        data.qpos[task_env.reader.object_qpos_adr] = -0.05
        _, reward, terminated, _, info = env.step(np.zeros(13, dtype=np.float32))
        assert 0 < float(reward) <= 0.05 + 1e-3 and not terminated
        data.qpos[task_env.reader.object_qpos_adr] = -0.15
        _, _, terminated, _, info = env.step(np.zeros(13, dtype=np.float32))
        assert info["success"] and terminated
    finally:
        env.close()


@pytest.mark.parametrize("threshold", [0.25, -0.05, 0.0])
def test_a_threshold_outside_the_joint_range_names_the_range(tmp_path: Path, threshold: float) -> None:
    with pytest.raises(InputError, match=r"give a value in \(0, 0.2\) m") as exc:
        ManipulationTaskEnv("candidates", candidates=home_set(drawer(tmp_path)), success_threshold=threshold)
    one_line(exc)


def test_rigid_mesh_lifts_from_the_table(tmp_path: Path) -> None:
    obj = block(tmp_path)
    env = gymnasium.make(FROM_CANDIDATES_ENV_ID, candidates=home_set(obj), lift_height_m=0.05)
    try:
        task_env = env.unwrapped.robosuite_env  # type: ignore[attr-defined]
        assert task_env.task_spec.measure == "lift"
        obs, info = env.reset(options={"start": 0})
        # Resting on the table: the pregrasp steps leave it where it was put.
        assert abs(info["object_qpos"]) < 2e-3 and abs(float(obs[50])) < 2e-3
        np.testing.assert_allclose(obs[OBSERVATION_LAYOUT["object_pos"]], obj.position, atol=2e-3)
        data = task_env.sim.data._data
        # It falls about 1 cm during the step.
        data.qpos[task_env.reader.object_qpos_adr] = obj.position[2] + 0.08
        _, _, terminated, _, info = env.step(np.zeros(13, dtype=np.float32))
        assert info["success"] and terminated
    finally:
        env.close()
    with pytest.raises(InputError, match="rigid, so its task is a lift"):
        ManipulationTaskEnv("candidates", candidates=home_set(obj), success_threshold=0.1)


def test_the_candidates_task_needs_a_set() -> None:
    with pytest.raises(InputError, match="pass candidates="):
        gymnasium.make(FROM_CANDIDATES_ENV_ID)


# -- the command line on a set's own task -------------------------------------------------------------------
def _one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], expected: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert expected in err, err


def test_train_eval_rank_and_view_a_drawer_set_without_a_task(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = home_set(drawer(tmp_path)).save(tmp_path / "drawer.npz")
    out = tmp_path / "run"
    assert main(["train", "--candidates", str(path), "--out", str(out), *TINY]) == 0
    config = RunDir.open(out).config()
    assert config["task"] == "candidates" and config["success_threshold"] == pytest.approx(0.1)
    assert main(["eval", str(out)]) == 0
    assert main(["rank", str(out), "--top", "2"]) == 0
    assert main(["view", str(path), "--run", str(out), "--out", str(tmp_path / "drawer.rrd")]) == 0
    assert "learned initiation probability" in capsys.readouterr().out
    assert main(["train", "--out", str(out), "--resume", "--episodes", "3", "--no-progress"]) == 0
    assert RunDir.open(out).config()["success_threshold"] == pytest.approx(0.1)


def test_train_lifts_a_mesh_set_to_the_given_height(tmp_path: Path) -> None:
    path = home_set(block(tmp_path)).save(tmp_path / "block.npz")
    out = tmp_path / "run"
    assert main(["train", "--candidates", str(path), "--lift-height", "0.05", "--out", str(out), *TINY]) == 0
    config = RunDir.open(out).config()
    assert config["task"] == "candidates" and config["lift_height_m"] == 0.05
    assert config["success_threshold"] is None


def test_train_refuses_mismatched_sets_and_settings_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lever = str(SHIPPED / "lever.npz")
    drawer_set = str(home_set(drawer(tmp_path)).save(tmp_path / "drawer.npz"))
    block_set = str(home_set(block(tmp_path)).save(tmp_path / "block.npz"))
    # Inline updates: no worker process whose own exit could write to stderr after the error line.
    run = ["--out", str(tmp_path / "r"), *TINY]
    _one_line_exit_2(
        capsys, ["train", "--task", "door", "--candidates", lever, *run], "is not of task 'door''s object"
    )
    _one_line_exit_2(
        capsys, ["train", "--candidates", drawer_set, "--success-threshold", "0.3", *run], "(0, 0.2) m"
    )
    _one_line_exit_2(
        capsys, ["train", "--candidates", block_set, "--success-threshold", "0.3", *run], "is a lift"
    )
    _one_line_exit_2(
        capsys, ["train", "--task", "lever", "--success-threshold", "0.3", *run], "own success test"
    )
    _one_line_exit_2(capsys, ["train", "--task", "lever", "--lift-height", "0.3", *run], "own success test")
    _one_line_exit_2(capsys, ["train", "--task", "candidates", *run], "give candidates")
    assert not (tmp_path / "r").exists()


def test_sweep_and_plot_a_sets_own_task(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = home_set(drawer(tmp_path)).save(tmp_path / "drawer.npz")
    out = tmp_path / "sweep"
    argv = ["sweep", "--candidates", str(path), "--learners", "random", "--optimism", "none", "--seeds", "0"]
    argv += ["--episodes", "1", "--eval-every", "1", "--eval-starts", "1", "--max-episode-steps", "12"]
    assert main([*argv, "--clip-targets", "off", "--out", str(out)]) == 0
    stored = RunDir.open(out / "drawer_random_none_s0").config()
    assert stored["task"] == "candidates" and stored["clip_targets"] is False
    assert stored["td3"]["target_range"] is None
    assert main(["plot", str(out), "--out", str(tmp_path / "figs"), "--window", "1"]) == 0
    assert len(list((tmp_path / "figs").glob("fig3_*.png"))) == 1
    _one_line_exit_2(capsys, [*argv, "--tasks", "door", "--out", str(out)], "without --tasks")


def test_the_candidates_task_passes_gymnasiums_checker(tmp_path: Path) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(FROM_CANDIDATES_ENV_ID, candidates=home_set(drawer(tmp_path)))
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_an_object_with_two_joints_names_them(tmp_path: Path) -> None:
    path = tmp_path / "two.xml"
    path.write_text(
        DRAWER.format(lo=0, hi=0.2).replace(
            '<site name="handle"',
            '<body name="flap"><joint name="pin" range="0 1"/></body><site name="handle"',
        )
    )
    with pytest.raises(InputError, match=r"2 joints \('rail', 'pin'\)") as exc:
        MJCFObject.from_file(path, (0.0, -0.3, 0.9), (1.0, 0.0, 0.0, 0.0), TABLE)
    one_line(exc)


def test_a_set_whose_source_is_gone_is_one_line_exit_2_everywhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    obj = block(tmp_path)
    path = str(home_set(obj).save(tmp_path / "block.npz"))
    obj.mesh_file.unlink()
    run = ["--out", str(tmp_path / "r"), *TINY]
    _one_line_exit_2(capsys, ["train", "--candidates", path, *run], "is missing; restore it")
    _one_line_exit_2(capsys, ["view", path, "--out", str(tmp_path / "v.rrd")], "is missing; restore it")
    assert not (tmp_path / "r").exists() and not (tmp_path / "v.rrd").exists()
