"""Robust deep skill chaining: chain growth where the answer is known (a point in a straight corridor driven
by an oracle controller), the example rule of the classifiers, smoke runs of the three initiation learners,
exact resume, and the command line's contract."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import BinaryClassifier, ClassifierConfig
from grasp_affordance.learning import Trajectory
from grasp_affordance.runs.rundir import RunDir
from hrl.antmaze import MazeLayout, PointMazeConfig
from hrl.cli import main
from hrl.dsc import GLOBAL, DSCConfig, DSCExperiment, Option, run_dsc, run_episode
from hrl.dsc.config import dsc_classifier, dsc_td3

TIMING = ("wall_s", "max_rss_gib")
"""Columns that differ between runs of the same seed."""
CORRIDOR = MazeLayout(((1,) * 7, (1, 0, 0, 0, 0, 0, 1), (1,) * 7), 2.0, (1, 1))
"""A straight 10 m corridor along x: start cell (1, 1) at x = −4, goal cell (1, 5) at x = +4."""


def _tiny(initiation: str = "weighted", episodes: int = 3, **settings: Any) -> DSCConfig:
    """A point-maze run small enough for a test: short episodes, small networks, early learning."""
    return DSCConfig(
        env="pointmaze",
        initiation=initiation,  # type: ignore[arg-type]
        episodes=episodes,
        episode_steps=30,
        option_horizon=10,
        gestation=1,
        eval_every=2,
        true_start_every=2,
        checkpoint_every=2,
        td3=replace(dsc_td3(), hidden=(32, 32), batch_size=16, learning_starts=17, buffer_size=10_000),
        classifier=replace(dsc_classifier(), hidden=(16,), batch_size=8, epochs=1),
        **settings,
    )


def _oracle(chain: Any, max_action: float = 1.0) -> None:
    """Replace the chain's policy by a controller that heads straight for the pursued goal (``s ⊕ g``)."""

    def act(obs: np.ndarray, option: Option, explore: bool) -> np.ndarray:
        step = (obs[-2:] - obs[:2]) / 0.5
        return np.clip(step, -max_action, max_action).astype(np.float32)

    chain.act = act


def test_chain_grows_backwards_until_an_option_covers_the_start() -> None:
    # Each option can move at most 6 steps × 0.5 m = 3 m, and the corridor from start to goal is 8 m: with a
    # controller that always reaches reachable subgoals, one option cannot cover the start, and the chain must
    # grow to at least three options before one of them admits it. It stops growing once one does.
    cfg = replace(
        _tiny("binary", episodes=60),
        episode_steps=60,
        option_horizon=6,
        gestation=3,
        true_start_every=1_000,
        classifier=replace(dsc_classifier(), hidden=(32, 32), batch_size=16, epochs=20),
        td3=replace(dsc_td3(), hidden=(8,), learning_starts=10**9),
        pointmaze=PointMazeConfig(layout=CORRIDOR, start_cell=(1, 1), goal_cell=(1, 5), start_noise_m=0.0),
    )
    experiment = DSCExperiment(cfg)
    _oracle(experiment.chain)
    chain = experiment.chain
    for n in range(1, cfg.episodes + 1):
        experiment.episode(n)
        if len(chain.options) >= 3 and any(
            chain.initiation(o, experiment.true_start)[0] for o in chain.options
        ):
            break
    assert len(chain.options) >= 3, f"only {len(chain.options)} options after {n} episodes"
    covering = [o.index for o in chain.options if chain.initiation(o, experiment.true_start)[0]]
    assert covering, "no option admits the true start"
    # Options created later sit farther from the goal: the goal option admits states near the goal only.
    goal_option = chain.options[0]
    near_goal = experiment.true_start.copy()
    near_goal[:2] = (3.0, 0.0)
    assert chain.probability(goal_option, near_goal[None])[0] > 0.5
    assert chain.probability(goal_option, experiment.true_start[None])[0] < 0.5
    # From the true start the chain now reaches the goal without learning, in at least the three executions
    # that 8 m at 3 m per execution take, each by a learned option (none by the global one).
    result = run_episode(
        experiment.task, chain, experiment.task.reset(experiment.rng), experiment.true_start, False
    )
    assert result.success and len(result.executions) >= 3
    assert all(e.option != GLOBAL for e in result.executions)


def test_start_and_tail_examples_keep_the_start_and_the_end_of_successes_only() -> None:
    cfg = ClassifierConfig(examples="start_and_tail", tail=2, batch_size=2)
    classifier = BinaryClassifier((1,), cfg)
    states = np.arange(6, dtype=np.float32)[:, None]

    def trajectory(success: bool) -> Trajectory:
        outcome = np.zeros(5, dtype=bool)
        outcome[-1] = success
        return Trajectory(
            states[:-1],
            np.zeros((5, 1), np.float32),
            np.zeros(5, np.float32),
            states[1:],
            np.zeros(5, bool),
            outcome,
        )

    classifier.observe(trajectory(True))
    classifier.observe(trajectory(False))
    assert classifier.positives[0][:, 0].tolist() == [0.0, 4.0, 5.0]
    assert classifier.negatives[0][:, 0].tolist() == [0.0]
    with pytest.raises(InputError, match="tail"):
        ClassifierConfig(examples="start_and_tail", tail=0)


@pytest.mark.parametrize("initiation", ["binary", "ivf", "weighted"])
def test_smoke_run_writes_a_run_directory(tmp_path: Path, initiation: str) -> None:
    summary = run_dsc(_tiny(initiation), tmp_path / "run")
    run = RunDir.open(tmp_path / "run")
    cols = run.metrics.read_columns()
    assert summary["episodes"] == 3 and cols["episode"].tolist() == [1.0, 2.0, 3.0]
    assert {"success", "options", "goal_size", "eval_success", "total_steps"} <= set(cols)
    assert np.all((cols["goal_size"] >= 0) & (cols["goal_size"] <= 1))
    assert not np.isnan(cols["eval_success"][1]) and np.isnan(cols["eval_success"][0])
    snapshot = np.load(tmp_path / "run" / "episodes" / "ep_0000003.npz")
    assert snapshot["probability"].shape == (int(cols["options"][-1]), len(snapshot["grid_xy"]))
    assert snapshot["path_xy"].shape[1] == 2 and run.finished


def test_resume_continues_exactly(tmp_path: Path) -> None:
    cfg = _tiny("weighted", episodes=4)
    run_dsc(cfg, tmp_path / "straight")
    run_dsc(replace(cfg, episodes=2), tmp_path / "split")
    run_dsc(cfg, tmp_path / "split", resume=True)
    a = RunDir.open(tmp_path / "straight").metrics.read_rows()
    b = RunDir.open(tmp_path / "split").metrics.read_rows()
    assert len(a) == len(b) == 4
    for ra, rb in zip(a, b, strict=True):
        assert {k: v for k, v in ra.items() if k not in TIMING} == {
            k: v for k, v in rb.items() if k not in TIMING
        }
    with pytest.raises(InputError):
        run_dsc(cfg, tmp_path / "straight")  # exists, and no resume
    with pytest.raises(InputError):
        run_dsc(replace(cfg, seed=3), tmp_path / "straight", resume=True)


def test_config_rejects_bad_values() -> None:
    for bad in (
        {"initiation": "oracle"},
        {"env": "antmaze-large"},
        {"episodes": 0},
        {"tolerance_m": 0.0},
        {"optimistic_threshold": 0.9},
        {"goal_sampling": "softmax"},
    ):
        with pytest.raises(InputError):
            DSCConfig(**bad)  # type: ignore[arg-type]


def test_cli_runs_resumes_and_reports_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    tiny = ["--env", "pointmaze", "--episode-steps", "12", "--option-horizon", "4", "--no-progress"]
    assert main(["dsc", "--initiation", "ivf", "--episodes", "2", "--out", str(out), *tiny]) == 0
    printed = capsys.readouterr().out
    assert "episode 2:" in printed and "pointmaze_ivf_s0" in printed
    assert main(["dsc", "--resume", "--episodes", "3", "--out", str(out), "--no-progress"]) == 0
    assert RunDir.open(out).metrics.read_columns()["episode"].tolist() == [1.0, 2.0, 3.0]
    for argv in (
        ["dsc", "--resume", "--initiation", "binary", "--out", str(out)],
        ["dsc", "--resume", "--out", str(tmp_path / "missing")],
        ["dsc", "--episodes", "0", "--out", str(tmp_path / "zero"), *tiny],
        ["dsc", "--initiation", "oracle", "--out", str(tmp_path / "x")],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "error" in err and "Traceback" not in err


def test_ant_smoke_run(tmp_path: Path) -> None:
    pytest.importorskip("gymnasium_robotics")
    cfg = replace(_tiny("weighted", episodes=2), env="antmaze-medium", episode_steps=15, option_horizon=5)
    summary = run_dsc(cfg, tmp_path / "ant")
    assert summary["episodes"] == 2 and summary["total_steps"] > 0
    snapshot = np.load(tmp_path / "ant" / "episodes" / "ep_0000002.npz")
    assert (
        np.allclose(snapshot["goal_xy"], (10.0, -10.0))
        and np.linalg.norm(snapshot["true_start_xy"] - (-10, 10)) < 0.2
    )


def test_sweep_runs_every_learner_and_seed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["dsc-sweep", "--env", "pointmaze", "--initiations", "binary", "ivf", "--seeds", "0", "1"]
    argv += ["--episodes", "1", "--episode-steps", "8", "--option-horizon", "4", "--out", str(tmp_path)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    names = sorted(p.name for p in tmp_path.iterdir() if p.is_dir())
    assert names == [f"pointmaze_{m}_s{s}" for m in ("binary", "ivf") for s in (0, 1)]
    assert all(RunDir.open(tmp_path / n).finished for n in names) and printed.count("[done]") == 4


def test_bench_prints_the_ant_rows(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("gymnasium_robotics")
    assert main(["bench", "--seconds", "0.01", "--no-montezuma", "--sweeps", "0"]) == 0
    printed = capsys.readouterr().out
    assert "fourrooms sweep" not in printed
    for row in ("antmaze task", "antmaze physics", "antmaze dsc learners", "antmaze dsc episodes"):
        assert row in printed, row
