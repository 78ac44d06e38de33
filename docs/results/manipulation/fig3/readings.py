"""Figure 3 under the paper protocol: every number docs/results/README.md gives about these runs.

Run from the repository root: ``.venv/bin/python docs/results/manipulation/fig3/readings.py [FOLDER]``
(default: this script's folder; the sweep's own run folder, ../fig3_clipped and ../fig3_door_slide work too, each
task read apart). Reads each run's config.json,
metrics.csv, eval.csv and summary.json (a run without summary.json is partial and said so), and the candidate
sets under ``FOLDER/candidates`` (each run's config names its file there).

Per run: episodes done, success over its last 500 episodes and over episodes 1..E (E the fewest episodes of any
run of the same task in the folder, so that partial runs compare over the same episodes), the best 250-episode block (blocks
1-250, 251-500, ...), the share of episodes started from a grasp on the moving part and their success rate, the
grasps the last 500 episodes used most, the TD3 critic loss per 500 episodes (mean) and its worst single
episode, the calibration of the learner's probability at the chosen start against the training outcome, and the
last evaluation. Per learner: the mean
± standard error over seeds of the success over episodes 1..E and over each run's last 500 (and, where some runs
are partial, over the finished runs' last 500 alone). Per seed: the episode where each run first parts from the
binary run of that seed, and how many successes came before it (until 5 successes every learner is in gestation);
and how much of a learner's gap to its seed's binary run is where it starts rather than how well it does from there:
its share of episodes from starts it rates below 0.25, and the success it would have had with the binary run's mix
of chosen-start probabilities.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def column(table: list[dict[str, str]], name: str) -> np.ndarray:
    return np.array([float(r[name]) if r.get(name) not in (None, "", "nan") else math.nan for r in table])


def on_moving_part(folder: Path, config: dict) -> np.ndarray:
    """The run's starts' on_moving_part flags, from its candidate file (found by name under folder/candidates, or
    under this script's, which holds the paper protocol's per-seed sets that the clipped ablation shares)."""
    name = Path(config["candidates"]).name
    found = folder / "candidates" / name
    with np.load(found if found.is_file() else HERE / "candidates" / name, allow_pickle=False) as data:
        return np.asarray(data["on_moving_part"], dtype=bool)


def first_difference(a: list[dict[str, str]], b: list[dict[str, str]]) -> int:
    """The first episode (1-based) where two runs' start, success or return differ; one past the shorter if
    none does."""
    keys = ("start", "success", "return")
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        if any(x[k] != y[k] for k in keys):
            return i + 1
    return min(len(a), len(b)) + 1


PROBABILITY_EDGES = (0.0, 0.25, 0.5, 0.75, 1.0001)
"""Bins of the learner's probability at the chosen start (the last holds 1)."""


def last_500(table: list[dict[str, str]]) -> slice:
    return slice(max(0, len(table) - 500), len(table))


def by_probability(table: list[dict[str, str]]) -> list[tuple[float, float, int, float]]:
    """Over the last 500 episodes, per probability bin: (low, high, episodes, their training success)."""
    last = last_500(table)
    probability, success = column(table, "probability")[last], column(table, "success")[last]
    cells = []
    for lo, hi in itertools.pairwise(PROBABILITY_EDGES):
        inside = (probability >= lo) & (probability < hi)
        cells.append(
            (lo, min(hi, 1.0), int(inside.sum()), success[inside].mean() if inside.any() else math.nan)
        )
    return cells


def share_below_quarter(cells: list[tuple[float, float, int, float]]) -> float:
    """The share of ``by_probability``'s episodes in its first bin (probability below 0.25)."""
    return cells[0][2] / sum(n for _, _, n, _ in cells)


def success_of(table: list[dict[str, str]]) -> float:
    """Training success over the last 500 episodes."""
    return float(column(table, "success")[last_500(table)].mean())


def mean_se(values: list[float]) -> str:
    v = np.asarray(values, dtype=float)
    se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
    return f"{v.mean():.3f} ± {se:.3f} (n={len(v)}: {', '.join(f'{x:.3f}' for x in v)})"


def main(folder: Path) -> None:
    runs = sorted(p.parent for p in folder.glob("*/config.json"))
    if not runs:
        raise SystemExit(f"no runs under {folder}")
    tables = {r: rows(r / "metrics.csv") for r in runs}
    configs = {r: json.loads((r / "config.json").read_text())["config"] for r in runs}
    tasks = {r: configs[r]["task"] for r in runs}
    # Runs of different tasks (the Door and Slide folder) have different budgets: each task compares its own.
    fewest = {t: min(len(tables[r]) for r in runs if tasks[r] == t) for t in sorted(set(tasks.values()))}
    compared = "; ".join(f"{t}: E = {n}" for t, n in fewest.items())
    print(f"runs: {len(runs)}; episodes compared for every run of a task (1..E): {compared}")
    by_learner: dict[tuple[str, str], list[tuple[float, float, bool, float]]] = {}
    for run in runs:
        config = configs[run]
        table = tables[run]
        common = fewest[tasks[run]]
        done = len(table)
        finished = (run / "summary.json").is_file()
        success = column(table, "success")
        starts = column(table, "start").astype(int)
        moving = on_moving_part(folder, config)[starts]
        last = last_500(table)
        blocks = [success[i : i + 250].mean() for i in range(0, done, 250)]
        best = int(np.argmax(blocks))
        critic = column(table, "td3_critic_loss")
        critic500 = [np.nanmean(critic[i : i + 500]) for i in range(0, done, 500)]
        label = f"{run.name} ({'finished' if finished else 'partial'}, {done} episodes)"
        print(f"\n{label}")
        print(f"  protocol {config.get('protocol', 'project')}, clip_targets {config['clip_targets']}")
        print(f"  success, last 500 (episodes {last.start + 1}-{done}): {success[last].mean():.3f}")
        print(
            f"  success, episodes 1-{common}: {success[:common].mean():.3f}; whole run {success.mean():.3f}"
        )
        print(
            f"  best 250-block: {blocks[best]:.3f} (episodes {250 * best + 1}-{min(250 * best + 250, done)})"
        )
        per500 = [
            f"{i + 1}-{min(i + 500, done)}: {success[i : i + 500].mean():.3f}" for i in range(0, done, 500)
        ]
        print("  success per 500: " + ", ".join(per500))
        share = moving[last].mean()
        hit = success[last][moving[last]].mean() if moving[last].any() else math.nan
        miss = success[last][~moving[last]].mean() if (~moving[last]).any() else math.nan
        print(
            f"  last 500: {share:.3f} of episodes from moving-part starts (the set: "
            f"{on_moving_part(folder, config).mean():.3f} of its starts); success there {hit:.3f}, elsewhere {miss:.3f}"
        )
        # Which grasps the learner concentrates on, and whether they are the moving part's: training success is
        # high when a learner keeps returning to a few reliable starts, whatever the rest of the set does.
        grasps = column(table, "grasp").astype(int)[last]
        used, counts = np.unique(grasps, return_counts=True)
        top = [(int(used[i]), int(counts[i])) for i in np.argsort(-counts, kind="stable")[:3]]
        parts = []
        for g, n in top:
            where = grasps == g
            part = "moving" if moving[last][where][0] else "fixed"
            parts.append(f"grasp {g} ({part}) {n} episodes, success {success[last][where].mean():.2f}")
        print(
            f"  last 500: {len(used)} grasps used; the 3 most used take {sum(n for _, n in top) / len(grasps):.3f} "
            "of the episodes: " + "; ".join(parts)
        )
        print(
            "  critic loss per 500: "
            + ", ".join(f"{x:.4f}" for x in critic500)
            + f"; worst episode {np.nanmax(critic):.4f} (episode {int(np.nanargmax(critic)) + 1})"
        )
        if config["learner"] != "random":
            cells = [f"[{lo:.2f},{hi:.2f}): {y:.2f} of {n}" for lo, hi, n, y in by_probability(table) if n]
            print("  last 500, chosen start's probability -> training success: " + "; ".join(cells))
        evals = rows(run / "eval.csv") if (run / "eval.csv").is_file() else []
        if evals:
            e = evals[-1]
            sizes = ", ".join(f"{r['episode']}: {float(r['predicted_size']):.2f}" for r in evals)
            print(
                f"  evaluation at {e['episode']}: accuracy {float(e['accuracy']):.3f}, true size (fraction of starts "
                f"that succeeded) {float(e['true_size']):.3f}, predicted size {float(e['predicted_size']):.3f}"
            )
            print(f"  predicted size over time: {sizes}")
            print(
                "  true size over time: "
                + ", ".join(f"{r['episode']}: {float(r['true_size']):.2f}" for r in evals)
            )
        key = (
            tasks[run],
            f"{config['learner']}+{config['optimism']}" + (" clipped" if config["clip_targets"] else ""),
        )
        by_learner.setdefault(key, []).append(
            (success[:common].mean(), success[last].mean(), finished, success.mean())
        )
    print("\nper task and learner, mean ± standard error over seeds")
    for (task, name), values in sorted(by_learner.items()):
        key, common = f"{task} {name}", fewest[task]
        print(f"  {key}: episodes 1-{common} {mean_se([a for a, _, _, _ in values])}")
        partial = sum(not finished for _, _, finished, _ in values)
        so_far = f" ({partial} of {len(values)} partial: their last 500 so far)" if partial else ""
        print(f"  {key}: last 500 of each run{so_far} {mean_se([b for _, b, _, _ in values])}")
        done = [b for _, b, finished, _ in values if finished]
        if done and len(done) < len(values):
            print(f"  {key}: last 500 of each finished run {mean_se(done)}")
        whole = [w for _, _, finished, w in values if finished]
        if whole:
            print(f"  {key}: whole run of each finished run {mean_se(whole)}")
    # Each (task, seed) with a binary run, and that seed's other runs: both readings below compare with it.
    seeds = {run: (tasks[run], int(configs[run]["seed"])) for run in runs}
    by_seed = []
    for (task, seed), group in itertools.groupby(sorted(runs, key=seeds.__getitem__), key=seeds.__getitem__):
        members = list(group)
        binary = next((r for r in members if r.name.startswith(f"{task}_binary_")), None)
        if binary is not None:
            by_seed.append((task, seed, binary, [r for r in members if r != binary]))
    print(
        "\nwhere each seed's runs part from its binary run (episodes equal in start, success and return before)"
    )
    for task, seed, binary, others in by_seed:
        for run in others:
            parted = first_difference(tables[binary], tables[run])
            before = sum(int(r["success"]) for r in tables[run][: parted - 1])
            print(f"  {task} seed {seed}: {run.name} from episode {parted}, after {before} successes")
    print(
        "\nselection against calibration, last 500 of each run: the share of episodes from starts the learner rated "
        "below 0.25, and the success a run would have had with its seed's binary run's mix of chosen-start "
        "probabilities (its own success in each bin of PROBABILITY_EDGES, weighted by the binary run's episodes there)"
    )
    mixes: dict[str, list[float]] = {}
    for task, seed, binary, others in by_seed:
        reference = by_probability(tables[binary])
        episodes = sum(n for _, _, n, _ in reference)
        print(
            f"  {task} seed {seed}: {binary.name} {share_below_quarter(reference):.3f} below 0.25, "
            f"success {success_of(tables[binary]):.3f}"
        )
        for run in others:
            if run.name.startswith(f"{task}_random_"):
                continue
            own = by_probability(tables[run])
            # A bin the binary run used and this run never did has no success to weigh: the mix is then unknown.
            unused = [
                f"[{lo:.2f},{hi:.2f})"
                for (lo, hi, n, _), (_, _, m, _) in zip(reference, own, strict=True)
                if n and not m
            ]
            if unused:
                mix = f"unknown (it chose no start rated in {', '.join(unused)}, where the binary run did)"
            else:
                mixed = (
                    sum(n * y for (_, _, n, _), (_, _, _, y) in zip(reference, own, strict=True) if n)
                    / episodes
                )
                mix = f"{mixed:.3f}"
                if (run / "summary.json").is_file() and (binary / "summary.json").is_file():
                    mixes.setdefault(run.name.rsplit("_s", 1)[0], []).append(mixed)
            print(
                f"  {task} seed {seed}: {run.name} {share_below_quarter(own):.3f} below 0.25, "
                f"success {success_of(tables[run]):.3f}; with the binary run's mix {mix}"
            )
    for name, values in sorted(mixes.items()):
        print(
            f"  {name}, finished runs with their seed's binary run's mix, mean ± s.e. over seeds: {mean_se(values)}"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
