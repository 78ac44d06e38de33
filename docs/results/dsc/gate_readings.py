"""The DSC gate (issue 22) read from a run's metrics.csv: every number docs/results/README.md gives about it.

Run from the repository root: ``.venv/bin/python docs/results/dsc/gate_readings.py [RUN]`` (default: this
folder's ``antmaze_d4rl_binary_s0``). Prints the episodes done, the first episode whose goal option is out of
gestation, the number of options over time, training success and the upside-down fraction per block of 50
episodes, the upside-down fraction of all stored steps (each episode's fraction weighted by its steps: the
replay holds every step), and the evaluations from the true start.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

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
    print("options at episode: " + ", ".join(f"{r['episode']}: {int(number(r['options']))}" for r in rows[24::25]))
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
    evals = [(r["episode"], number(r["eval_success"])) for r in rows if not math.isnan(number(r["eval_success"]))]
    reached = sum(v for _, v in evals)
    print(f"evaluations from the true start: {len(evals)}, reached the goal {int(reached)}")
    print("  " + ", ".join(f"{e}: {int(v)}" for e, v in evals))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "antmaze_d4rl_binary_s0")
