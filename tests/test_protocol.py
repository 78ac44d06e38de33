"""The paper protocol: its settings, departures from it, per-seed candidate sets, the behaviour-policy
evaluation, and the provenance a run records."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from test_runs import table, tiny_config, write_tiny_candidates

from grasp_affordance.cli.main import main
from grasp_affordance.errors import InputError
from grasp_affordance.runs import (
    PAPER_SETTINGS,
    RunDir,
    TrainConfig,
    config_to_dict,
    departures,
    flatten,
    paper_candidates_path,
    protocol_config,
    train,
    train_grid,
    with_paper_candidates,
)


def test_paper_protocol_sets_every_paper_setting_and_names_itself() -> None:
    config = protocol_config("paper")
    flat = flatten(config_to_dict(config))
    assert config.protocol == "paper"
    for key, value in PAPER_SETTINGS.items():
        assert flat[key] == value, key
    # The project's defaults differ in every one of them (else it would not be a setting of the protocol).
    project = flatten(config_to_dict(TrainConfig()))
    assert all(project[k] != v for k, v in PAPER_SETTINGS.items())
    assert departures(protocol_config("project")) == []
    with pytest.raises(InputError, match="protocol 'nope' is not known; valid: project, paper"):
        protocol_config("nope")


def test_a_setting_given_on_top_of_the_protocol_is_kept_and_named_a_departure() -> None:
    paper = dataclasses.replace(protocol_config("paper"), candidates="lever_paper_s0.npz")
    assert departures(paper) == []
    ablation = dataclasses.replace(paper, clip_targets=True)
    assert departures(ablation) == ["clip_targets=True"]
    shipped = dataclasses.replace(paper, candidates="")
    assert departures(shipped) == ["candidates='' (the shipped set, not the seed's own)"]


def test_paper_candidates_are_one_file_per_task_and_seed_reused_once_made(tmp_path: Path) -> None:
    made = paper_candidates_path(tmp_path, "lever", 2)
    made.write_bytes(b"made earlier")  # an existing set is taken as it is (the run checks its hash)
    config = dataclasses.replace(protocol_config("paper"), task="lever", seed=2)
    assert with_paper_candidates(config, tmp_path).candidates == str(made)
    assert made.read_bytes() == b"made earlier"
    # The project protocol, a set of the run's own and task candidates keep theirs.
    assert with_paper_candidates(TrainConfig(task="lever"), tmp_path).candidates == ""
    own = dataclasses.replace(config, candidates="mine.npz")
    assert with_paper_candidates(own, tmp_path).candidates == "mine.npz"


def test_grid_with_default_optimism_is_figure_3s_learners_seed_by_seed() -> None:
    grid = train_grid(TrainConfig(), ["lever"], ["weighted", "binary", "ivf", "random"], ["default"], [0, 1])
    assert [c.name for c in grid] == [
        "lever_weighted_count_s0",
        "lever_binary_none_s0",
        "lever_ivf_count_s0",
        "lever_random_none_s0",
        "lever_weighted_count_s1",
        "lever_binary_none_s1",
        "lever_ivf_count_s1",
        "lever_random_none_s1",
    ]


def test_behaviour_evaluation_is_noisy_repeatable_and_leaves_training_alone(tmp_path: Path) -> None:
    candidates = write_tiny_candidates(tmp_path / "door.npz")
    noisy = dict(eval_policy="behaviour", eval_starts=None, learner="ivf")
    often = train(tiny_config(candidates, eval_every=1, **noisy), tmp_path / "often")
    rarely = train(tiny_config(candidates, eval_every=4, **noisy), tmp_path / "rarely")
    assert table(often.run.metrics.path) == table(rarely.run.metrics.path)
    last = [r for r in table(often.run.evals.path) if r["episode"] == "4"]
    assert last == table(rarely.run.evals.path)
    from grasp_affordance.runs import load_trainer

    trainer = load_trainer(often.run.path)
    try:
        obs = trainer.start_observations[0]
        greedy = trainer.greedy(obs)
        first, again = trainer.evaluation_policy(), trainer.evaluation_policy()
        a, b = first(obs), again(obs)
        # The same noise whenever the evaluation is taken, and noise it is (σ 0.05 around the greedy action).
        assert np.array_equal(a, b) and not np.allclose(a, greedy)
        assert np.abs(a - greedy).max() < 0.5
    finally:
        trainer.close()


def test_a_run_records_its_environment_inputs_and_code_and_refuses_another_environment(
    tmp_path: Path,
) -> None:
    candidates = write_tiny_candidates(tmp_path / "door.npz")
    config = tiny_config(candidates, episodes=2, tip_forces="raw")
    result = train(config, tmp_path / "r")
    record = RunDir.open(result.run.path).provenance()
    assert record["environment"]["tip_forces"] == "raw"
    assert record["environment"]["controller"]["torque_rate_limit"] == [10.0] * 5 + [5.0] * 2
    assert record["environment"]["horizon"] == 25
    assert record["candidates"]["starts"] == 4 and len(record["candidates"]["sha256"]) == 64
    assert [s["from_episode"] for s in record["code"]] == [0]
    assert result.summary["protocol"] == "project" and result.summary["departures_from_protocol"] == []
    # Resumed: one more session in the record, the settings untouched.
    train(dataclasses.replace(config, episodes=3), tmp_path / "r", resume=True)
    record = RunDir.open(result.run.path).provenance()
    assert [s["from_episode"] for s in record["code"]] == [0, 2]
    # A run whose environment differs from what this code builds is not continued on it.
    path = result.run.config_path
    stored = json.loads(path.read_text())
    stored["provenance"]["environment"]["progress_clip"] = 0.25
    path.write_text(json.dumps(stored))
    with pytest.raises(InputError, match=r"trained on another environment \(changed: progress_clip\)"):
        train(dataclasses.replace(config, episodes=4), tmp_path / "r", resume=True)


def test_train_cli_paper_protocol_notes_departures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    candidates = write_tiny_candidates(tmp_path / "door.npz")
    argv = ["train", "--protocol", "paper", "--candidates", str(candidates), "--out", str(tmp_path / "r")]
    tiny = ["--episodes", "1", "--eval-every", "1", "--eval-starts", "1", "--max-episode-steps", "12"]
    assert main([*argv, *tiny, "--clip-targets", "on", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "departs from the paper protocol: clip_targets=True" in err
    stored = RunDir.open(tmp_path / "r").config()
    assert stored["protocol"] == "paper" and stored["clip_targets"] is True
    assert stored["initiation"]["ivf"]["n_critics"] == 2 and stored["eval_policy"] == "behaviour"
