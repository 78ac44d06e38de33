"""``train``'s first commands: a new run's optimism follows its learner unless given, a given pair that is no
learner stays a one-line error, and its torch threads are the cores other work leaves idle."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from grasp_affordance.cli.main import main
from grasp_affordance.cli.train import build_config
from grasp_affordance.errors import InputError
from grasp_affordance.runs import TrainConfig


def test_a_new_runs_optimism_follows_its_learner_unless_given() -> None:
    assert build_config({"learner": "random"}, None).optimism == "none"
    assert build_config({"learner": "binary"}, None).optimism == "none"
    assert build_config({"learner": "ivf"}, None).optimism == "count"
    assert build_config({"learner": "ivf", "optimism": "competence"}, None).optimism == "competence"
    with pytest.raises(InputError, match="the random learner takes no optimism"):
        build_config({"learner": "random", "optimism": "count"}, None)


class _Trained(Exception):
    """Stands in for the training itself, once the command line has built the run's config."""


def test_train_learner_random_alone_is_accepted_and_a_contradictory_pair_is_not(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import grasp_affordance.runs as runs

    configs: list[Any] = []

    def train(config: Any, out: Any, **kwargs: Any) -> None:
        configs.append(config)
        raise _Trained

    monkeypatch.setattr(runs, "train", train)
    monkeypatch.chdir(tmp_path)  # the default --out is runs/<name> under the working directory
    with pytest.raises(_Trained):
        main(["train", "--learner", "random"])
    assert (configs[0].learner, configs[0].optimism) == ("random", "none")
    assert main(["train", "--learner", "random", "--optimism", "count"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "the random learner takes no optimism" in err, err
    assert not (tmp_path / "runs").exists()
    assert main(["train", "--help"]) == 0
    shown = " ".join(capsys.readouterr().out.split())  # argparse wraps the help text
    assert "none for random and binary, count (the paper's) for ivf and weighted" in shown


@pytest.mark.parametrize(("load", "expected"), [(0.0, 4), (0.4, 4), (1.6, 2), (3.9, 1), (12.0, 1)])
def test_default_threads_are_the_cores_other_work_leaves_idle(
    monkeypatch: pytest.MonkeyPatch, load: float, expected: int
) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    monkeypatch.setattr(os, "getloadavg", lambda: (load, 0.0, 0.0))
    assert TrainConfig().torch_threads == expected
    assert TrainConfig(torch_threads=3).torch_threads == 3
