"""Contracts of the campaign scripts: ``scripts/campaign.sh`` checks its whole queue before it runs any of it,
and ``scripts/collect_campaigns.sh`` copies only small files, marks unfinished runs and never replaces a
committed copy with a shorter one."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def bash(*args: str | Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bash", *map(str, args)], capture_output=True, text=True, env=env, timeout=60)


@pytest.mark.parametrize(
    "queue",
    [
        ["lever/ivf/2", "ant/random/0"],  # DSC has no random learner: the first run must not start either
        ["lever/ivf/two"],
        ["clipped/ivf/0"],
        ["fourrooms/binary-competence/0"],
        ["montezuma/binary-competence/0"],
        ["montezuma/ivf/0"],
        [],
    ],
)
def test_campaign_rejects_a_bad_queue_in_one_line_before_running_it(queue: list[str], tmp_path: Path) -> None:
    done = bash(SCRIPTS / "campaign.sh", *queue, env={"CAMPAIGNS": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "usage: campaign.sh RUN..." in done.stderr
    assert done.stdout == "" and list(tmp_path.iterdir()) == []  # nothing cloned, nothing started


def write_run(run: Path, episodes: int, finished: bool) -> None:
    run.mkdir(parents=True)
    (run / "config.json").write_text("{}")
    (run / "eval.csv").write_text("episode\n")
    (run / "metrics.csv").write_text("episode\n" + "".join(f"{i}\n" for i in range(1, episodes + 1)))
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "ckpt_0000010.pt").write_bytes(b"weights")
    if finished:
        (run / "summary.json").write_text("{}")


def repo_with_collect(tmp_path: Path) -> Path:
    """A repository holding only the collect script, so that its docs/results starts empty."""
    repo = tmp_path / "repo"
    (repo / "scripts").mkdir(parents=True)
    shutil.copy(SCRIPTS / "collect_campaigns.sh", repo / "scripts")
    return repo


def test_collect_copies_small_files_marks_partial_runs_and_keeps_the_longer_copy(tmp_path: Path) -> None:
    repo = repo_with_collect(tmp_path)
    campaigns = tmp_path / "campaign"
    runs = campaigns / "fig3" / "runs"
    (runs / "candidates").mkdir(parents=True)
    (runs / "candidates" / "lever_paper_s0.npz").write_bytes(b"set")
    write_run(runs / "lever_binary_none_s0", 5000, finished=True)
    write_run(runs / "lever_random_none_s1", 40, finished=False)  # started again on a fresh machine
    write_run(runs / "slide_weighted_count_s0", 300, finished=False)
    write_run(campaigns / "fig3" / "runs_clipped" / "lever_weighted_count_s0", 12, finished=False)
    results = repo / "docs" / "results" / "manipulation"
    committed = results / "fig3" / "lever_random_none_s1"
    committed.mkdir(parents=True)
    (committed / "metrics.csv").write_text("episode\n" + "".join(f"{i}\n" for i in range(1, 101)))

    done = bash(repo / "scripts" / "collect_campaigns.sh", campaigns)

    assert done.returncode == 0, done.stderr
    assert "lever_random_none_s1 kept as committed (100 episodes, the run has 40)" in done.stdout
    assert len((committed / "metrics.csv").read_text().splitlines()) == 101
    finished = results / "fig3" / "lever_binary_none_s0"
    small = ["config.json", "eval.csv", "metrics.csv", "summary.json"]
    assert sorted(p.name for p in finished.iterdir()) == small
    slide = results / "fig3_door_slide" / "slide_weighted_count_s0"
    assert (slide / "PARTIAL").read_text().startswith("partial: 300 of 10000 episodes")
    assert not (slide / "checkpoints").exists()
    clipped = results / "fig3_clipped" / "lever_weighted_count_s0"
    assert (clipped / "PARTIAL").read_text().startswith("partial: 12 of 5000 episodes")
    assert (results / "fig3" / "candidates" / "lever_paper_s0.npz").read_bytes() == b"set"


def test_collect_takes_fig2_snapshots_unless_the_committed_copy_is_longer(tmp_path: Path) -> None:
    repo = repo_with_collect(tmp_path)
    campaign = tmp_path / "campaign"
    for runs, name, episodes in [
        ("fig2b/runs", "fourrooms_symbolic_ivf_none_s1", 30),
        ("fig2/runs", "fourrooms_symbolic_ivf_competence_s0", 2),
        ("fig2b/runs_montezuma", "montezuma_symbolic_binary_none_s2", 7),
    ]:
        run = campaign / runs / name
        write_run(run, episodes, finished=False)
        (run / "initiation").mkdir()
        for episode in range(1, episodes + 1):
            (run / "initiation" / f"ep_{episode:07d}.npz").write_bytes(b"new")
    committed = repo / "docs" / "results" / "fourrooms" / "fourrooms_symbolic_ivf_competence_s0"
    (committed / "initiation").mkdir(parents=True)
    (committed / "metrics.csv").write_text("episode\n" + "".join(f"{i}\n" for i in range(1, 172)))
    for episode in (1, 171):
        (committed / "initiation" / f"ep_{episode:07d}.npz").write_bytes(b"committed")

    done = bash(repo / "scripts" / "collect_campaigns.sh", tmp_path / "campaign")

    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (committed / "initiation").iterdir()) == [
        "ep_0000001.npz",
        "ep_0000171.npz",
    ]
    assert {p.read_bytes() for p in (committed / "initiation").iterdir()} == {b"committed"}
    new = repo / "docs" / "results" / "fourrooms" / "fourrooms_symbolic_ivf_none_s1" / "initiation"
    assert sorted(p.name for p in new.iterdir()) == ["ep_0000001.npz", "ep_0000030.npz"]
    montezuma = repo / "docs" / "results" / "montezuma" / "montezuma_symbolic_binary_none_s2"
    assert sorted(p.name for p in (montezuma / "initiation").iterdir()) == [
        "ep_0000001.npz",
        "ep_0000007.npz",
    ]
    assert (montezuma / "PARTIAL").read_text().startswith("partial: 7 of 50 episodes")
