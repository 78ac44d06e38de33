"""Algorithm 1: smoke runs of every method on both domains, exact resume, the CLI, Figure 11, and a seeded
learning check of the Figure 2 effect (binary accuracy falls as the true set grows; the IVF keeps up)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from run_rows import untimed_rows

from grasp_affordance.errors import InputError
from grasp_affordance.learning.trajectory import Trajectory
from grasp_affordance.runs.checkpoint import latest_checkpoint
from grasp_affordance.runs.rundir import RunDir
from hrl.accuracy import AccuracyConfig, AccuracyExperiment, list_snapshots, run_accuracy
from hrl.accuracy.fig11 import write_fig11
from hrl.cli import main
from hrl.fourrooms import FourRoomsConfig, FourRoomsDomain, distances_to, shortest_path_actions
from hrl.montezuma import MontezumaConfig
from hrl.rainbow import RainbowConfig

torch.set_num_threads(1)

TIMING = ("rollout_seconds", "update_seconds", "max_rss_gib")
"""Columns that differ between runs of the same seed."""


def _tiny(method: str, env: str = "fourrooms", optimism: str = "none", episodes: int = 2) -> AccuracyConfig:
    cfg = AccuracyConfig(
        env=env,  # type: ignore[arg-type]
        method=method,
        optimism=optimism,
        episodes=episodes,
        fourrooms=FourRoomsConfig(start_stride=26, horizon=8),
        montezuma=MontezumaConfig(obs="pixels", max_starts=2, horizon=3),
        rainbow=RainbowConfig(learning_starts=8, max_updates=3, buffer_size=4096),
        rollout_batch=64,
        checkpoint_every=1,
        snapshot_every=1,
    )
    init = cfg.initiation
    ivf = replace(init.ivf, learning_starts=8, min_updates=2, max_updates=3, buffer_size=4096)
    clf = replace(init.classifier, batch_size=4)
    return replace(cfg, initiation=replace(init, ivf=ivf, classifier=clf, gestation_period=1))


@pytest.mark.parametrize(
    ("method", "optimism"),
    [("binary", "none"), ("ivf", "none"), ("ivf", "competence"), ("weighted", "competence")],
)
def test_fourrooms_smoke_run_writes_a_run_directory(tmp_path: Path, method: str, optimism: str) -> None:
    summary = run_accuracy(_tiny(method, optimism=optimism), tmp_path / "run")
    run = RunDir.open(tmp_path / "run")
    cols = run.metrics.read_columns()
    assert list(cols["episode"]) == [1.0, 2.0]
    for key in ("accuracy", "true_size", "predicted_size", "accuracy_o3", "true_size_o0"):
        assert np.all((cols[key] >= 0) & (cols[key] <= 1))
    assert cols["predicted_size"][0] == 1.0  # the gestation period admits every start
    # Admitted executions that succeeded: during gestation every pair is admitted, so all the sweep's successes.
    assert cols["executed_successes"][0] == pytest.approx(cols["executed"][0] * cols["true_size"][0])
    assert np.all(cols["executed_successes"] <= cols["executed"])
    assert run.finished and summary["episodes"] == 2
    snaps = list_snapshots(run)
    assert [e for e, _ in snaps] == [1, 2]
    with np.load(snaps[-1][1]) as snap:
        assert snap["decisions"].shape == (10, 4)
        assert np.isnan(snap["values"]).all() == (method == "binary")


@pytest.mark.parametrize("method", ["binary", "ivf", "weighted"])
def test_montezuma_smoke_run(tmp_path: Path, method: str) -> None:
    optimism = "none" if method == "binary" else "competence"
    summary = run_accuracy(_tiny(method, env="montezuma", optimism=optimism, episodes=1), tmp_path / "run")
    run = RunDir.open(tmp_path / "run")
    cols = run.metrics.read_columns()
    assert len(cols["episode"]) == 1 and 0 <= cols["accuracy"][0] <= 1
    assert cols["env_steps"][0] <= 2 * 5 * 3
    assert cols["max_rss_gib"][0] > 0
    assert summary["memory"]["policy_capacity"] == 4096
    assert summary["memory"]["total_gib"] <= summary["memory"]["budget_gib"]
    # Pixel replay keeps frames once, and checkpoints them with their ids.
    assert summary["memory"]["policy_frames"] > 0
    raw = torch.load(latest_checkpoint(run.checkpoints)[1], weights_only=False)  # type: ignore[index]
    storage = raw["agent"]["replay"]["storage"]
    assert {"frames", "ids", "refs", "free"} <= set(storage)


def test_resume_continues_exactly(tmp_path: Path) -> None:
    cfg = _tiny("weighted", episodes=3)
    run_accuracy(cfg, tmp_path / "straight")
    run_accuracy(replace(cfg, episodes=1), tmp_path / "resumed")
    run_accuracy(cfg, tmp_path / "resumed", resume=True)
    straight = untimed_rows(tmp_path / "straight", TIMING)
    assert len(straight) == 3 and untimed_rows(tmp_path / "resumed", TIMING) == straight
    with pytest.raises(InputError):
        run_accuracy(cfg, tmp_path / "straight")  # exists, and no --resume
    with pytest.raises(InputError):
        run_accuracy(replace(cfg, seed=5), tmp_path / "straight", resume=True)


def test_config_rejects_bad_combinations() -> None:
    with pytest.raises(InputError):
        AccuracyConfig(method="binary", optimism="competence")
    with pytest.raises(InputError):
        AccuracyConfig(env="antmaze")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        AccuracyConfig(method="random")
    with pytest.raises(InputError):
        AccuracyConfig(episodes=0)


def test_cli_runs_draws_figure_11_and_reports_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cli"
    args = ["accuracy", "--method", "ivf", "--episodes", "1", "--out", str(out), "--start-stride", "26"]
    args += ["--horizon", "5", "--policy-updates", "2", "--ivf-updates", "2", "--gestation", "1"]
    assert main(args) == 0
    assert "accuracy" in capsys.readouterr().out
    png = write_fig11(out)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["fig11", str(out), "--episodes", "1", "7"]) == 2
    assert "no snapshot" in capsys.readouterr().err
    assert main(["accuracy", "--episodes", "1", "--out", str(out)]) == 2  # already a run there


class PracticePolicy:
    """A scripted option policy that improves with training: shortest-path actions with probability
    ``1 − exp(−updates / k)``, else a random turn or step. Input: FourRooms one-hot state ⊕ goal."""

    def __init__(self, domain: FourRoomsDomain, k: float, seed: int) -> None:
        self.domain = domain
        self.k = k
        self.rng = np.random.default_rng(seed)
        self.dist = {
            tuple(int(v) for v in g): distances_to(domain.layout, (int(g[0]), int(g[1])))
            for g in domain.subgoals
        }
        self.updates = 0

    def _decode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, h = self.domain.layout.width, self.domain.layout.height
        cells = np.stack([x[:, :w].argmax(1), x[:, w : w + h].argmax(1)], 1)
        g = x[:, w + h + 4 :]
        return cells, x[:, w + h : w + h + 4].argmax(1), np.stack([g[:, :w].argmax(1), g[:, w:].argmax(1)], 1)

    def _best(self, x: np.ndarray) -> np.ndarray:
        cells, dirs, goals = self._decode(x)
        out = np.zeros(len(x), dtype=np.int64)
        for key, dist in self.dist.items():
            sel = np.all(goals == np.array(key), axis=1)
            out[sel] = shortest_path_actions(self.domain.layout, dist, cells[sel], dirs[sel])
        return out

    def act(self, inputs: np.ndarray) -> np.ndarray:
        skilled = self.rng.random(len(inputs)) < 1 - np.exp(-self.updates / self.k)
        return np.where(skilled, self._best(inputs), self.rng.integers(0, 3, len(inputs)))

    def greedy(self, inputs: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(self._best(inputs.numpy()))

    def observe(self, trajectory: Trajectory) -> None:
        """Learning is scripted: nothing to store."""

    def update(self) -> dict[str, float]:
        self.updates += 1
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"updates": self.updates}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.updates = int(state["updates"])


def test_binary_accuracy_falls_as_the_policy_improves_while_the_ivf_keeps_up() -> None:
    """Figure 2's effect with an improving option policy: the true initiation set grows from ~0.05 to ~1; the
    binary classifier, trained on its old failures, keeps a small set and its accuracy falls; the IVF, a TD
    evaluation of the current policy, admits far more of the grown set."""
    base = AccuracyConfig(fourrooms=FourRoomsConfig(start_stride=5), hindsight=False)
    ivf = replace(base.initiation.ivf, learning_starts=256, min_updates=150, max_updates=150, lr=1e-3)
    base = replace(base, initiation=replace(base.initiation, ivf=ivf))
    domain = FourRoomsDomain(base.fourrooms)
    rows = {}
    for method in ("binary", "ivf"):
        experiment = AccuracyExperiment(
            replace(base, method=method), domain, PracticePolicy(domain, 3.0, seed=0)
        )
        rows[method] = [experiment.episode() for _ in range(8)]
    binary, ivf_rows = rows["binary"], rows["ivf"]
    for r in (binary, ivf_rows):
        assert r[0]["true_size"] < 0.15 and r[-1]["true_size"] > 0.9
    peak = max(r["accuracy"] for r in binary[1:4])
    late = np.mean([r["accuracy"] for r in binary[-2:]])
    assert late < peak - 0.2
    binary_size = np.mean([r["predicted_size"] for r in binary[-2:]])
    assert binary_size < 0.5
    assert np.mean([r["accuracy"] for r in ivf_rows[-2:]]) > late + 0.2
    # Against binary's set, not a fixed share: the IVF's last sets move by ~0.2 with float rounding alone (its
    # hand-written passes and its autograd reference: 0.46 and 0.64 on this seed, binary 0.19 under both).
    assert np.mean([r["predicted_size"] for r in ivf_rows[-2:]]) > 2 * binary_size


def test_cli_flags_select_the_authors_choices() -> None:
    from hrl.cli import accuracy_config, build_parser

    paper = accuracy_config(build_parser().parse_args(["accuracy", "--out", "x"]))
    assert paper.initiation.gestation_period == 5 and paper.initiation.ivf.threshold == 0.5
    assert (
        paper.initiation.ivf.discrete_readout == "policy" and not paper.initiation.weighted.improvement_prior
    )
    assert paper.optimism == "none"
    for spelling in ("--horizon", "--max-episode-steps"):  # the second as train spells a horizon
        assert (
            accuracy_config(
                build_parser().parse_args(["accuracy", "--out", "x", spelling, "7"])
            ).fourrooms.horizon
            == 7
        )
    for spelling in ("--learner", "--method"):  # the manipulation CLI's name, and the old one
        assert (
            accuracy_config(build_parser().parse_args(["accuracy", "--out", "x", spelling, "binary"])).method
            == "binary"
        )
    monte = accuracy_config(build_parser().parse_args(["accuracy", "--out", "x", "--env", "montezuma"]))
    assert monte.optimism == "competence" and monte.initiation.ivf.threshold == 0.5
    assert monte.initiation.ivf.discrete_readout == "policy"
    monte_binary = ["accuracy", "--out", "x", "--env", "montezuma", "--method", "binary"]
    assert accuracy_config(build_parser().parse_args(monte_binary)).optimism == "none"
    argv = ["accuracy", "--out", "x", "--env", "montezuma", "--gestation", "10", "--threshold", "0.4"]
    argv += ["--ivf-readout", "max", "--ivf-gamma", "1", "--end-on-life-loss", "--no-hindsight"]
    code = accuracy_config(build_parser().parse_args(argv))
    assert code.initiation.gestation_period == 10 and code.initiation.ivf.threshold == 0.4
    assert code.initiation.ivf.discrete_readout == "max" and code.initiation.ivf.gamma == 1.0
    assert code.montezuma.end_on_life_loss and code.montezuma.obs == "pixels" and not code.hindsight
    narrow = accuracy_config(build_parser().parse_args(["accuracy", "--out", "x", "--policy-width", "64"]))
    assert narrow.rainbow.hidden == 64 and narrow.rainbow.encoder is not None
    assert narrow.rainbow.encoder.hidden == (64,)
    pixels = ["accuracy", "--out", "x", "--env", "montezuma", "--policy-width", "64"]
    assert accuracy_config(build_parser().parse_args(pixels)).rainbow.encoder is None  # the CNN stays


def test_cli_refuses_the_other_domains_options_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, expected in (
        (["--env", "montezuma", "--start-stride", "2"], "--start-stride is an option of --env fourrooms"),
        (["--max-starts", "3"], "--max-starts is an option of --env montezuma"),
    ):
        assert main(["accuracy", "--out", "x", *argv]) == 2
        err = capsys.readouterr().err
        assert expected in err and err.count("\n") == 1
    assert main(["fig11", "x", "--episodes", "1", "2", "3"]) == 2
    assert capsys.readouterr().err == "hrl fig11: error: --episodes takes two snapshot episodes, got 3\n"


def test_option_trajectory_is_cut_after_the_first_success_with_the_goal_stacked() -> None:
    from hrl.accuracy.relabel import option_trajectory
    from hrl.domain import OptionRollout

    T = 5
    states = np.arange((T + 1) * 2, dtype=np.float32).reshape(T + 1, 2)
    rollout = OptionRollout(
        start_index=7,
        option=1,
        states=states,
        actions=np.arange(T, dtype=np.int64),
        reached=np.array([False, False, True, False, False]),
        ended=np.array([False, True, False, False, False]),
        achieved=states,
        positions=np.zeros((T + 1, 2)),
    )
    traj = option_trajectory(rollout, np.array([9.0, 9.0], dtype=np.float32))
    assert len(traj) == 3 and traj.start_index == 7
    np.testing.assert_array_equal(traj.observations, np.c_[states[:3], np.full((3, 2), 9.0)])
    np.testing.assert_array_equal(traj.next_observations[:, :2], states[1:4])
    np.testing.assert_array_equal(traj.rewards, [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(traj.terminals, [False, True, True])
    np.testing.assert_array_equal(traj.successes, [False, False, True])
    np.testing.assert_array_equal(traj.actions, [0, 1, 2])
    rollout.actions[0] = 99  # the trajectory does not share the rollout's arrays
    assert traj.actions[0] == 0


def test_runs_written_before_frame_replay_resume_with_whole_rows(tmp_path: Path) -> None:
    import json

    from hrl.accuracy.runner import load_config

    run_accuracy(_tiny("binary", episodes=1), tmp_path / "old")
    path = tmp_path / "old" / "config.json"
    stored = json.loads(path.read_text())
    assert stored["config"].pop("frame_replay") is True
    path.write_text(json.dumps(stored))
    assert load_config(RunDir.open(tmp_path / "old")).frame_replay is False
    old = load_config(RunDir.open(tmp_path / "old"))
    run_accuracy(replace(old, episodes=2), tmp_path / "old", resume=True)
    assert len(RunDir.open(tmp_path / "old").metrics.read_rows()) == 2
