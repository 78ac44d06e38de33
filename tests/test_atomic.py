from pathlib import Path

import pytest

from grasp_affordance.atomic import atomic_path, write_text_atomic


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_existing_file_survives_failed_write(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    write_text_atomic(target, "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("new")
        raise RuntimeError
    assert target.read_text() == "old"
    write_text_atomic(target, "new")
    assert target.read_text() == "new"


def test_written_file_has_ordinary_permissions(tmp_path: Path) -> None:
    import os

    umask = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "f.txt", "x")
    finally:
        os.umask(umask)
    assert (tmp_path / "f.txt").stat().st_mode & 0o777 == 0o644


def test_taking_a_run_removes_what_a_killed_writer_left(tmp_path: Path) -> None:
    import subprocess
    import sys

    from grasp_affordance.runs.rundir import RunDir

    run = RunDir.create(tmp_path / "run", "test", {})
    target = run.checkpoints / "ckpt_0000001.pt"
    # A writer killed inside atomic_path (kill -9: no finally clause runs) leaves its temporary behind.
    code = (
        "import os, sys\nfrom grasp_affordance.atomic import atomic_path\n"
        f"with atomic_path({str(target)!r}) as tmp:\n    tmp.write_bytes(b'x' * 4096)\n    os._exit(9)\n"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 9
    left = [p for p in run.checkpoints.iterdir()]
    assert len(left) == 1 and left[0].name.startswith(".ckpt_0000001.pt.") and not target.exists()
    keep = run.checkpoints / "ckpt_0000002.pt"
    keep.write_bytes(b"kept")
    with run.lock():
        assert [p.name for p in run.checkpoints.iterdir()] == [keep.name]
