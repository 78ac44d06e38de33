"""Run directories, metrics tables and checkpoints: round trips, crash safety, contracts."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.runs import (
    EpisodeEvent,
    MetricsTable,
    RunDir,
    TrainConfig,
    TrainHooks,
    TrainResult,
    capture_rng,
    differences,
    find_runs,
    format_table,
    latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    restore_rng,
    save_checkpoint,
)


def test_rundir_round_trip(tmp_path: Path) -> None:
    config = {"task": "door", "seed": 3, "td3": {"batch_size": 256, "hidden": [256, 256]}}
    RunDir.create(tmp_path / "r", "manipulation", config)
    again = RunDir.open(tmp_path / "r")
    assert again.config() == config
    assert again.runner == "manipulation"
    assert differences(again.config(), config) == []
    changed = dict(config, seed=4, td3={"batch_size": 128, "hidden": [256, 256]})
    assert differences(again.config(), changed) == ["seed", "td3.batch_size"]
    assert differences(again.config(), changed, ignore=["seed"]) == ["td3.batch_size"]
    assert differences(config, {"task": "door"}) == ["seed", "td3.batch_size", "td3.hidden"]
    assert not again.finished
    again.write_summary({"success_rate": 0.5})
    assert again.finished and again.read_summary() == {"success_rate": 0.5}
    again.clear_summary()
    assert not again.finished
    assert find_runs([tmp_path]) == [again]


def test_rundir_contracts(tmp_path: Path) -> None:
    RunDir.create(tmp_path / "r", "manipulation", {})
    with pytest.raises(InputError, match="already holds a run"):
        RunDir.create(tmp_path / "r", "manipulation", {})
    with pytest.raises(InputError, match="not a run directory"):
        RunDir.open(tmp_path / "nothing")
    with pytest.raises(InputError, match="has not finished"):
        RunDir.open(tmp_path / "r").read_summary()
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.json").write_text("{not json")
    with pytest.raises(InputError, match="not readable JSON"):
        RunDir.open(tmp_path / "bad").config()


def test_metrics_table_widens_and_reads_back(tmp_path: Path) -> None:
    table = MetricsTable(tmp_path / "m.csv")
    table.append([{"episode": 1, "success": True, "return": 0.25}])
    table.append([{"episode": 2, "success": False, "return": 0.5, "loss": 1.5}])
    table.append([{"episode": 3, "success": True}])
    assert table.columns == ["episode", "success", "return", "loss"]
    cols = MetricsTable(tmp_path / "m.csv").read_columns()
    np.testing.assert_array_equal(cols["episode"], [1, 2, 3])
    np.testing.assert_array_equal(cols["success"], [1, 0, 1])
    np.testing.assert_array_equal(cols["loss"], [np.nan, 1.5, np.nan])
    np.testing.assert_array_equal(cols["return"], [0.25, 0.5, np.nan])
    with pytest.raises(InputError, match="index column"):
        table.append([{"success": True}])


def test_metrics_table_drops_a_torn_line_and_truncates(tmp_path: Path) -> None:
    path = tmp_path / "m.csv"
    table = MetricsTable(path)
    table.append([{"episode": e, "x": e / 10} for e in range(1, 6)])
    with path.open("a") as f:
        f.write("6,0.")  # a crash in the middle of a row
    assert [r["episode"] for r in table.read_rows()] == ["1", "2", "3", "4", "5"]
    table.truncate(3)
    assert path.read_text() == "episode,x\n1,0.1\n2,0.2\n3,0.3\n"
    table.append([{"episode": 4, "x": 4.0}])
    assert [r["x"] for r in table.read_rows()] == ["0.1", "0.2", "0.3", "4.0"]


def test_metrics_table_reads_past_damaged_rows_and_cells(tmp_path: Path) -> None:
    path = tmp_path / "m.csv"
    table = MetricsTable(path)
    table.append([{"episode": e, "x": e / 10, "name": "a"} for e in range(1, 5)])
    text = path.read_text().replace("\n2,0.2,a\n", "\ntwo,0.2,a\n").replace("\n3,0.3,a\n", "\n3,oops,a\n")
    path.write_text(text + "5,0.5\n")  # and a row with too few cells
    cols = table.read_columns()
    np.testing.assert_array_equal(cols["episode"], [1, 3, 4])
    np.testing.assert_array_equal(cols["x"], [0.1, np.nan, 0.4])
    assert "name" not in cols and table.skipped == 3  # two rows and one cell
    table.truncate(10)  # resuming drops what is damaged
    assert [r["episode"] for r in table.read_rows()] == ["1", "3", "4"] and table.skipped == 0


def test_format_table_aligns() -> None:
    text = format_table([{"a": 1, "b": 0.5}, {"a": 10, "b": float("nan")}])
    assert text.splitlines() == ["a   b    ", "--  -----", " 1  0.500", "10      -"]


def test_checkpoint_round_trip_and_keep(tmp_path: Path) -> None:
    d = tmp_path / "ckpt"
    for episode in (5, 10, 15):
        save_checkpoint(d, episode, {"weights": torch.arange(3.0) * episode, "buffer": np.ones(4)}, keep=2)
    assert [e for e, _ in list_checkpoints(d)] == [10, 15]
    latest = latest_checkpoint(d)
    assert latest is not None
    episode, path = latest
    state = load_checkpoint(path)
    assert episode == 15 and state["episode"] == 15
    torch.testing.assert_close(state["weights"], torch.tensor([0.0, 15.0, 30.0]))
    assert latest_checkpoint(tmp_path / "none") is None
    with pytest.raises(InputError, match="keep"):
        save_checkpoint(d, 20, {}, keep=0)
    (d / "ckpt_0000099.pt").write_bytes(b"garbage")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        load_checkpoint(d / "ckpt_0000099.pt")


class _Gadget:
    """An object whose unpickling would call a function: what a hostile checkpoint could hold."""

    def __reduce__(self) -> tuple[Any, ...]:
        return (print, ("this ran while loading",))


def test_a_checkpoint_holding_pickled_objects_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "ckpt_0000001.pt"
    for hostile in (_Gadget(), np.array([{"a": 1}], dtype=object)):
        torch.save({"episode": 1, "x": hostile}, path)
        with pytest.raises(InputError, match="could run code"):
            load_checkpoint(path)
    assert "this ran" not in capsys.readouterr().out
    # Arrays, numpy scalars and RNG states of every stream load.
    state = {"episode": 2, "a": np.arange(3, dtype=np.uint32), "x": np.float64(1.5), "rng": capture_rng({})}
    torch.save(state, path)
    loaded = load_checkpoint(path)
    assert loaded["x"] == 1.5 and loaded["a"].dtype == np.uint32


def test_rng_capture_restores_every_stream() -> None:
    rng = np.random.default_rng(7)
    state = capture_rng({"runner": rng})
    first = (rng.random(3), random.random(), np.random.random(), torch.rand(2))
    restore_rng(state, {"runner": rng})
    second = (rng.random(3), random.random(), np.random.random(), torch.rand(2))
    np.testing.assert_array_equal(first[0], second[0])
    assert first[1:3] == second[1:3]
    torch.testing.assert_close(first[3], second[3])
    with pytest.raises(InputError, match="no RNG state"):
        restore_rng(state, {"env": np.random.default_rng(0)})


# -- the training runner on a tiny task ------------------------------------------------------------------

HOME_QPOS = np.array([0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])


def write_tiny_candidates(path: Path) -> Path:
    """Four door starts around a free arm pose (two "grasps"); synthetic grasp poses, identity rotations."""
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.models import get_object, scene_metadata

    qpos = np.stack([HOME_QPOS, HOME_QPOS + 0.05, HOME_QPOS - 0.05, HOME_QPOS + np.eye(7)[0] * 0.1])
    T = np.repeat(np.eye(4)[None], 4, axis=0)
    T[:, :3, 3] = [[-0.15, -0.25, 1.07], [-0.15, -0.25, 1.07], [-0.45, -0.35, 1.0], [-0.45, -0.35, 1.0]]
    return CandidateSet(
        qpos=qpos,
        T_world_grasp=T,
        grasp_index=np.array([0, 0, 1, 1]),
        on_moving_part=np.array([True, True, False, False]),
        grasp_geom=np.array(["Door_handle", "Door_handle", "Door_frame", "Door_frame"]),
        grasp_body=np.array(["door", "door", "frame", "frame"]),
        ik_pos_err_m=np.zeros(4),
        ik_rot_err_rad=np.zeros(4),
        metadata=scene_metadata(get_object("door")),
    ).save(path)


def tiny_config(candidates: Path | str, **changes: Any) -> TrainConfig:
    """A run small enough for a test: 25-step episodes, learning after 30 steps, batch 16."""
    from grasp_affordance.learning import TD3Config

    base: dict[str, Any] = {
        "task": "door",
        "learner": "weighted",
        "optimism": "count",
        "episodes": 4,
        "eval_every": 2,
        "eval_starts": 2,
        "checkpoint_every": 2,
        "candidates": str(candidates),
        "max_episode_steps": 25,
        "td3": TD3Config(batch_size=16, learning_starts=30, buffer_size=4000),
    }
    return TrainConfig(**{**base, **changes})


def table(path: Path) -> list[dict[str, str]]:
    """A CSV's rows without the wall-clock column (the only one allowed to differ between equal runs)."""
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in MetricsTable(path).read_rows()]


Tiny = tuple[Path, TrainResult]
"""A tiny candidate file and a finished reference run on it."""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Tiny:
    """A candidate file and a reference run of 4 episodes in one go."""
    from grasp_affordance.runs import train

    root = tmp_path_factory.mktemp("tiny")
    candidates = write_tiny_candidates(root / "door_tiny.npz")
    reference = train(tiny_config(candidates), root / "reference")
    return candidates, reference


def test_reference_run_writes_the_run_directory(tiny: Tiny) -> None:
    _, ref = tiny
    run = ref.run
    assert run.finished and run.runner == "manipulation"
    rows = run.metrics.read_rows()
    assert [r["episode"] for r in rows] == ["1", "2", "3", "4"]
    for column in (
        "start",
        "grasp",
        "success",
        "return",
        "length",
        "score",
        "probability",
        "td3_critic_loss",
    ):
        assert column in rows[0]
    assert any(c.startswith("learner_") for c in rows[0])
    evals = run.evals.read_rows()
    assert [r["episode"] for r in evals] == ["2", "4"]
    assert {"accuracy", "true_size", "predicted_size", "score_weighted_success", "train_success_rate"} <= set(
        evals[0]
    )
    assert [e for e, _ in list_checkpoints(run.checkpoints)] == [4]
    cached = list((run.path / "start_observations").glob("*.npy"))
    assert len(cached) == 1 and np.load(cached[0]).shape == (4, 51)
    assert ref.summary["episodes"] == 4 and ref.summary["total_steps"] > 0
    assert RunDir.open(run.path).read_summary() == ref.summary


def test_resume_is_exact(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.runs import train

    candidates, ref = tiny
    half = train(tiny_config(candidates, episodes=2), tmp_path / "half")
    assert half.summary["episodes"] == 2
    resumed = train(tiny_config(candidates), tmp_path / "half", resume=True)
    assert resumed.summary["episodes"] == 4
    assert table(resumed.run.metrics.path) == table(ref.run.metrics.path)
    assert table(resumed.run.evals.path) == table(ref.run.evals.path)


class _InterruptAt(TrainHooks):
    """Presses Ctrl-C right after episode ``episode``."""

    def __init__(self, episode: int) -> None:
        self.episode = episode

    def on_episode(self, event: EpisodeEvent) -> None:
        if event.episode == self.episode:
            raise KeyboardInterrupt


def test_interrupt_checkpoints_and_resume_drops_rows_after_it(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.runs import train

    candidates, ref = tiny
    config = tiny_config(candidates, checkpoint_every=100)
    with pytest.raises(KeyboardInterrupt):
        train(config, tmp_path / "r", hooks=_InterruptAt(3))
    run = RunDir.open(tmp_path / "r")
    assert not run.finished
    assert [e for e, _ in list_checkpoints(run.checkpoints)] == [3]
    # A crash after the checkpoint leaves rows the checkpoint does not know about: resume must drop them.
    run.metrics.append([{"episode": 4, "start": 0, "success": 1}])
    resumed = train(config, tmp_path / "r", resume=True)
    assert table(resumed.run.metrics.path) == table(ref.run.metrics.path)
    assert table(resumed.run.evals.path) == table(ref.run.evals.path)


def test_resume_contracts(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.runs import train

    candidates, ref = tiny
    with pytest.raises(InputError, match=r"only episodes may change.*'learner'"):
        train(tiny_config(candidates, learner="ivf"), ref.run.path, resume=True)
    with pytest.raises(InputError, match="already holds a run"):
        train(tiny_config(candidates), ref.run.path)
    with pytest.raises(InputError, match="not a run directory"):
        train(tiny_config(candidates), tmp_path / "none", resume=True)
    with pytest.raises(InputError, match="does not exist"):
        train(tiny_config(tmp_path / "missing.npz"), tmp_path / "new")
    assert not (tmp_path / "new").exists()


def test_a_run_started_before_a_setting_existed_resumes_with_its_default(tiny: Tiny, tmp_path: Path) -> None:
    import json
    import shutil

    from grasp_affordance.runs import train

    candidates, ref = tiny
    old = tmp_path / "old"
    shutil.copytree(ref.run.path, old)
    record = json.loads((old / "config.json").read_text())
    del record["config"]["replay_max_abs"]
    # A run of the retired worker process (its TD3 updates in a second process) continues inline.
    record["config"]["updates"] = "worker"
    (old / "config.json").write_text(json.dumps(record))
    assert train(tiny_config(candidates, episodes=5), old, resume=True).summary["episodes"] == 5
    assert "updates" not in json.loads((old / "config.json").read_text())["config"]


def test_a_run_is_held_by_one_process_and_never_shrinks(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.runs import train

    candidates, ref = tiny
    run = RunDir.open(ref.run.path)
    with run.lock():
        with pytest.raises(InputError, match="in use by another process"):
            train(tiny_config(candidates, episodes=6), ref.run.path, resume=True)
        with pytest.raises(InputError, match="in use"), run.lock():
            pass
    with pytest.raises(InputError, match="has done 4 episodes"):
        train(tiny_config(candidates, episodes=3), ref.run.path, resume=True)
    assert RunDir.open(ref.run.path).config()["episodes"] == 4  # config.json untouched


def test_a_changed_candidate_file_is_refused_on_resume_and_evaluation(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.runs import load_trainer, train

    candidates = write_tiny_candidates(tmp_path / "set.npz")
    train(tiny_config(candidates, episodes=2), tmp_path / "run")
    changed = CandidateSet.load(candidates)
    changed.qpos[0, 0] += 0.01
    changed.save(candidates)
    with pytest.raises(InputError, match="changed since the run started"):
        train(tiny_config(candidates), tmp_path / "run", resume=True)
    with pytest.raises(InputError, match="changed since the run started"):
        load_trainer(tmp_path / "run")


def test_a_run_made_with_a_relative_candidate_path_loads_from_another_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from grasp_affordance.runs import load_trainer, train

    campaign = tmp_path / "campaign"
    write_tiny_candidates(campaign / "runs" / "candidates" / "set.npz")
    monkeypatch.chdir(campaign)  # as a sweep stores it: relative to the folder it ran in
    train(tiny_config("runs/candidates/set.npz", episodes=2), Path("runs") / "run")
    monkeypatch.chdir(tmp_path)
    trainer = load_trainer(campaign / "runs" / "run")
    try:
        assert trainer.episode == 2 and len(trainer.candidates) == 4
    finally:
        trainer.close()
    (campaign / "runs" / "candidates" / "set.npz").rename(tmp_path / "moved.npz")
    with pytest.raises(InputError, match="does not exist"):
        load_trainer(campaign / "runs" / "run")


def test_start_observations_are_cached_by_key_and_recomputed_when_unreadable(tmp_path: Path) -> None:
    from grasp_affordance.runs.start_cache import cached_start_observations

    calls = []

    def compute() -> np.ndarray:
        calls.append(1)
        return np.full((3, 2), float(len(calls)), dtype=np.float32)

    run, shared = tmp_path / "run", tmp_path / "shared"
    first = cached_start_observations("k", (3, 2), compute, [run, shared])
    assert len(calls) == 1 and (run / "k.npy").is_file() and (shared / "k.npy").is_file()
    (run / "k.npy").unlink()
    again = cached_start_observations("k", (3, 2), compute, [run, shared])
    assert len(calls) == 1 and np.array_equal(first, again) and (run / "k.npy").is_file()
    (run / "k.npy").write_bytes(b"\x93NUMPY truncated")
    (shared / "k.npy").write_bytes(b"")
    cached_start_observations("k", (3, 2), compute, [run, shared])
    assert len(calls) == 2
    cached_start_observations("other", (3, 2), compute, [run, shared])
    cached_start_observations("k", (4, 2), compute, [run, shared])  # a wrong shape is not reused
    assert len(calls) == 4


def test_the_replay_guard_keeps_absurd_transitions_out_and_counts_them(tiny: Tiny, tmp_path: Path) -> None:
    from grasp_affordance.runs import train

    candidates, _ = tiny
    # Every observation holds entries above 1e-3, so every transition counts as absurd here.
    result = train(tiny_config(candidates, episodes=2, replay_max_abs=1e-3), tmp_path / "guarded")
    rows = result.run.metrics.read_rows()
    assert [int(r["replay_rejected"]) for r in rows] == [int(r["length"]) for r in rows]
    assert all(r["td3_critic_loss"] in ("", "nan") for r in rows)
    with pytest.raises(InputError, match="replay_max_abs"):
        tiny_config(candidates, replay_max_abs=0.0)


def test_load_trainer_evaluates_and_ranks(tiny: Tiny) -> None:
    from grasp_affordance.runs import load_trainer, rank_starts

    _, ref = tiny
    trainer = load_trainer(ref.run.path)
    try:
        assert trainer.episode == 4
        ev = trainer.evaluate(np.arange(4))
        p = trainer.learner.probability(trainer.start_observations)
        scores = trainer.learner.scores(trainer.start_observations, starts=trainer.starts)
    finally:
        trainer.close()
    assert ev.successes.shape == ev.decisions.shape == (4,)
    assert 0.0 <= ev.accuracy <= 1.0 and ev.scores.shape == (4,)
    assert np.all((p >= 0) & (p <= 1))
    ranked = rank_starts(p, scores, trainer.candidates)
    assert sorted(r.start for r in ranked) == [0, 1, 2, 3]
    assert [r.rank for r in ranked] == [1, 2, 3, 4]


# -- pure parts: configs, evaluation maths, ranking --------------------------------------------------------


def test_train_config_validation_names_valid_values() -> None:
    with pytest.raises(InputError, match="task 'dor' is not known; valid: door, lever, slide"):
        TrainConfig(task="dor")
    with pytest.raises(InputError, match="random, binary, ivf, weighted"):
        TrainConfig(learner="svm")
    with pytest.raises(InputError, match="random learner takes no optimism"):
        TrainConfig(learner="random", optimism="count")
    with pytest.raises(InputError, match="eval_starts"):
        TrainConfig(eval_starts=0)
    with pytest.raises(InputError, match="episodes"):
        TrainConfig(episodes=0)
    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="no GPU"):
            TrainConfig(device="cuda")


def test_config_json_round_trip() -> None:
    import json

    from grasp_affordance.learning import TD3Config
    from grasp_affordance.runs import config_from_dict, config_to_dict

    config = TrainConfig(task="slide", eval_starts=7, td3=TD3Config(hidden=(64, 32)), max_episode_steps=40)
    data = json.loads(json.dumps(config_to_dict(config)))
    assert data["td3"]["hidden"] == [64, 32]
    assert config_from_dict(TrainConfig, data) == config
    with pytest.raises(InputError, match="no settings \\['colour'\\]"):
        config_from_dict(TrainConfig, {**data, "colour": "red"})


def test_runs_written_with_the_retired_goal_as_channels_load_and_resume(tmp_path: Path) -> None:
    from grasp_affordance.runs import MANIPULATION, config_to_dict, held_run

    config = TrainConfig(task="slide")
    data = config_to_dict(config)
    for part in ("classifier", "ivf"):  # as every run wrote it before goal conditioning went
        data["initiation"][part]["encoder"]["goal_as_channels"] = False
    RunDir.create(tmp_path / "old", "manipulation", data)
    assert MANIPULATION.stored(tmp_path / "old") == config
    with held_run(MANIPULATION, config, tmp_path / "old", resume=True):
        pass
    # Resuming rewrites the record as the package reads it.
    assert "goal_as_channels" not in RunDir.open(tmp_path / "old").config_path.read_text()
    data["initiation"]["ivf"]["encoder"]["goal_as_channels"] = True  # a goal-image run cannot be reproduced
    RunDir.create(tmp_path / "goals", "manipulation", data)
    with pytest.raises(InputError, match="goal_as_channels"):
        MANIPULATION.stored(tmp_path / "goals")


def test_targets_are_clipped_by_default_with_the_progress_reward_and_older_runs_stay_unclipped(
    tiny: Tiny, tmp_path: Path
) -> None:
    from grasp_affordance.grasps import CandidateSet
    from grasp_affordance.runs import MANIPULATION, config_to_dict, held_run, resolve_task

    candidates, _ = tiny
    cands = CandidateSet.load(candidates)
    default = resolve_task(tiny_config(candidates), cands)
    # The door opens 0.3 rad from rest 0 for success, which then pays 1: no return lies outside [0, 1.3].
    assert default.clip_targets is True and default.td3.target_range == pytest.approx((0.0, 1.3))
    for unclipped in ({"clip_targets": False}, {"reward": "dense"}):
        config = resolve_task(tiny_config(candidates, **unclipped), cands)
        assert config.clip_targets is False and config.td3.target_range is None
    with pytest.raises(InputError, match="needs the progress reward"):
        tiny_config(candidates, clip_targets=True, reward="dense")
    # A run written before the setting existed ran unclipped, and resumes so.
    old = resolve_task(tiny_config(candidates, clip_targets=False), cands)
    record = config_to_dict(old)
    del record["clip_targets"]
    RunDir.create(tmp_path / "old", "manipulation", record)
    assert MANIPULATION.stored(tmp_path / "old") == old
    with held_run(MANIPULATION, old, tmp_path / "old", resume=True):
        pass
    with (
        pytest.raises(InputError, match="clip_targets"),
        held_run(MANIPULATION, default, tmp_path / "old", True),
    ):
        pass


def test_train_grid_keeps_valid_runs_once() -> None:
    from grasp_affordance.runs import train_grid

    grid = train_grid(
        TrainConfig(episodes=3), ["door"], ["random", "binary", "ivf"], ["none", "competence"], [0, 1]
    )
    names = [c.name for c in grid]
    # Seed by seed: random once (it takes no bonus), binary without competence (it has no IVF).
    assert names == [
        "door_random_none_s0",
        "door_binary_none_s0",
        "door_ivf_none_s0",
        "door_ivf_competence_s0",
        "door_random_none_s1",
        "door_binary_none_s1",
        "door_ivf_none_s1",
        "door_ivf_competence_s1",
    ]
    assert all(c.episodes == 3 for c in grid)
    with pytest.raises(InputError, match="empty"):
        train_grid(TrainConfig(), [], ["ivf"], ["none"], [0])


def test_calibration_of_known_probabilities() -> None:
    from grasp_affordance.runs.calibration import brier_score, reliability

    p = np.array([0.05, 0.05, 0.95, 0.95, 0.5, 0.5])
    y = np.array([False, False, True, True, True, False])
    assert brier_score(p, y) == pytest.approx((4 * 0.05**2 + 2 * 0.25) / 6)
    bins = reliability(p, y, n_bins=2)
    assert [b.n_starts for b in bins] == [2, 4]
    assert bins[0].success_rate == 0.0 and bins[1].success_rate == 0.75
    assert bins[1].mean_probability == pytest.approx(0.725)
    with pytest.raises(InputError, match=r"\[0, 1\]"):
        brier_score(np.array([1.5]), np.array([True]))
    with pytest.raises(InputError, match="one probability per outcome"):
        reliability(np.array([0.5]), np.array([True, False]))


def test_evaluation_measures() -> None:
    from grasp_affordance.runs import Evaluation

    ev = Evaluation(
        starts=np.array([0, 2, 3]),
        decisions=np.array([True, False, True]),
        successes=np.array([True, False, False]),
        scores=np.array([3.0, 9.0, 1.0, 0.0]),
    )
    assert ev.accuracy == pytest.approx(2 / 3)
    assert ev.true_size == pytest.approx(1 / 3)
    assert ev.predicted_size == pytest.approx(2 / 3)
    # Starts drawn ∝ score among the evaluated ones: p = (3, 1, 0) / 4, only start 0 succeeds.
    assert ev.score_weighted_success == pytest.approx(0.75)
    assert ev.row(10)["episode"] == 10 and ev.row(10)["n_starts"] == 3
    with pytest.raises(InputError, match=r"two \(M,\) arrays"):
        Evaluation(
            decisions=np.array([True]),
            successes=np.array([True, False]),
            starts=np.zeros(1),
            scores=np.ones(1),
        )


def test_rank_starts_orders_and_writes(tmp_path: Path) -> None:
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.runs import moving_precision, rank_starts, write_ranking

    cs = CandidateSet.load(write_tiny_candidates(tmp_path / "c.npz"))
    ranked = rank_starts(np.array([0.2, 0.9, 0.9, 0.1]), np.array([0.2, 0.9, 1.4, 0.1]), cs)
    assert [r.start for r in ranked] == [2, 1, 0, 3]
    assert ranked[0].grasp_geom == "Door_frame" and not ranked[0].on_moving_part
    assert moving_precision(ranked, 2) == 0.5
    write_ranking(tmp_path / "ranking.csv", ranked)
    rows = MetricsTable(tmp_path / "ranking.csv", index="rank").read_rows()
    assert [r["start"] for r in rows] == ["2", "1", "0", "3"]
    with pytest.raises(InputError, match="one probability and one score per start"):
        rank_starts(np.zeros(3), np.zeros(3), cs)


def test_deferred_interrupt_waits_for_the_loop_then_gives_way() -> None:
    import os
    import signal

    from grasp_affordance.runs import DeferredInterrupt

    before = signal.getsignal(signal.SIGINT)
    with DeferredInterrupt("stopping soon") as interrupt:
        os.kill(os.getpid(), signal.SIGINT)
        assert interrupt.requested
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_sigterm_is_deferred_like_ctrl_c() -> None:
    import os
    import signal

    from grasp_affordance.runs import DeferredInterrupt

    before = signal.getsignal(signal.SIGTERM)
    with DeferredInterrupt("preempted") as interrupt:
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupt.requested
    assert signal.getsignal(signal.SIGTERM) is before
