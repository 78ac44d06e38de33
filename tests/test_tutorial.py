"""The README's tutorial, run end to end as written, with tiny budgets appended (later options win)."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from test_cli_train import TINY

from grasp_affordance.cli.main import main
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.runs import RANKING_FILE, RunDir

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = {
    "candidates": ["--grasps", "3", "--ik-per-grasp", "2"],
    "train": [*TINY],
}
"""Appended to each command of the tutorial so that it runs in seconds."""


def tutorial_commands() -> list[list[str]]:
    """The ``grasp-affordance`` commands of the README's tutorial block, in order."""
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- tutorial:start -->\n```bash\n(.*?)```\n<!-- tutorial:end -->", readme, re.S)
    assert block is not None, "README.md has no tutorial block"
    lines = block.group(1).replace("\\\n", " ").splitlines()
    return [shlex.split(line) for line in lines if line.strip() and not line.lstrip().startswith("#")]


def test_the_readme_tutorial_runs_end_to_end(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    shutil.copytree(ROOT / "docs" / "examples", tmp_path / "docs" / "examples")
    monkeypatch.chdir(tmp_path)
    commands = tutorial_commands()
    assert [c[1] for c in commands] == ["candidates", "train", "eval", "rank", "view"]
    for argv in commands:
        assert argv[0] == "grasp-affordance"
        assert main([*argv[1:], *BUDGETS.get(argv[1], [])]) == 0, argv
    cs = CandidateSet.load("runs/candidates/cabinet.npz")
    assert cs.moving_fraction >= 0.4 and cs.metadata["object"]["kind"] == "mjcf"
    config = RunDir.open("runs/cabinet").config()
    assert config["task"] == "candidates" and config["success_threshold"] == pytest.approx(0.1)
    assert (tmp_path / "runs" / "cabinet" / RANKING_FILE).is_file()
    assert Path("runs/views/cabinet.rrd").read_bytes()[:4] == b"RRF2"
