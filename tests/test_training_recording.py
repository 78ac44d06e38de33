"""The training run's rerun recording: what a tiny run logs (joint, fingers, arm), to a file and live to a viewer
(a headless ``rerun --save`` stands in for one), and viewer addresses where nothing listens."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import rerun_cli
from rrd_reading import rrd_entities
from test_runs import tiny_config, write_tiny_candidates

import grasp_affordance.viz.recording as recording
from grasp_affordance.cli.main import main
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.models import FINGER_OPEN_M, get_object, rotation_angle
from grasp_affordance.viz import ArmLogger, ObjectLogger, RerunHook, viewer_url

# A stream saved by a headless rerun as it arrives has no footer; rerun warns when reading it back.
pytestmark = pytest.mark.filterwarnings("ignore:RRD file has no footer")

RERUN_BINARY = Path(rerun_cli.__file__).parent / "rerun"
"""The rerun executable itself (the ``rerun`` on PATH is a Python wrapper that starts it as a child)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _received(
    path: Path, entity: str, rows: int = 1, timeout_s: float = 20.0
) -> dict[str, list[rr.chunk.Chunk]]:
    """The entities of the file a headless rerun saves to, once it holds ``rows`` rows of ``entity`` (it
    writes what arrives asynchronously, after the sender's flush has returned)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            entities = rrd_entities(path)
        except Exception:  # not there yet, or cut in the middle of a chunk
            entities = {}
        if sum(c.num_rows for c in entities.get(entity, [])) >= rows or time.monotonic() > deadline:
            return entities
        time.sleep(0.1)


def _timed_rows(chunks: list[rr.chunk.Chunk], timeline: str) -> int:
    return sum(c.num_rows for c in chunks if not c.is_static and timeline in c.timeline_names)


@pytest.fixture
def saving_viewer(tmp_path: Path) -> Iterator[tuple[int, Path]]:
    """A headless rerun that listens on a free port and saves what it receives; its port and file."""
    port, saved = _free_port(), tmp_path / "received.rrd"
    server = subprocess.Popen(
        [str(RERUN_BINARY), f"--port={port}", "--save", str(saved)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "the headless rerun did not start listening"
                time.sleep(0.1)
        yield port, saved
    finally:
        server.send_signal(signal.SIGINT)  # rerun finishes the file on Ctrl-C
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            # The test has read what it needed; on a loaded machine the viewer can be slow to exit.
            server.kill()
            server.wait()


def door_candidates(path: Path) -> Path:
    """The tiny door set (its scene record rebuilds the door, so it is drawn and can move)."""
    return write_tiny_candidates(path)


def test_a_tiny_run_records_joint_fingers_and_arm_to_a_file_and_a_viewer(
    tmp_path: Path, saving_viewer: tuple[int, Path]
) -> None:
    from grasp_affordance.runs import train

    port, received = saving_viewer
    candidates = door_candidates(tmp_path / "door.npz")
    rrd = tmp_path / "run.rrd"
    hook = RerunHook(CandidateSet.load(candidates), out=rrd, connect=f"127.0.0.1:{port}", rollout_every=1)
    config = tiny_config(candidates, episodes=2, max_episode_steps=15)
    result = train(config, tmp_path / "run", hooks=hook, progress=False)
    steps = sum(int(row["length"]) + 1 for row in result.run.metrics.read_rows())  # each with its first state
    for path in (rrd, received):
        entities = rrd_entities(rrd) if path == rrd else _received(received, "/rollout/object_joint", steps)
        for scalar in ("object_joint", "fingers/left", "fingers/right", "joints/j1", "joints/j7"):
            assert _timed_rows(entities[f"/rollout/{scalar}"], "env_step") == steps, (path, scalar)
        moving = [
            p for p in entities if p.startswith("/world/scene/") and _timed_rows(entities[p], "env_step")
        ]
        assert moving, path  # the door's moving geoms carry the joint's motion
        assert all(_timed_rows(entities[p], "env_step") == steps for p in moving)
        for finger in ("gripper0_leftfinger", "gripper0_rightfinger"):
            assert _timed_rows(entities[f"/world/robot/{finger}"], "env_step") == steps, (path, finger)
        assert "/world/scene/table_collision" in entities
    # The door frame stays put: only geoms on the door's moving part are moved.
    fixed = {g.name for g in get_object("door").collision_meshes() if not g.moving}
    assert fixed and not fixed & {p.removeprefix("/world/scene/") for p in moving}


def test_object_logger_moves_the_moving_geoms_as_mujoco_does() -> None:
    import mujoco

    from grasp_affordance.models import object_geom_meshes

    for name, q in (("door", 0.4), ("slide", 0.07), ("lever", -0.6)):
        obj = get_object(name)
        logger = ObjectLogger(rr.RecordingStream("test", default_enabled=False), obj)
        translation, rotation = logger.motion([0.0, q])
        np.testing.assert_allclose(rotation[0], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(translation[0], 0.0, atol=1e-12)
        model, data = obj.compile()
        at_zero = {g.name: g for g in object_geom_meshes(model, data, obj)}
        data.qpos[model.jnt_qposadr[model.joint(obj.joint_name).id]] = q
        mujoco.mj_kinematics(model, data)
        for g in object_geom_meshes(model, data, obj):
            moved = at_zero[g.name].mesh.vertices @ rotation[1].T + translation[1] if g.moving else None
            expected = at_zero[g.name].mesh.vertices if moved is None else moved
            np.testing.assert_allclose(g.mesh.vertices, expected, atol=1e-9, err_msg=f"{name} {g.name}")
        if obj.joint_kind == "hinge":
            assert rotation_angle(rotation[1]) == pytest.approx(abs(q))


def test_arm_logger_poses_the_fingers_as_given() -> None:
    logger = ArmLogger(rr.RecordingStream("test", default_enabled=False))
    q = np.zeros((2, 7))
    pos, _ = logger.body_poses(q, finger_qpos_m=[[0.0, 0.0], [0.03, -0.03]])
    left = logger.bodies.index(logger.model.body("gripper0_leftfinger").id)
    right = logger.bodies.index(logger.model.body("gripper0_rightfinger").id)
    gap = np.linalg.norm(pos[:, left] - pos[:, right], axis=1)
    assert gap[1] - gap[0] == pytest.approx(0.06, abs=1e-9)
    open_pos, _ = logger.body_poses(q[:1])
    assert np.linalg.norm(open_pos[0, left] - open_pos[0, right]) - gap[0] == pytest.approx(2 * FINGER_OPEN_M)
    with pytest.raises(InputError, match="finger positions"):
        logger.body_poses(q, finger_qpos_m=np.zeros((3, 2)))


def test_viewer_addresses() -> None:
    assert viewer_url("") == "rerun+http://127.0.0.1:9876/proxy"
    assert viewer_url("9000") == "rerun+http://127.0.0.1:9000/proxy"
    assert viewer_url("example.org:9000") == "rerun+http://example.org:9000/proxy"
    assert viewer_url("rerun+https://h:1/proxy") == "rerun+https://h:1/proxy"
    for bad in ("http://h:1/proxy", "h", "rerun+http://h:1/other", "h:port"):
        with pytest.raises(InputError, match="HOST:PORT"):
            viewer_url(bad)


def test_connect_where_nothing_listens_is_one_line_exit_2_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    candidates = door_candidates(tmp_path / "door.npz")
    out = tmp_path / "run"
    argv = ["train", "--candidates", str(candidates), "--out", str(out), "--episodes", "1", "--no-progress"]
    begin = time.monotonic()
    assert (
        main([*argv, "--rerun-connect", f"127.0.0.1:{_free_port()}", "--rerun", str(tmp_path / "r.rrd")]) == 2
    )
    assert time.monotonic() - begin < 10
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no rerun viewer is listening at rerun+http://127.0.0.1:" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["door.npz"]  # no run, no recording left behind
    assert main([*argv, "--rerun-connect", "nowhere"]) == 2
    assert "HOST:PORT" in capsys.readouterr().err


def test_spawn_without_a_viewer_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    candidates = door_candidates(tmp_path / "door.npz")
    argv = ["train", "--candidates", str(candidates), "--out", str(tmp_path / "run"), "--rerun-spawn"]
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "without a display" in err[0]
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setenv("PATH", str(tmp_path))  # no rerun executable to spawn
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "could not start a rerun viewer" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["door.npz"]


def test_spawn_streams_to_the_spawned_viewer(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # rerun spawns the `rerun` on PATH; this one is rerun itself, told to save instead of opening a window.
    port, saved, pid_file = _free_port(), tmp_path / "spawned.rrd", tmp_path / "pid"
    fake = tmp_path / "bin" / "rerun"
    fake.parent.mkdir()
    fake.write_text(
        f'#!/bin/sh\necho $$ > {pid_file}\nexec {RERUN_BINARY} "$@" --save {saved} >/dev/null 2>&1\n'
    )
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}:{os.environ['PATH']}")
    monkeypatch.setenv("DISPLAY", ":0")  # the stand-in opens no window
    monkeypatch.setattr(recording, "VIEWER_PORT", port)
    try:
        rec = recording.open_recording("test_spawn", spawn=True)
        rec.log("world/probe", rr.Points3D([[0.0, 0.0, 1.0]]))
        recording.close_recording(rec)
        entities = _received(saved, "/world/probe")
    finally:
        if pid_file.exists():
            pid = int(pid_file.read_text())
            os.kill(pid, signal.SIGINT)
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and _alive(pid):
                time.sleep(0.1)
            if _alive(pid):  # slow to finish its file on a loaded machine; the test has what it needs
                os.kill(pid, signal.SIGKILL)
    assert "/world/probe" in entities


def _alive(pid: int) -> bool:
    with contextlib.suppress(ChildProcessError):  # a detached viewer is not this process's child
        os.waitpid(pid, os.WNOHANG)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_set_that_cannot_rebuild_its_object_is_recorded_without_it(tmp_path: Path) -> None:
    tiny = CandidateSet.load(write_tiny_candidates(tmp_path / "door.npz"))
    meta = {k: v for k, v in tiny.metadata.items() if k != "object"}  # a set with no scene record
    cs = CandidateSet(**tiny.arrays(), metadata=meta)
    hook = RerunHook(cs, out=tmp_path / "run.rrd")
    hook.close()
    assert (
        hook.object is None and hook.object_missing is not None and "records no object" in hook.object_missing
    )
    assert "/world/scene/table_collision" not in rrd_entities(tmp_path / "run.rrd")
    with pytest.raises(InputError, match=r"\.rrd"):
        RerunHook(cs, out=tmp_path / "run.txt")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["door.npz", "run.rrd"]
