"""The train, eval, rank, plot and bench commands: tiny smoke runs and one-line errors with exit code 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from run_rows import untimed_rows
from test_runs import write_tiny_candidates

from grasp_affordance.cli.main import main
from grasp_affordance.runs import RANKING_FILE, MetricsTable, RunDir

TIMING = ("wall_s", "max_rss_gib")
"""The columns that time a run (wall-clock time, memory), the only ones two runs of one setting may differ in."""
TINY = [
    "--episodes", "2",
    "--eval-every", "1",
    "--eval-starts", "2",
    "--max-episode-steps", "15",
    "--learning-starts", "10",
    "--batch-size", "8",
    "--buffer-size", "500",
    "--no-progress",
]  # fmt: skip


Trained = tuple[int, Path, Path, Path]
"""Exit code, candidate file, run directory and rerun recording of the CLI-made tiny run."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Trained:
    """A tiny run made through the CLI, with a rerun recording of every rollout."""
    root = tmp_path_factory.mktemp("cli")
    candidates = write_tiny_candidates(root / "door.npz")
    out, rrd = root / "run", root / "view.rrd"
    args = ["train", "--candidates", str(candidates), "--out", str(out), *TINY]
    rc = main([*args, "--rerun", str(rrd), "--rerun-rollout-every", "1"])
    return rc, candidates, out, rrd


def test_train_writes_run_summary_plot_and_recording(
    trained: Trained, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, _, out, rrd = trained
    assert rc == 0
    run = RunDir.open(out)
    assert run.finished and run.read_summary()["episodes"] == 2
    assert (out / "training.png").read_bytes()[:4] == b"\x89PNG"
    assert rrd.read_bytes()[:4] == b"RRF2" and rrd.stat().st_size > 10_000
    assert not list(rrd.parent.glob(".view.rrd.*"))  # the temporary recording was renamed into place


def test_train_resume_extends_the_run(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, candidates, _, _ = trained
    out = tmp_path / "run"
    assert main(["train", "--candidates", str(candidates), "--out", str(out), *TINY]) == 0
    assert main(["train", "--out", str(out), "--resume", "--episodes", "3", "--no-progress"]) == 0
    extended = untimed_rows(out, TIMING)
    assert [r["episode"] for r in extended] == ["1", "2", "3"]
    printed = capsys.readouterr().out
    assert "success_rate" in printed and "training.png" in printed
    # The same run as one given 3 episodes from the start: the checkpoint holds every random stream.
    direct = tmp_path / "direct"
    assert (
        main(["train", "--candidates", str(candidates), "--out", str(direct), *TINY, "--episodes", "3"]) == 0
    )
    assert untimed_rows(direct, TIMING) == extended


def test_no_training_settings_means_the_default_run(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import grasp_affordance.cli.train as train_command

    _, candidates, _, _ = trained
    # The real default trains for minutes on the shipped candidates; the mechanism is the same with a tiny one.
    tiny = dict(zip(TINY[:-1:2], TINY[1:-1:2], strict=True))
    settings = {k.removeprefix("--").replace("-", "_"): int(v) for k, v in tiny.items()}
    monkeypatch.setattr(train_command, "DEFAULT_RUN", {**settings, "candidates": str(candidates)})
    assert main(["train", "--out", str(tmp_path / "d"), "--no-progress"]) == 0
    assert "no training settings given" in capsys.readouterr().out
    assert RunDir.open(tmp_path / "d").read_summary()["episodes"] == 2


def test_train_reads_its_candidate_file_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from grasp_affordance.grasps.candidates import CandidateSet

    candidates = write_tiny_candidates(tmp_path / "door.npz")
    read: list[str] = []
    load = CandidateSet.load

    def counted(path: str | Path) -> CandidateSet:
        read.append(str(path))
        return load(path)

    monkeypatch.setattr(CandidateSet, "load", counted)
    # The set names its task and the rerun view draws its grasps, beside the runner's own use of it.
    argv = ["train", "--candidates", str(candidates), "--out", str(tmp_path / "run")]
    assert main([*argv, *TINY, "--rerun", str(tmp_path / "view.rrd")]) == 0
    assert read == [str(candidates.resolve())]


def test_eval_and_rank(trained: Trained, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    _, _, out, _ = trained
    details = tmp_path / "details.csv"
    assert main(["eval", str(out), "--all", "--details", str(details)]) == 0
    printed = capsys.readouterr().out
    assert "accuracy" in printed and "true_size" in printed and "Brier score" in printed
    per_start = MetricsTable(details, index="start").read_columns()
    np.testing.assert_array_equal(per_start["start"], [0, 1, 2, 3])
    assert set(per_start) >= {"probability", "decision", "success", "on_moving_part"}
    assert main(["rank", str(out), "--top", "2"]) == 0
    printed = capsys.readouterr().out
    assert "on the moving part" in printed
    ranking = MetricsTable(out / RANKING_FILE, index="rank").read_columns()
    np.testing.assert_array_equal(np.sort(ranking["start"]), [0, 1, 2, 3])


def test_plot_command(trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, _, out, _ = trained
    assert main(["plot", str(out), "--out", str(tmp_path / "figs"), "--window", "1"]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        "fig10_optimism.png",
        "fig3_success.png",
        "fig8_initiation.png",
    ]


def test_plot_and_resume_read_past_a_damaged_row(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    _, _, out, _ = trained
    run = tmp_path / "run"
    shutil.copytree(out, run)
    for name in ("metrics.csv", "eval.csv"):
        lines = (run / name).read_text().splitlines(keepends=True)
        # A row with a non-numeric episode, then one with too few cells.
        (run / name).write_text("".join([*lines, "x" + lines[-1][1:], "garbage,row\n"]))
    assert main(["plot", str(run), "--out", str(tmp_path / "figs"), "--window", "1"]) == 0
    assert "damaged rows or cells skipped" in capsys.readouterr().err
    assert len(list((tmp_path / "figs").glob("fig8_*.png"))) == 1
    assert main(["train", "--out", str(run), "--resume", "--episodes", "3", "--no-progress"]) == 0
    assert [r["episode"] for r in RunDir.open(run).metrics.read_rows()] == ["1", "2", "3"]


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], expected: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert expected in err


def test_bad_inputs_are_one_line_errors(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, candidates, out, _ = trained
    _one_line_error(capsys, ["train", "--task", "dor"], "choose from 'door', 'lever', 'slide'")
    _one_line_error(
        capsys, ["train", "--learner", "svm"], "choose from 'random', 'binary', 'ivf', 'weighted'"
    )
    _one_line_error(
        capsys,
        ["train", "--candidates", str(tmp_path / "no.npz"), "--out", str(tmp_path / "r")],
        "does not exist",
    )
    assert not (tmp_path / "r").exists()
    _one_line_error(capsys, ["train", "--resume", "--out", str(tmp_path / "none")], "is not a run directory")
    _one_line_error(capsys, ["train", "--resume"], "--resume needs --out")
    _one_line_error(
        capsys, ["train", "--resume", "--out", str(out), "--learner", "ivf"], "only episodes may change"
    )
    _one_line_error(capsys, ["train", "--candidates", str(candidates), "--rerun", "x.txt"], "expects a .rrd")
    rrd = tmp_path / "failed.rrd"
    _one_line_error(
        capsys,
        ["train", "--candidates", str(candidates), "--out", str(out), "--rerun", str(rrd)],
        "already holds",
    )
    assert not list(tmp_path.glob(".failed.rrd.*"))  # the hook was closed: no temporary recording left behind
    _one_line_error(capsys, ["eval", str(tmp_path)], "is not a run directory")
    _one_line_error(capsys, ["rank", str(out), "--top", "0"], "--top must be at least 1")
    _one_line_error(capsys, ["bench", "nothing"], "valid: env, workload, train, candidates, ik, grasps, td3")
    _one_line_error(
        capsys, ["bench", "td3", "--steps", "5"], "--steps belongs to bench env, bench train, not"
    )
    _one_line_error(capsys, ["bench", "ik", "--threads", "2"], "--threads belongs to bench td3, not bench ik")
    _one_line_error(capsys, ["bench", "td3", "--threads", "0"], "--threads must be >= 1")
    _one_line_error(capsys, ["bench", "td3", "--rounds", "2"], "--rounds belongs to bench workload, not")
    _one_line_error(capsys, ["bench", "workload", "--rounds", "0"], "rounds must be >= 1")


def test_bench_train_smoke(trained: Trained) -> None:
    from grasp_affordance.bench.train import run_train_benchmark

    _, candidates, _, _ = trained
    result = run_train_benchmark(steps=20, candidates=str(candidates), batch=8)
    values = result.as_dict()
    for key in (
        "env_per_s",
        "td3_updates_per_s",
        "sb3_updates_per_s",
        "loop_steps_per_s",
        "sb3_learn_steps_per_s",
        "reset_s",
        "loop_episodes_per_step",
    ):
        assert values[key] > 0
    # t_env is one step plus the loop's share of a reset.
    assert values["loop_env_s"] == pytest.approx(
        1 / values["env_step_per_s"] + values["loop_episodes_per_step"] * values["reset_s"]
    )
    assert "loop >= 80%" in result.format()


def test_bench_env_smoke() -> None:
    from grasp_affordance.bench.env import run_env_benchmark

    result = run_env_benchmark(steps=16, repeats=2)
    assert result.substeps == 25 and result.steps == 16
    # Which is faster is the bench's to print (a ratio in one run), not a test's: under load they cross.
    assert result.physics_ms > 0 and result.lean_ms > 0 and result.robosuite_ms > 0
    assert "lean <= 2.0x physics" in result.format()


def test_bench_workload_smoke() -> None:
    from grasp_affordance.bench.workload import MODES, run_workload_benchmark

    result = run_workload_benchmark(episodes=1, rounds=2)
    assert [(r.round, r.steps > 0) for r in result.runs] == [(0, True)] * len(MODES) + [(1, True)] * len(
        MODES
    )
    assert [r.mode for r in result.runs[: len(MODES)]] != [r.mode for r in result.runs[len(MODES) :]]
    assert all(r.startup_s is not None and r.startup_s > 0 for r in result.runs)
    assert all(result.median(mode) > 0 for mode in MODES) and result.floor_s > 0
    assert "floor:" in result.format()


def test_usage_errors_and_odd_resumes_are_one_line(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["train", "--episodes", "many"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "invalid int value" in err and "--help" in err
    _one_line_error(
        capsys, ["candidates", "--mesh", str(tmp_path), "--position", "0", "0", "1"], "is a directory"
    )
    # A run killed before its first checkpoint: resume says it starts over.
    candidates = trained[1]
    fresh = tmp_path / "fresh"
    assert main(["train", "--candidates", str(candidates), "--out", str(fresh), *TINY]) == 0
    for checkpoint in (fresh / "checkpoints").iterdir():
        checkpoint.unlink()
    assert main(["train", "--out", str(fresh), "--resume", "--no-progress"]) == 0
    assert "no checkpoint yet" in capsys.readouterr().err


def test_an_unwritable_output_is_one_line_before_any_work(
    trained: Trained, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    _, candidates, out, _ = trained
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    under_file = blocker / "sub"
    cases = [
        (["candidates", "--object", "door", "--out", str(under_file / "c.npz")], "cannot write"),
        (["view", str(candidates), "--out", str(under_file / "v.rrd")], "cannot write"),
        (["plot", str(out), "--out", str(under_file)], "cannot write"),
        (["plot", str(out), "--out", "/proc/no_plots_here"], "cannot write"),
        (["train", "--candidates", str(candidates), "--out", str(under_file / "run"), *TINY], "cannot"),
    ]
    for argv, expected in cases:
        _one_line_error(capsys, argv, expected)
    # rank writes ranking.csv into the run: a run folder whose ranking.csv is a folder cannot take it.
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    (copy / RANKING_FILE).unlink(missing_ok=True)
    (copy / RANKING_FILE).mkdir()
    _one_line_error(capsys, ["rank", str(copy)], "cannot write")


def test_the_one_call_api_and_version(trained: Trained, capsys: pytest.CaptureFixture[str]) -> None:
    import subprocess
    import sys

    import grasp_affordance as ga

    _, _, out, _ = trained
    ranked = ga.rank_run(out)
    assert sorted(r.start for r in ranked) == [0, 1, 2, 3] and ranked[0].rank == 1
    assert len(ga.evaluate_run(out, every_start=True).starts) == 4
    assert ga.TrainConfig().task == "door"
    lazy = "import grasp_affordance, sys; print('torch' in sys.modules or 'robosuite' in sys.modules)"
    assert (
        subprocess.run([sys.executable, "-c", lazy], capture_output=True, text=True).stdout.strip() == "False"
    )
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"grasp-affordance {ga.__version__}"


def test_critic_options_reach_td3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from grasp_affordance.runs import MANIPULATION

    candidates = write_tiny_candidates(tmp_path / "door.npz")
    out = tmp_path / "run"
    args = ["train", "--candidates", str(candidates), "--out", str(out), *TINY, "--episodes", "1"]
    critic = ["--critic-layer-norm", "on", "--critic-lr", "1e-4", "--clip-targets", "on"]
    assert main([*args, *critic]) == 0
    stored = MANIPULATION.stored(out)
    assert stored.td3.critic_layer_norm and stored.td3.critic_lr == 1e-4
    # The door opens 0.3 rad from rest 0 for success, which then pays 1: no return exceeds 1.3.
    assert stored.clip_targets and stored.td3.target_range == pytest.approx((0.0, 1.3))
    _one_line_error(capsys, ["train", "--critic-layer-norm", "yes"], "expected on or off")
    _one_line_error(
        capsys, ["train", "--clip-targets", "on", "--reward", "dense"], "needs the progress reward"
    )
