"""Figures from synthetic run directories: grouping, mean ± standard error, PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.plots import (
    FIGURES_GROUP,
    figure_success,
    figure_writer,
    group_runs,
    legend_room,
    line_groups,
    load_runs,
    mean_curve,
    write_figures,
    write_manipulation_figures,
)
from grasp_affordance.runs import RunDir
from hrl.accuracy import RUNNER as ACCURACY_RUNNER
from hrl.dsc import RUNNER as DSC_RUNNER
from hrl.figures import write_accuracy_figures, write_dsc_figures


def _fake_run(
    root: Path, task: str, learner: str, optimism: str, seed: int, n_episodes: int = 30, eval_every: int = 10
) -> RunDir:
    rng = np.random.default_rng(seed)
    run = RunDir.create(
        root / f"{task}_{learner}_{optimism}_s{seed}",
        "manipulation",
        {"task": task, "learner": learner, "optimism": optimism, "seed": seed, "td3": {"batch_size": 8}},
    )
    p = 0.2 if learner == "random" else 0.6
    run.metrics.append(
        [
            {"episode": e, "start": int(rng.integers(250)), "success": bool(rng.random() < p), "return": 0.1}
            for e in range(1, n_episodes + 1)
        ]
    )
    run.evals.append(
        [
            {"episode": e, "accuracy": float(rng.random()), "true_size": float(rng.random())}
            for e in range(eval_every, n_episodes + 1, eval_every)
        ]
    )
    return run


@pytest.fixture
def sweep_dir(tmp_path: Path) -> Path:
    for task in ("door", "lever"):
        for learner in ("random", "weighted"):
            for optimism in ("none", "count"):
                for seed in (0, 1):
                    _fake_run(tmp_path, task, learner, optimism, seed)
    return tmp_path


def test_load_and_group(sweep_dir: Path) -> None:
    runs = load_runs([sweep_dir])
    assert len(runs) == 16
    groups = group_runs(runs, ["task", "learner"])
    assert list(groups) == [
        ("door", "random"),
        ("door", "weighted"),
        ("lever", "random"),
        ("lever", "weighted"),
    ]
    assert all(len(g) == 4 for g in groups.values())
    assert runs[0].config["td3.batch_size"] == 8


def test_a_line_averages_seeds_and_splits_other_settings(tmp_path: Path) -> None:
    # Seeds 0-2 of binary under the paper protocol (a candidate set and a budget each), and seed 0 with clipped
    # targets: the clipped run must not go into the paper line's mean.
    for seed in (0, 1, 2):
        config = {
            "learner": "binary",
            "seed": seed,
            "candidates": f"lever_s{seed}.npz",
            "episodes": 100 + seed,
        }
        RunDir.create(tmp_path / f"paper_s{seed}", "manipulation", {**config, "clip_targets": False})
    RunDir.create(
        tmp_path / "clipped_s0", "manipulation", {"learner": "binary", "seed": 0, "clip_targets": True}
    )
    RunDir.create(tmp_path / "weighted_s0", "manipulation", {"learner": "weighted", "seed": 0})
    lines = line_groups(load_runs([tmp_path]), ["learner"])
    assert {label: sorted(r.path.name for r in runs) for label, runs in lines.items()} == {
        "binary, clip_targets=False": ["paper_s0", "paper_s1", "paper_s2"],
        "binary, clip_targets=True": ["clipped_s0"],
        "weighted": ["weighted_s0"],
    }
    paper = [p for p in load_runs([tmp_path]) if p.path.name.startswith("paper")]
    assert list(line_groups(paper, ["learner"])) == ["binary"]
    # Labels that name settings go below the axes, in a panel made taller for them.
    assert legend_room(["binary, clip_targets=False (n=3)", "weighted (n=1)"]) == 0.0
    assert legend_room(["binary, none, clip_targets=False (n=3)", "weighted (n=1)"]) > 0.0


def _png_height(path: Path) -> int:
    return int.from_bytes(path.read_bytes()[20:24], "big")  # IHDR: width, then height


def test_a_legend_that_names_settings_gets_room_below_the_axes(tmp_path: Path) -> None:
    for clip in (False, True):
        run = _fake_run(tmp_path / "runs", "lever", "binary", "none", int(clip))
        config = run.config()
        run.write_config("manipulation", {**config, "clip_targets": clip})
    runs = load_runs([tmp_path / "runs"])
    split = figure_success(runs, tmp_path / "split.png")
    one = figure_success(runs[:1], tmp_path / "one.png")
    assert _png_height(split) > _png_height(one) + 50


def test_mean_curve_is_mean_and_standard_error(tmp_path: Path) -> None:
    runs = []
    for seed, values in enumerate(([0.0, 1.0, 1.0], [1.0, 1.0, 0.0])):
        run = RunDir.create(tmp_path / f"r{seed}", "manipulation", {"task": "door", "seed": seed})
        run.metrics.append([{"episode": i + 1, "success": v} for i, v in enumerate(values)])
        runs.append(run.path)
    data = load_runs(runs)
    curve = mean_curve(data, "metrics", "success")
    np.testing.assert_allclose(curve.x, [1, 2, 3])
    np.testing.assert_allclose(curve.mean, [0.5, 1.0, 0.5])
    np.testing.assert_allclose(
        curve.se, [np.std([0, 1], ddof=1) / np.sqrt(2), 0.0, np.std([0, 1], ddof=1) / np.sqrt(2)]
    )
    smooth = mean_curve(data, "metrics", "success", window=2)
    # trailing means per run: [0, .5, 1] and [1, 1, .5]
    np.testing.assert_allclose(smooth.mean, [0.5, 0.75, 0.75])


def test_mean_curve_uses_shared_episodes(tmp_path: Path) -> None:
    paths = []
    for seed, n in enumerate((5, 3)):
        run = RunDir.create(tmp_path / f"r{seed}", "manipulation", {"seed": seed})
        run.metrics.append([{"episode": i + 1, "success": 1} for i in range(n)])
        paths.append(run.path)
    curve = mean_curve(load_runs(paths), "metrics", "success")
    np.testing.assert_allclose(curve.x, [1, 2, 3])


def test_write_figures_makes_pngs(sweep_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "figs"
    written = write_figures(load_runs([sweep_dir]), out, window=5)
    assert [p.name for p in written] == ["fig3_success.png", "fig8_initiation.png", "fig10_optimism.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size > 10_000


def test_no_runs_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no run directories"):
        load_runs([tmp_path])
    with pytest.raises(InputError, match="neither a run directory"):
        load_runs([tmp_path / "missing"])


def test_missing_column_is_an_input_error(sweep_dir: Path) -> None:
    with pytest.raises(InputError, match="no 'loss'"):
        mean_curve(load_runs([sweep_dir]), "metrics", "loss")


def _fake_accuracy_run(root: Path, method: str, optimism: str, seed: int, n_episodes: int = 20) -> RunDir:
    rng = np.random.default_rng(seed)
    run = RunDir.create(
        root / f"fourrooms_{method}_{optimism}_s{seed}",
        ACCURACY_RUNNER,
        {"env": "fourrooms", "method": method, "optimism": optimism, "seed": seed},
    )
    run.metrics.append(
        [
            {
                "episode": e,
                "accuracy": float(rng.random()),
                "true_size": e / n_episodes,
                "predicted_size": float(rng.random()),
            }
            for e in range(1, n_episodes + 1)
        ]
    )
    return run


def test_hrl_accuracy_runs_get_figures_2_and_9(
    sweep_dir: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    hrl_root = tmp_path_factory.mktemp("hrl_runs")
    out = tmp_path_factory.mktemp("figures")
    for method in ("binary", "ivf"):
        for optimism in ("none", "competence"):
            for seed in (0, 1):
                _fake_accuracy_run(hrl_root, method, optimism, seed)
    runs = load_runs([hrl_root])
    assert {r.config["runner"] for r in runs} == {ACCURACY_RUNNER}
    written = write_figures(runs, out / "hrl")
    assert [p.name for p in written] == ["fig2_accuracy.png", "fig9_optimism.png"]
    curve = mean_curve(group_runs(runs, ["method", "optimism"])[("ivf", "none")], "metrics", "true_size")
    np.testing.assert_allclose(curve.mean, np.arange(1, 21) / 20)
    both = write_figures(load_runs([sweep_dir, hrl_root]), out / "all", window=5)
    assert len(both) == 5 and all(p.stat().st_size > 10_000 for p in both)


def test_hrl_registers_its_runners_figures_through_entry_points() -> None:
    from importlib.metadata import entry_points

    # A stale editable install lacks them: `pip install --no-deps -e .` refreshes it.
    names = {e.name for e in entry_points(group=FIGURES_GROUP)}
    assert {ACCURACY_RUNNER, DSC_RUNNER} <= names
    assert figure_writer(ACCURACY_RUNNER) is write_accuracy_figures
    assert figure_writer(DSC_RUNNER) is write_dsc_figures
    for unregistered in ("manipulation", "bench", ""):
        assert figure_writer(unregistered) is write_manipulation_figures


def test_runners_share_the_manipulation_figures_unless_registered(sweep_dir: Path, tmp_path: Path) -> None:
    # A bench run is a manipulation run under another runner name: its figures are drawn with the others'.
    bench = RunDir.create(sweep_dir / "bench_run", "bench", {"task": "door", "learner": "random", "seed": 9})
    bench.metrics.append([{"episode": e, "success": 0.0} for e in range(1, 31)])
    written = write_figures(load_runs([sweep_dir]), tmp_path / "figs", window=5)
    # the bench run has no eval.csv, so not every run has initiation accuracy: no Figure 8
    assert [p.name for p in written] == ["fig3_success.png", "fig10_optimism.png"]
