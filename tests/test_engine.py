"""The run engine on a toy experiment (open, exact resume, migration, clean-up of a failed start), and every
committed run directory of docs/results read and resumed through its one migration."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from grasp_affordance.errors import InputError
from grasp_affordance.runs import (
    MANIPULATION,
    Experiment,
    RunDir,
    RunKind,
    held_run,
    list_checkpoints,
    migrate,
    run_experiment,
)
from hrl.accuracy.runner import ACCURACY
from hrl.dsc.runner import DSC

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
KINDS: dict[str, RunKind[Any]] = {kind.runner: kind for kind in (MANIPULATION, ACCURACY, DSC)}


@dataclass(frozen=True)
class CountConfig:
    """A toy run: each episode draws one number."""

    seed: int = 0
    """Seeds the draws."""
    episodes: int = 5
    """Episodes to run."""
    checkpoint_every: int = 2
    """Episodes between checkpoints."""
    keep_checkpoints: int = 1
    """Newest checkpoints kept."""
    scale: float = 1.0
    """Multiplies every draw."""


COUNT = RunKind("count", CountConfig, {"scale": 2.0})
"""Runs written before ``scale`` existed drew numbers twice as large."""


class Count(Experiment):
    """Draws a number per episode into ``metrics.csv``; fails in ``fail_at`` if given."""

    def __init__(self, cfg: CountConfig, run: RunDir, fail_at: int | None = None) -> None:
        self.cfg, self.run, self.fail_at = cfg, run, fail_at
        self.rng = np.random.default_rng(cfg.seed)
        self.total = 0.0
        self.started_at: int | None = None
        self.after: list[int] = []

    def start(self, episode: int) -> None:
        self.started_at = episode

    def run_episode(self, n: int) -> None:
        if n == self.fail_at:
            raise RuntimeError("episode failed")
        draw = self.cfg.scale * float(self.rng.random() + np.random.random())
        self.total += draw
        self.run.metrics.append([{"episode": n, "draw": draw, "total": self.total}])

    def after_episode(self, n: int) -> None:
        self.after.append(n)

    def generators(self) -> dict[str, np.random.Generator]:
        return {"draws": self.rng}

    def state_dict(self) -> dict[str, Any]:
        return {"total": self.total}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.total = float(state["total"])

    def summary(self) -> dict[str, Any]:
        return {"total": self.total}


def _run(cfg: CountConfig, out: Path, resume: bool = False, fail_at: int | None = None) -> Count:
    made: list[Count] = []

    def build(run: RunDir) -> Count:
        made.append(Count(cfg, run, fail_at))
        return made[-1]

    run_experiment(COUNT, cfg, out, resume, build)
    return made[0]


def test_a_resumed_run_continues_exactly_and_records_its_new_budget(tmp_path: Path) -> None:
    np.random.seed(0)
    straight = _run(CountConfig(), tmp_path / "straight")
    assert straight.after == [1, 2, 3, 4, 5] and straight.started_at == 0
    np.random.seed(0)
    _run(CountConfig(episodes=3), tmp_path / "split")
    np.random.seed(1)  # the process-wide stream is restored too
    resumed = _run(CountConfig(), tmp_path / "split", resume=True)
    assert resumed.started_at == 3 and resumed.after == [4, 5]
    a, b = (RunDir.open(tmp_path / p) for p in ("straight", "split"))
    assert a.metrics.read_rows() == b.metrics.read_rows() and a.read_summary() == b.read_summary()
    assert b.config()["episodes"] == 5 and [e for e, _ in list_checkpoints(b.checkpoints)] == [5]
    # every runner's run records the code and the numeric platform of each session, with the episode it
    # started from (the CPU's kernel path sets the float rounding a run repeats only on its own kind of CPU)
    sessions = b.provenance()["code"]
    assert [s["from_episode"] for s in sessions] == [0, 3] and all("commit" in s for s in sessions)
    capability = torch.backends.cpu.get_cpu_capability()
    assert all(s["platform"]["cpu_capability"] == capability for s in sessions)
    assert all(s["platform"]["torch"] == torch.__version__ for s in sessions)


def test_resume_refuses_other_settings_fewer_episodes_and_a_missing_run(tmp_path: Path) -> None:
    _run(CountConfig(episodes=4), tmp_path / "r")
    before = (tmp_path / "r" / "config.json").read_text()
    with pytest.raises(InputError, match=r"only episodes may change.*'seed'"):
        _run(CountConfig(seed=1), tmp_path / "r", resume=True)
    with pytest.raises(InputError, match="has done 4 episodes"):
        _run(CountConfig(episodes=3), tmp_path / "r", resume=True)
    assert (tmp_path / "r" / "config.json").read_text() == before
    with pytest.raises(InputError, match="already holds a run"):
        _run(CountConfig(), tmp_path / "r")
    with pytest.raises(InputError, match="not a run directory"):
        _run(CountConfig(), tmp_path / "none", resume=True)
    RunDir.create(tmp_path / "other", "manipulation", {})
    with pytest.raises(InputError, match="holds a 'manipulation' run, not a 'count' one"):
        _run(CountConfig(), tmp_path / "other", resume=True)


def test_a_new_run_that_fails_before_its_first_episode_leaves_nothing(tmp_path: Path) -> None:
    out = tmp_path / "made" / "run"
    with pytest.raises(RuntimeError):
        _run(CountConfig(), out, fail_at=1)
    assert not (tmp_path / "made").exists()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="holds no run"):
        _run(CountConfig(), mine)
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    with pytest.raises(RuntimeError):
        _run(CountConfig(), out, fail_at=2)  # one episode done: the run stays, to be resumed
    assert len(RunDir.open(out).metrics.read_rows()) == 1


def test_an_old_record_migrates_once_and_resumes_as_it_ran(tmp_path: Path) -> None:
    assert migrate(
        {"a": 1, "goal_as_channels": False, "n": {"goal_as_channels": True, "b": 2}},
        {"c": 3, "n": {"d": 4}, "e": {"f": 5}},
    ) == {"a": 1, "c": 3, "n": {"goal_as_channels": True, "b": 2, "d": 4}, "e": {"f": 5}}
    _run(CountConfig(episodes=2, scale=2.0), tmp_path / "old")
    path = tmp_path / "old" / "config.json"
    record = json.loads(path.read_text())
    del record["config"]["scale"]  # written before the setting existed
    path.write_text(json.dumps(record))
    old = COUNT.stored(tmp_path / "old")
    assert old.scale == 2.0
    with pytest.raises(InputError, match="scale"):
        _run(CountConfig(episodes=3), tmp_path / "old", resume=True)
    _run(replace(old, episodes=3), tmp_path / "old", resume=True)
    assert RunDir.open(tmp_path / "old").config()["scale"] == 2.0  # the record now says what ran


@pytest.mark.parametrize(
    "path", sorted(RESULTS.rglob("config.json")), ids=lambda p: str(p.parent.relative_to(RESULTS))
)
def test_every_committed_run_directory_loads_and_resumes(path: Path, tmp_path: Path) -> None:
    run = RunDir.open(path.parent)
    kind = KINDS[run.runner]
    config = kind.stored(run)
    copy = tmp_path / "run"
    copy.mkdir()
    shutil.copy(path, copy / "config.json")
    with held_run(kind, config, copy, resume=True):
        pass
    assert kind.stored(copy) == config
    assert RunDir.open(copy).provenance() == run.provenance()


def test_docs_results_hold_runs_of_every_runner() -> None:
    runners = {RunDir.open(p.parent).runner for p in RESULTS.rglob("config.json")}
    assert runners == set(KINDS)
