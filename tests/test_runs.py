"""Run directories, metrics tables and checkpoints: round trips, crash safety, contracts."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.runs import (
    MetricsTable,
    RunDir,
    capture_rng,
    find_runs,
    format_table,
    latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    restore_rng,
    save_checkpoint,
)


def test_rundir_round_trip(tmp_path):
    config = {"task": "door", "seed": 3, "td3": {"batch_size": 256, "hidden": [256, 256]}}
    RunDir.create(tmp_path / "r", "manipulation", config)
    again = RunDir.open(tmp_path / "r")
    assert again.config() == config
    assert again.runner == "manipulation"
    assert again.differences(config) == []
    changed = dict(config, seed=4, td3={"batch_size": 128, "hidden": [256, 256]})
    assert again.differences(changed) == ["seed", "td3.batch_size"]
    assert again.differences(changed, ignore=["seed"]) == ["td3.batch_size"]
    assert not again.finished
    again.write_summary({"success_rate": 0.5})
    assert again.finished and again.read_summary() == {"success_rate": 0.5}
    again.clear_summary()
    assert not again.finished
    assert find_runs([tmp_path]) == [again]


def test_rundir_contracts(tmp_path):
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


def test_metrics_table_widens_and_reads_back(tmp_path):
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


def test_metrics_table_drops_a_torn_line_and_truncates(tmp_path):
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


def test_format_table_aligns():
    text = format_table([{"a": 1, "b": 0.5}, {"a": 10, "b": float("nan")}])
    assert text.splitlines() == ["a   b    ", "--  -----", " 1  0.500", "10      -"]


def test_checkpoint_round_trip_and_keep(tmp_path):
    d = tmp_path / "ckpt"
    for episode in (5, 10, 15):
        save_checkpoint(d, episode, {"weights": torch.arange(3.0) * episode, "buffer": np.ones(4)}, keep=2)
    assert [e for e, _ in list_checkpoints(d)] == [10, 15]
    episode, path = latest_checkpoint(d)
    state = load_checkpoint(path)
    assert episode == 15 and state["episode"] == 15
    torch.testing.assert_close(state["weights"], torch.tensor([0.0, 15.0, 30.0]))
    assert latest_checkpoint(tmp_path / "none") is None
    with pytest.raises(InputError, match="keep"):
        save_checkpoint(d, 20, {}, keep=0)
    (d / "ckpt_0000099.pt").write_bytes(b"garbage")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        load_checkpoint(d / "ckpt_0000099.pt")


def test_rng_capture_restores_every_stream():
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
