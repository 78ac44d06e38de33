"""Views of a deep-skill-chaining run: the rerun recording, the chain figure, Figure 5, ``dsc-view`` and its
errors."""

from __future__ import annotations

import dataclasses
import struct
from pathlib import Path

import numpy as np
import pytest
from rrd_reading import rrd_entities

import hrl.dsc.config
from grasp_affordance import viz
from grasp_affordance.errors import InputError
from grasp_affordance.plots import group_runs, load_runs, mean_curve, write_figures
from grasp_affordance.runs.config import config_to_dict
from grasp_affordance.runs.rundir import RunDir
from hrl.cli import main
from hrl.dsc import (
    GLOBAL,
    RUNNER,
    DSCConfig,
    Option,
    Snapshot,
    chain_figure_size_in,
    draw_chain,
    figure_chain,
    free_grid_xy,
    list_snapshots,
    open_dsc_run,
    option_name,
    record_dsc,
    run_dsc,
    snapshot_file,
    strided_episodes,
)
from hrl.dsc.chain_figure import CHAIN_DPI, MAX_ENTRIES, PanelMarks, legend_entries, option_rgb01
from hrl.dsc.snapshot import ARRAY_NAMES
from hrl.dsc.view import EPISODE_TIMELINE, WORLD
from hrl.figures import figure_dsc

EPISODES = 3


def _tiny() -> DSCConfig:
    return DSCConfig(
        env="pointmaze",
        episodes=EPISODES,
        episode_steps=20,
        option_horizon=5,
        gestation=1,
        eval_every=1,
        true_start_every=1,
        td3=dataclasses.replace(hrl.dsc.config.dsc_td3(), hidden=(16,), batch_size=8, learning_starts=9),
        classifier=dataclasses.replace(hrl.dsc.config.dsc_classifier(), hidden=(8,), batch_size=4, epochs=1),
    )


@pytest.fixture(scope="module")
def dsc_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dsc") / "run"
    run_dsc(_tiny(), out)
    return out


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])  # the IHDR chunk comes first
    return width, height


def _n_options(run: Path, episode: int) -> int:
    with np.load(dict(list_snapshots(RunDir.open(run)))[episode]) as snap:
        return int(snap["probability"].shape[0])


def test_recording_holds_the_maze_the_path_and_every_options_region(dsc_run: Path, tmp_path: Path) -> None:
    out = record_dsc(dsc_run, tmp_path / "dsc.rrd")
    assert out == tmp_path / "dsc.rrd" and not list(tmp_path.glob(".*tmp*"))
    chunks = rrd_entities(out)
    for path in ("maze/walls", "goal", "true_start"):
        assert all(c.is_static for c in chunks[f"/{WORLD}/{path}"]), path
    timed = [f"/{WORLD}/path", f"/{WORLD}/executions/subgoals", "/episode/options", "/episode/success"]
    n = _n_options(dsc_run, EPISODES)
    for k in range(n):
        timed += [f"/{WORLD}/chain/{option_name(k)}/initiation", f"/{WORLD}/chain/{option_name(k)}/subgoals"]
    for path in timed:
        rows = [c for c in chunks[path] if not c.is_static]
        assert rows and all(EPISODE_TIMELINE in c.timeline_names for c in rows), path
    # eval_every=1: every episode logs its evaluation; the goal option exists from the first episode on.
    for path in ("/eval/success", "/episode/success", f"/{WORLD}/chain/goal/initiation"):
        assert sum(c.num_rows for c in chunks[path]) == EPISODES, path
    only_last = record_dsc(dsc_run, tmp_path / "last.rrd", episodes=[EPISODES])
    assert sum(c.num_rows for c in rrd_entities(only_last)[f"/{WORLD}/path"]) == 1


def test_recording_entities_share_the_training_recordings_roots() -> None:
    assert (WORLD, EPISODE_TIMELINE) == (viz.WORLD, viz.EPISODE_TIMELINE)
    for index in (GLOBAL, 0, 1, 7):
        assert option_name(index) == Option(index, None, None, 1, 1).name


def test_default_stride_keeps_a_long_run_small() -> None:
    picked = strided_episodes(range(1, 2001))
    assert len(picked) <= 202 and picked[:3] == [1, 10, 20] and picked[-1] == 2000
    assert strided_episodes([1, 2, 3]) == [1, 2, 3]
    assert strided_episodes(range(1, 8), every=3) == [1, 3, 6, 7]
    with pytest.raises(InputError, match="at least 1"):
        strided_episodes([1, 2], every=0)


def test_snapshots_the_runner_writes_are_snapshot_records(dsc_run: Path, tmp_path: Path) -> None:
    for episode, path in list_snapshots(RunDir.open(dsc_run)):
        snap = Snapshot.load(path, episode)
        again = Snapshot.load(snap.save(tmp_path / "again" / path.name), episode)
        with np.load(path) as written, np.load(tmp_path / "again" / path.name) as rewritten:
            assert written.files == rewritten.files == list(ARRAY_NAMES)
            for name in ARRAY_NAMES:  # the same file format: names, dtypes and values
                assert written[name].dtype == rewritten[name].dtype, name
                np.testing.assert_array_equal(written[name], rewritten[name], err_msg=name)
        assert again.episode == episode and again.n_options == snap.n_options
        assert sum(len(s) - 1 for s in snap.segments()) == len(snap.path_xy) - 1


def test_unreadable_or_incomplete_snapshots_are_input_errors(dsc_run: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a zip")
    with pytest.raises(InputError, match=r"not a readable \.npz"):
        Snapshot.load(broken, 1)
    snap = Snapshot.load(dict(list_snapshots(RunDir.open(dsc_run)))[1], 1)
    partial = tmp_path / "partial.npz"
    np.savez(partial, **{k: v for k, v in snap.arrays().items() if k != "parent"})
    with pytest.raises(InputError, match="lacks parent"):
        Snapshot.load(partial, 1)


def _synthetic_run(root: Path, executed: list[int], contours: bool) -> Path:
    """A DSC run of one snapshot: four options, executions of ``executed`` (−1 the global option); with
    ``contours`` regions that cross both thresholds, else regions of zeros."""
    cfg = DSCConfig(env="pointmaze")
    run = RunDir.create(root, RUNNER, config_to_dict(cfg))
    grid = free_grid_xy(cfg.pointmaze.layout, cfg.size_grid_m)
    k = 4
    peaks = grid[np.arange(k) * len(grid) // k]
    near = 1 - np.linalg.norm(grid[None] - peaks[:, None], axis=-1) / 3
    probability = np.clip(near, 0, 1) if contours else np.zeros((k, len(grid)))
    bounds = np.arange(len(executed) + 1) * 5
    path = np.linspace(grid[-1], grid[0], bounds[-1] + 1)
    snap = Snapshot.from_arrays(
        1,
        {
            "path_xy": path,
            "execution_option": executed,
            "execution_goal_xy": path[bounds[1:]],
            "execution_success": [True] * len(executed),
            "execution_bounds": bounds,
            "grid_xy": grid,
            "probability": probability,
            "gestating": [False, False, False, True],
            "parent": [-1, 0, 1, 2],
            "subgoal_xy": grid[:3],
            "subgoal_option": [1, 2, 2],
            "thresholds": [0.5, 0.75],
            "goal_xy": grid[0],
            "true_start_xy": grid[-1],
        },
    )
    snap.save(snapshot_file(run, 1))
    run.metrics.append([{"episode": 1, "success": 0.0}])
    return run.path


def _legend(run: Path) -> list[str]:
    opened = open_dsc_run(run)
    (legend,) = draw_chain(opened, opened.load(1)).legends
    return [t.get_text() for t in legend.get_texts()]


def test_chain_legend_lists_what_the_panels_drew(tmp_path: Path) -> None:
    assert _legend(_synthetic_run(tmp_path / "ran", [GLOBAL, 2, 1, 2], contours=True)) == [
        "episode path",
        "the option's executions",
        "subgoals they pursued",
        "candidate subgoals",
        "goal",
        "true start",
        "optimistic 0.5",
        "pessimistic 0.75",
    ]
    # Only the global option ran and no region crosses a threshold: no entries for marks no panel has.
    bare = _synthetic_run(tmp_path / "global", [GLOBAL], contours=False)
    assert _legend(bare) == ["episode path", "candidate subgoals", "goal", "true start"]


def test_chain_legend_shows_each_option_that_ran_in_its_colour(tmp_path: Path) -> None:
    snap = open_dsc_run(_synthetic_run(tmp_path / "run", [1, 3], contours=True)).load(1)
    panels = [PanelMarks(k, k in (1, 3), False, (True, False)) for k in range(4)]
    entries = legend_entries(snap, panels)
    assert len(entries) <= MAX_ENTRIES and "pessimistic 0.75" not in entries
    for label, color in (
        ("the option's executions", "get_color"),
        ("subgoals they pursued", "get_markerfacecolor"),
    ):
        key = entries[label]
        assert isinstance(key, tuple), label
        assert [getattr(h, color)() for h in key] == [option_rgb01(1), option_rgb01(3)], label


def test_chain_figure_is_one_panel_per_option(dsc_run: Path, tmp_path: Path) -> None:
    out = figure_chain(dsc_run, tmp_path / "figs" / "chain.png", episode=1)
    w, h = chain_figure_size_in(_n_options(dsc_run, 1))
    assert _png_size(out) == (round(w * CHAIN_DPI), round(h * CHAIN_DPI))
    last = figure_chain(dsc_run, tmp_path / "last.png")
    w, h = chain_figure_size_in(_n_options(dsc_run, EPISODES))
    assert _png_size(last) == (round(w * CHAIN_DPI), round(h * CHAIN_DPI))
    assert chain_figure_size_in(4)[0] == 3 * chain_figure_size_in(1)[0]
    assert chain_figure_size_in(4)[1] > chain_figure_size_in(3)[1]


def test_missing_or_foreign_runs_and_missing_episodes_are_input_errors(dsc_run: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a run directory"):
        figure_chain(tmp_path / "nowhere", tmp_path / "x.png")
    foreign = RunDir.create(tmp_path / "manip", "manipulation", {"task": "door"})
    with pytest.raises(InputError, match="runner 'manipulation'"):
        record_dsc(foreign.path, tmp_path / "x.rrd")
    with pytest.raises(InputError, match=r"no snapshot of episode 99; available: episodes 1\.\.3"):
        figure_chain(dsc_run, tmp_path / "x.png", episode=99)
    with pytest.raises(InputError, match="no snapshot of episode 99"):
        record_dsc(dsc_run, tmp_path / "x.rrd", episodes=[1, 99])
    with pytest.raises(InputError, match=r"\.rrd"):
        record_dsc(dsc_run, tmp_path / "x.png")
    assert not list(tmp_path.glob("x.*"))


def test_dsc_view_writes_both_views_into_the_run_by_default(
    dsc_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["dsc-view", str(dsc_run)]) == 0
    printed = capsys.readouterr().out
    for name in ("dsc.rrd", "dsc_chain.png"):
        assert (dsc_run / name).stat().st_size > 1000 and str(dsc_run / name) in printed
    rrd, png = tmp_path / "v.rrd", tmp_path / "v.png"
    assert main(["dsc-view", str(dsc_run), "--png", str(png), "--episode", "2"]) == 0
    assert png.is_file() and not rrd.exists()
    assert main(["dsc-view", str(dsc_run), "--rrd", str(rrd), "--every", "2"]) == 0
    # every 2nd of 1..3 plus the first and the last: all three
    assert sum(c.num_rows for c in rrd_entities(rrd)["/episode/options"]) == 3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing"], "is not a run directory"),
        (["RUN", "--episode", "42"], "no snapshot of episode 42"),
        (["RUN", "--every", "0"], "every must be at least 1"),
    ],
)
def test_dsc_view_errors_are_one_line_and_exit_2(
    dsc_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    argv = [str(dsc_run) if a == "RUN" else str(tmp_path / a) if a == "missing" else a for a in args]
    assert main(["dsc-view", *argv, "--png", str(tmp_path / "x.png"), "--rrd", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("hrl dsc-view: error:")
    assert not list(tmp_path.glob("x.*")) and not list(tmp_path.glob(".x.*"))


def _fake_dsc_run(root: Path, initiation: str, seed: int, episodes: int = 60) -> Path:
    """Config and metrics of a DSC run: eval success every 10 episodes, options growing to 3."""
    rng = np.random.default_rng(seed)
    cfg = DSCConfig(initiation=initiation, seed=seed, episodes=episodes)  # type: ignore[arg-type]
    run = RunDir.create(root / cfg.name, RUNNER, config_to_dict(cfg))
    p = 0.8 if initiation == "ivf" else 0.3
    run.metrics.append(
        [
            {
                "episode": e,
                "success": float(rng.random() < p),
                "eval_success": float(rng.random() < p) if e % cfg.eval_every == 0 else float("nan"),
                "options": float(min(3, 1 + e // 20)),
            }
            for e in range(1, episodes + 1)
        ]
    )
    return run.path


def test_figure_5_from_two_seeds_of_two_learners(tmp_path: Path) -> None:
    root = tmp_path / "sweep"
    for initiation in ("binary", "ivf"):
        for seed in (0, 1):
            _fake_dsc_run(root, initiation, seed)
    unevaluated = RunDir.create(root / "young", RUNNER, config_to_dict(DSCConfig(seed=9)))
    unevaluated.metrics.append([{"episode": 1, "success": 0.0, "eval_success": float("nan"), "options": 1.0}])
    runs = load_runs([root])
    assert {r.config["runner"] for r in runs} == {RUNNER}
    written = write_figures(runs, tmp_path / "figs")
    assert [p.name for p in written] == ["fig5_dsc.png"]
    assert _png_size(written[0])[0] > 400 and written[0].stat().st_size > 10_000
    groups = group_runs([r for r in runs if r.path.name != "young"], ["initiation"])
    curve = mean_curve(groups[("ivf",)], "metrics", "eval_success", window=2)
    np.testing.assert_array_equal(curve.x, [10, 20, 30, 40, 50, 60])
    assert curve.n_runs == 2 and np.all((curve.mean >= 0) & (curve.mean <= 1))
    with pytest.raises(InputError, match="at least 1 evaluation"):
        figure_dsc(runs, tmp_path / "figs" / "x.png", window=0)


def test_plot_command_writes_figure_5(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from grasp_affordance.cli.main import main as ga_main

    for seed in (0, 1):
        _fake_dsc_run(tmp_path / "runs", "weighted", seed)
    assert ga_main(["plot", str(tmp_path / "runs"), "--out", str(tmp_path / "plots")]) == 0
    assert str(tmp_path / "plots" / "fig5_dsc.png") in capsys.readouterr().out
    assert (tmp_path / "plots" / "fig5_dsc.png").is_file()
