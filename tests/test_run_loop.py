"""The shared episode loop (deferred interrupts, checkpoint schedule) and the hrl command line's run safety:
``accuracy --resume`` takes the stored settings, a missing run is an error, bad values and unwritable outputs
are one line and exit 2, and SIGTERM checkpoints the sweep under way."""

from __future__ import annotations

import json
import os
import signal
import stat
from pathlib import Path

import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.runs import run_episodes
from grasp_affordance.runs.checkpoint import latest_checkpoint
from grasp_affordance.runs.rundir import RunDir
from hrl.cli import main

TINY = ["--start-stride", "26", "--horizon", "5", "--policy-updates", "2", "--ivf-updates", "2"]
TINY += ["--gestation", "1", "--no-progress"]


def test_loop_checkpoints_on_schedule_and_at_the_end() -> None:
    ran: list[int] = []
    saved: list[int] = []
    last = run_episodes(2, 7, lambda n: ran.append(n) and None, saved.append, checkpoint_every=3)
    assert last == 7 and ran == [3, 4, 5, 6, 7] and saved == [3, 6, 7]
    with pytest.raises(InputError, match="checkpoint_every"):
        run_episodes(0, 1, lambda n: None, saved.append, checkpoint_every=0)


def test_first_sigterm_finishes_the_episode_and_checkpoints_it() -> None:
    ran: list[int] = []
    saved: list[int] = []

    def episode(n: int) -> None:
        if n == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        ran.append(n)  # the episode goes on to its end after the signal

    with pytest.raises(KeyboardInterrupt):
        run_episodes(0, 10, episode, saved.append, checkpoint_every=5)
    assert ran == [1, 2] and saved == [2]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is given back


def test_second_signal_stops_at_once_and_saves_nothing_half_done() -> None:
    saved: list[int] = []

    def episode(n: int) -> None:
        if n == 3:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)  # raises inside the episode
            pytest.fail("the second signal should have stopped the episode")

    with pytest.raises(KeyboardInterrupt):
        run_episodes(0, 10, episode, saved.append, checkpoint_every=1)
    assert saved == [1, 2]  # episode 3 was cut short: its state is not saved


def test_accuracy_resume_needs_a_run_and_keeps_its_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "missing"
    assert main(["accuracy", "--resume", "--out", str(missing), *TINY]) == 2
    assert "not a run directory" in capsys.readouterr().err and not missing.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["accuracy", "--resume", "--out", str(empty)]) == 2
    assert list(empty.iterdir()) == []

    out = tmp_path / "run"
    assert main(["accuracy", "--method", "weighted", "--episodes", "1", "--out", str(out), *TINY]) == 0
    stored = json.loads((out / "config.json").read_text())
    # Left out: every setting is the run's (not the defaults: method ivf, 1001 episodes, horizon 50).
    assert main(["accuracy", "--resume", "--out", str(out), "--no-progress"]) == 0
    assert json.loads((out / "config.json").read_text()) == stored
    assert latest_checkpoint(RunDir.open(out).checkpoints)[0] == 1  # type: ignore[index]
    assert main(["accuracy", "--resume", "--out", str(out), "--episodes", "2", "--no-progress"]) == 0
    assert latest_checkpoint(RunDir.open(out).checkpoints)[0] == 2  # type: ignore[index]
    capsys.readouterr()
    assert main(["accuracy", "--resume", "--out", str(out), "--method", "binary", *TINY]) == 2
    assert "stored settings" in capsys.readouterr().err
    assert main(["accuracy", "--resume", "--out", str(out), "--episodes", "1"]) == 2
    assert "at least" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--horizon", "0"], ["--episodes", "0"], ["--method", "nope"]])
def test_bad_accuracy_values_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    assert main(["accuracy", "--out", str(tmp_path / "run"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err
    assert not (tmp_path / "run").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_hrl_outputs_fail_before_the_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        assert main(["accuracy", "--episodes", "1", "--out", str(locked / "run"), *TINY]) == 2
        assert main(["montezuma-starts", "--out", str(locked / "starts.npz")]) == 2
        assert capsys.readouterr().err.count("\n") == 2
    finally:
        locked.chmod(stat.S_IRWXU)


def test_outputs_under_a_file_fail_before_the_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["accuracy", "--episodes", "1", "--out", str(blocker / "run"), *TINY]) == 2
    assert main(["montezuma-starts", "--out", str(blocker / "starts.npz")]) == 2
    assert main(["fig11", str(tmp_path), "--out", "/proc/fig11.png"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and "Traceback" not in err


def test_an_interrupt_after_an_episode_saves_that_episode() -> None:
    saved: list[int] = []

    def after(n: int) -> None:
        if n == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_episodes(0, 10, lambda n: None, saved.append, checkpoint_every=5, after=after)
    assert saved == [2]


def test_a_signal_during_the_last_episode_still_ends_the_run_normally() -> None:
    saved: list[int] = []

    def episode(n: int) -> None:
        if n == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    assert run_episodes(0, 3, episode, saved.append, checkpoint_every=5) == 3
    assert saved == [3]
