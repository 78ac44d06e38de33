"""Figures 2 and 9 at the paper's schedule (FourRooms and symbolic Montezuma, issue 24): every number
docs/results/README.md gives about these runs.

Run from the repository root: ``.venv/bin/python docs/results/fourrooms/readings.py [FOLDER]`` (default: this
script's folder; the sweep's own run folder works too). Reads each run's config.json and metrics.csv (a run
without summary.json is partial and said so).

Per run: sweeps done; per block of 50 sweeps (a fifth of the budget in runs under 300 sweeps, so Montezuma's 50
in blocks of 10) the mean accuracy, true and predicted set size, admitted
executions per sweep and the share of them that reached the subgoal (``executed_successes / executed``), and
Rainbow updates per sweep; at the last sweep every run has done (S, so partial runs compare at the same sweep)
and over the 10 sweeps up to it, the accuracy and the two sizes, and the same at the run's own last sweep. Per learner (method and optimism): the mean ±
standard error over seeds of those, and the issue's target at S: true sets of ivf and weighted above 0.1 of the
pairs, and their accuracy above binary's by more than the two standard errors.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BLOCK = 50
"""Sweeps per block of the per-run table (runs of at least 6 blocks; shorter ones take a fifth of their budget)."""
WINDOW = 10
"""Sweeps averaged up to the compared sweep."""


def columns(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        table = list(csv.DictReader(f))
    return {
        k: np.array([float(r[k]) if r[k] not in ("", "nan") else math.nan for r in table]) for k in table[0]
    }


def mean_se(values: list[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan


def text(values: list[float]) -> str:
    mean, se = mean_se(values)
    return f"{mean:.3f} ± {se:.3f} (n={len(values)}: {', '.join(f'{x:.3f}' for x in values)})"


def main(folder: Path) -> None:
    runs = sorted(p.parent for p in folder.glob("*/config.json"))
    if not runs:
        raise SystemExit(f"no runs under {folder}")
    data = {r: columns(r / "metrics.csv") for r in runs}
    common = min(len(c["episode"]) for c in data.values())
    print(f"runs: {len(runs)}; sweep compared for every run: S = {common}")
    learners: dict[str, dict[str, list[float]]] = {}
    for run in runs:
        config = json.loads((run / "config.json").read_text())["config"]
        c = data[run]
        done = len(c["episode"])
        finished = (run / "summary.json").is_file()
        print(
            f"\n{run.name} ({'finished' if finished else 'partial'}, {done} of {config['episodes']} sweeps)"
        )
        print(
            "  sweeps     accuracy  true size  predicted  executed/sweep  admitted success  rainbow updates/sweep"
        )
        block = BLOCK if config["episodes"] >= 6 * BLOCK else max(1, config["episodes"] // 5)
        for lo in range(0, done, block):
            s = slice(lo, min(done, lo + block))
            executed = c["executed"][s].sum()
            # Runs from before the column (docs/results/fourrooms_sweep50) print nan.
            successes = c.get("executed_successes", np.full(done, math.nan))[s].sum()
            share = successes / executed if executed else math.nan
            print(
                f"  {lo + 1:4d}-{s.stop:<4d}  {c['accuracy'][s].mean():8.3f}  {c['true_size'][s].mean():9.3f}  "
                f"{c['predicted_size'][s].mean():9.3f}  {c['executed'][s].mean():14.1f}  {share:16.3f}  "
                f"{c['policy_updates'][s].mean():21.0f}"
            )
        at = common - 1
        window = slice(max(0, common - WINDOW), common)
        reading = {
            "accuracy": c["accuracy"][at],
            "true_size": c["true_size"][at],
            "predicted_size": c["predicted_size"][at],
            "accuracy_window": c["accuracy"][window].mean(),
            "true_size_window": c["true_size"][window].mean(),
        }
        print(
            f"  at sweep {common}: accuracy {reading['accuracy']:.3f}, true size {reading['true_size']:.3f}, "
            f"predicted {reading['predicted_size']:.3f}; sweeps {window.start + 1}-{common}: accuracy "
            f"{reading['accuracy_window']:.3f}, true size {reading['true_size_window']:.3f}"
        )
        if done != common:
            end = slice(done - WINDOW, done)
            print(
                f"  at its last sweep, {done}: accuracy {c['accuracy'][-1]:.3f}, true size "
                f"{c['true_size'][-1]:.3f}, predicted {c['predicted_size'][-1]:.3f}; sweeps {end.start + 1}-{done}: "
                f"accuracy {c['accuracy'][end].mean():.3f}, true size {c['true_size'][end].mean():.3f}"
            )
        name = f"{config['method']} + {config['optimism']}"
        for key, value in reading.items():
            learners.setdefault(name, {}).setdefault(key, []).append(float(value))
    print(f"\nper learner at sweep {common} (mean ± standard error over seeds):")
    for name, reading in sorted(learners.items()):
        print(f"  {name}")
        for key, values in reading.items():
            print(f"    {key:16s} {text(values)}")
    binary = learners.get("binary + none")
    print(f"\ntarget at sweep {common}:")
    for name, reading in sorted(learners.items()):
        if name.startswith("binary"):
            continue
        size, _ = mean_se(reading["true_size"])
        verdict = f"  {name}: true size {size:.3f} {'>' if size > 0.1 else '<='} 0.1"
        if binary is not None and len(reading["accuracy"]) > 1 and len(binary["accuracy"]) > 1:
            (acc, se), (b_acc, b_se) = mean_se(reading["accuracy"]), mean_se(binary["accuracy"])
            above = acc - b_acc > se + b_se
            verdict += (
                f"; accuracy {acc:.3f} against binary's {b_acc:.3f}: difference {acc - b_acc:+.3f}, "
                f"{'more' if above else 'not more'} than the standard errors' sum {se + b_se:.3f}"
            )
        print(verdict)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
