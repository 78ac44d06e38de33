"""The hrl accuracy sweep: a grid through the shared sweep machinery, skipping finished runs, then the plots."""

from __future__ import annotations

from pathlib import Path

import pytest

from grasp_affordance.cli.main import main as grasp_main
from grasp_affordance.errors import InputError
from hrl.accuracy.config import AccuracyConfig
from hrl.cli import main
from hrl.sweep import accuracy_grid

TINY = ["--start-stride", "26", "--horizon", "5", "--policy-updates", "2", "--ivf-updates", "2"]


def test_sweep_runs_the_valid_grid_skips_finished_runs_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    args = ["sweep", "--methods", "binary", "ivf", "--optimism", "none", "competence", "--seeds", "0"]
    args += ["--episodes", "1", "--out", str(out), "--gestation", "1", *TINY]
    assert main(args) == 0
    text = capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    # The binary classifier takes no competence bonus, so that cell of the grid is left out.
    assert names == [
        "fourrooms_symbolic_binary_none_s0",
        "fourrooms_symbolic_ivf_competence_s0",
        "fourrooms_symbolic_ivf_none_s0",
    ]
    assert text.count("[done]") == 3
    assert main(args) == 0
    assert capsys.readouterr().out.count("[skipped]") == 3
    assert grasp_main(["plot", str(out), "--out", str(tmp_path / "plots")]) == 0
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "fig2_accuracy.png",
        "fig9_optimism.png",
    ]


def test_grid_with_no_valid_run_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no valid run"):
        accuracy_grid(AccuracyConfig(), ["binary"], ["competence"], [0], tmp_path)
    with pytest.raises(InputError, match="at least one"):
        accuracy_grid(AccuracyConfig(), [], ["none"], [0], tmp_path)


def test_grid_without_optimism_takes_each_methods_paper_setting(tmp_path: Path) -> None:
    base = AccuracyConfig.paper("montezuma", "binary")
    jobs = accuracy_grid(base, ["binary", "ivf", "weighted"], None, [0], tmp_path)
    assert [j.keys["optimism"] for j in jobs] == ["none", "competence", "competence"]
    assert all(j.config.initiation.ivf.threshold == 0.5 for j in jobs)
