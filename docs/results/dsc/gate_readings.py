"""The DSC gate (issue 22) read from a run's metrics.csv: every number docs/results/README.md gives about it.

Run from the repository root: ``.venv/bin/python docs/results/dsc/gate_readings.py [RUN]`` (default: this
folder's ``antmaze_d4rl_binary_s0``). Prints the episodes done, the first episode whose goal option is out of
gestation, the number of options over time, training success and the upside-down fraction per block of 50
episodes, the upside-down fraction of all stored steps (each episode's fraction weighted by its steps: the
replay holds every step), the evaluations from the true start, and each option's executions and successes.

The executions come from ``executions.csv`` beside this script, one row per option execution (episode, option,
success, steps), which the script writes from the run's per-episode snapshots (``RUN/episodes/``, 4.5 MB, not
committed) when it is given a run that has them.
"""

from __future__ import annotations

import csv
import itertools
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def number(text: str | None) -> float:
    return float(text) if text not in (None, "", "nan") else math.nan


def main(run: Path) -> None:
    with (run / "metrics.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    finished = (run / "summary.json").is_file()
    print(f"{run.name}: {len(rows)} episodes ({'finished' if finished else 'partial'})")
    mature = [int(r["episode"]) for r in rows if number(r["goal_gestating"]) == 0.0]
    print(f"goal option out of gestation from episode: {mature[0] if mature else 'not yet'}")
    print(
        "options at episode: "
        + ", ".join(f"{r['episode']}: {int(number(r['options']))}" for r in rows[24::25])
    )
    for lo in range(0, len(rows), 50):
        block = rows[lo : lo + 50]
        steps = sum(number(r["steps"]) for r in block)
        upside = sum(number(r["upside_down"]) * number(r["steps"]) for r in block) / steps
        success = sum(number(r["success"]) for r in block) / len(block)
        print(
            f"episodes {lo + 1}-{lo + len(block)}: training success {success:.3f}, upside-down steps {upside:.4f}, "
            f"options {int(number(block[-1]['options']))}"
        )
    steps = sum(number(r["steps"]) for r in rows)
    upside = sum(number(r["upside_down"]) * number(r["steps"]) for r in rows) / steps
    print(f"upside-down fraction of all {int(steps)} stored steps: {upside:.4f}")
    evals = [
        (r["episode"], number(r["eval_success"])) for r in rows if not math.isnan(number(r["eval_success"]))
    ]
    reached = sum(v for _, v in evals)
    print(f"evaluations from the true start: {len(evals)}, reached the goal {int(reached)}")
    print("  " + ", ".join(f"{e}: {int(v)}" for e, v in evals))


def write_executions(run: Path, out: Path) -> None:
    """One row per option execution of every snapshotted episode (the snapshot after episode n holds its
    executions: option index, success, bounds into its path, the subgoal pursued): where it started, the
    subgoal it pursued, and the distance between them [m]."""
    rows = []
    for path in sorted((run / "episodes").glob("ep_*.npz")):
        with np.load(path) as snap:
            bounds, path_xy, goals = snap["execution_bounds"], snap["path_xy"], snap["execution_goal_xy"]
            for i, (option, success) in enumerate(
                zip(snap["execution_option"], snap["execution_success"], strict=True)
            ):
                start, goal = path_xy[bounds[i]], goals[i]
                rows.append(
                    (
                        int(path.stem.split("_")[1]),
                        int(option),
                        int(success),
                        int(bounds[i + 1] - bounds[i]),
                        *(f"{v:.3f}" for v in (*start, *goal, float(np.hypot(*(goal - start))))),
                    )
                )
    with out.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(
            ["episode", "option", "success", "steps", "start_x", "start_y", "goal_x", "goal_y", "distance_m"]
        )
        writer.writerows(rows)


DISTANCE_BINS_M = (0.0, 2.0, 4.0, 8.0, 16.0, math.inf)
"""Bins of an execution's start-to-subgoal distance [m] for its success rate."""


def option_lines(rows: list[dict[str, str]]) -> list[str]:
    """Each option's executions and successes in ``rows`` (``executions.csv``'s), and by how far from its
    subgoal each execution started."""
    runs, wins = Counter(r["option"] for r in rows), Counter(r["option"] for r in rows if r["success"] == "1")
    lines = []
    for option in sorted(runs, key=int):
        mine = [r for r in rows if r["option"] == option]
        lines.append(
            f"  option {option}: {runs[option]} executions from episode {mine[0]['episode']}, {wins[option]} "
            f"successes ({wins[option] / runs[option]:.4f})"
        )
        for lo, hi in itertools.pairwise(DISTANCE_BINS_M):
            inside = [r for r in mine if lo <= float(r["distance_m"]) < hi]
            won = sum(r["success"] == "1" for r in inside)
            lines.append(
                f"    started {lo:g}-{hi:g} m from its subgoal: {len(inside)} executions, {won} successes"
            )
    return lines


def executions(table: Path) -> None:
    with table.open(newline="") as f:
        rows = list(csv.DictReader(f))
    print(f"option executions ({table.name}, {len({r['episode'] for r in rows})} episodes):")
    print("\n".join(option_lines(rows)))


if __name__ == "__main__":
    given = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "antmaze_d4rl_binary_s0"
    main(given)
    table = HERE / "antmaze_d4rl_binary_s0" / "executions.csv"
    if (given / "episodes").is_dir():
        write_executions(given, table)
    if table.is_file():
        executions(table)
