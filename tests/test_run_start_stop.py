"""How a run starts and stops: a refused start leaves nothing behind, ``--out`` is a new run's own folder, and
SIGINT or SIGTERM to the whole process group (Ctrl-C, ``timeout``, Slurm, systemd) stops a run cleanly at any
moment in either update mode."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from test_cli_train import TINY
from test_runs import write_tiny_candidates

from grasp_affordance.cli.main import main
from grasp_affordance.errors import InputError
from grasp_affordance.runs import RunDir, latest_checkpoint


@pytest.fixture(scope="module")
def candidates(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tiny_candidates(tmp_path_factory.mktemp("stops") / "door.npz")


def _one_line_error(capfd: pytest.CaptureFixture[str], argv: list[str], expected: str) -> None:
    assert main(argv) == 2
    # capfd, not capsys: what a library writes to the file descriptor directly is stderr too.
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err


def test_a_setting_refused_at_start_leaves_nothing_and_the_corrected_command_runs(
    candidates: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "runs" / "x"
    argv = ["train", "--candidates", str(candidates), "--out", str(out), *TINY, "--episodes", "1"]
    # 5 env steps are fewer than the 10 pregrasp steps.
    _one_line_error(capfd, [*argv, "--max-episode-steps", "5"], "max_episode_steps 5 does not fit the task")
    assert not (tmp_path / "runs").exists()
    # Refused before the paper protocol makes the seed's own candidate set beside the run (minutes of work).
    paper = ["train", "--protocol", "paper", "--out", str(out)]
    _one_line_error(capfd, [*paper, "--max-episode-steps", "5"], "max_episode_steps 5 does not fit the task")
    assert not (tmp_path / "runs").exists()
    assert main(argv) == 0
    assert RunDir.open(out).read_summary()["episodes"] == 1


def test_a_start_that_fails_once_the_run_directory_exists_removes_what_it_made(
    candidates: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import grasp_affordance.runs.runner as runner

    def broken_env(*args: object, **kwargs: object) -> None:
        raise InputError("the env cannot be built")

    # After the run directory and the agent exist.
    monkeypatch.setattr(runner, "make_env", broken_env)
    new, empty = tmp_path / "new" / "run", tmp_path / "empty"
    empty.mkdir()
    for out in (new, empty):
        argv = ["train", "--candidates", str(candidates), "--out", str(out), *TINY]
        _one_line_error(capfd, argv, "the env cannot be built")
    assert not (tmp_path / "new").exists()  # the run directory and the folder made for it
    assert empty.is_dir() and not list(empty.iterdir())  # the user's own folder stays, emptied of the run


def test_a_folder_of_other_files_is_not_a_run_to_start(
    candidates: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes")
    argv = ["train", "--candidates", str(candidates), "--out", str(mine), *TINY]
    _one_line_error(capfd, argv, "is not empty and holds no run (notes.txt)")
    paper = ["train", "--protocol", "paper", "--out", str(mine)]
    _one_line_error(capfd, paper, "is not empty and holds no run (notes.txt)")
    assert [p.name for p in tmp_path.iterdir()] == ["mine"]  # no candidate set made beside it
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    # What a start killed before it wrote its config leaves is no one's files: such a folder takes the run.
    killed = tmp_path / "killed"
    (killed / "checkpoints").mkdir(parents=True)
    (killed / ".lock").write_text("12345\n")
    (killed / ".config.json.x1y2.tmp.json").write_text("{")
    RunDir.create(killed, "manipulation", {})
    (tmp_path / "empty").mkdir()
    RunDir.create(tmp_path / "empty", "manipulation", {})
    with pytest.raises(InputError, match="already holds a run"):
        RunDir.create(killed, "manipulation", {})
    (mine / "checkpoints").mkdir()
    (mine / "checkpoints" / "ckpt_0000001.pt").write_bytes(b"not a run's")
    (mine / "notes.txt").unlink()
    with pytest.raises(InputError, match=r"holds no run \(checkpoints\)"):
        RunDir.create(mine, "manipulation", {})


# -- stopping with a signal -------------------------------------------------------------------------------------

EPISODES = 4
STOP_RUN = [
    "--episodes", str(EPISODES),
    "--max-episode-steps", "40",
    "--eval-every", "100",
    "--eval-starts", "1",
    "--checkpoint-every", "1000",
    "--learning-starts", "10",
    "--batch-size", "8",
    "--buffer-size", "500",
    "--no-progress",
]  # fmt: skip
"""Four short episodes, checkpointed only at the end (or when stopped), TD3 updating after 10 steps."""

CLI = (
    "import signal, sys\n"
    # A test runner started in the background hands its children SIGINT ignored; a terminal's user has it.
    "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
    "from grasp_affordance.cli.main import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


def _rows(out: Path) -> int:
    metrics = out / "metrics.csv"
    return max(0, len(metrics.read_text().splitlines()) - 1) if metrics.is_file() else 0


WHEN: dict[str, Callable[[Path], bool]] = {
    "start": lambda out: (out / "config.json").is_file(),
    "middle": lambda out: _rows(out) >= 1,
    "end": lambda out: _rows(out) >= EPISODES - 1,
}
"""When the signal goes: once the run directory exists (the run is still starting), after the first episode,
and after the last but one (during or after the last)."""


def _wait(until: Callable[[], bool], process: subprocess.Popen[str], what: str) -> None:
    deadline = time.monotonic() + 180
    while not until():
        if process.poll() is not None:
            pytest.fail(f"the run ended before {what}: {process.communicate()[1][-2000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"no {what} within 180 s")
        time.sleep(0.02)


def _group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("when", list(WHEN))
def test_a_signal_to_the_process_group_stops_the_run_cleanly(
    candidates: Path, tmp_path: Path, stop: signal.Signals, when: str
) -> None:
    out = tmp_path / "run"
    argv = ["train", "--candidates", str(candidates), "--out", str(out), *STOP_RUN]
    # A session of its own, as setsid, timeout, Slurm and systemd start it: the signal goes to its whole group.
    process = subprocess.Popen(
        [sys.executable, "-c", CLI, *argv],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait(lambda: WHEN[when](out), process, f"the moment to stop ({when})")
        os.killpg(process.pid, stop)
        _, err = process.communicate(timeout=180)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert "Traceback" not in err and "error:" not in err, err
    deadline = time.monotonic() + 10
    while not _group_gone(process.pid):  # nothing of the run keeps running
        assert time.monotonic() < deadline, "a process of the run outlived it"
        time.sleep(0.05)
    if not out.exists():
        # Stopped while starting: a run that never finished an episode is no run, and nothing is left of it.
        assert when == "start" and process.returncode == 130 and "interrupted" in err, err
        return
    run = RunDir.open(out)
    latest = latest_checkpoint(run.checkpoints)
    assert latest is not None, err
    # The episode under way was finished and checkpointed: no work is lost, and the tables match it.
    assert latest[0] == _rows(out) >= {"start": 1, "middle": 1, "end": EPISODES - 1}[when]
    if run.finished:
        assert process.returncode == 0 and latest[0] == EPISODES
    else:
        assert process.returncode == 130 and "interrupted" in err and latest[0] < EPISODES
