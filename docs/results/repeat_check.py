"""Does a run started again repeat the committed one? Compares two run directories' metrics.csv and eval.csv row
by row in every column but the wall-clock ones, and prints, per file, how many rows both have, how many leading
rows are equal exactly (the text as written, so bit for bit), and the first row and columns where they part.

    python docs/results/repeat_check.py docs/results/manipulation/fig3/lever_random_none_s1 \
        ~/campaign/fig3/runs/lever_random_none_s1
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

TIMING_COLUMNS = frozenset({"wall_s", "rollout_seconds", "update_seconds", "max_rss_gib"})
"""Columns that measure the machine, not the run."""


def rows_of(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def compare(name: str, first: Path, second: Path) -> str:
    a, b = rows_of(first / name), rows_of(second / name)
    shared = min(len(a), len(b))
    for i in range(shared):
        columns = sorted(k for k in a[i].keys() - TIMING_COLUMNS if a[i][k] != b[i].get(k))
        if columns:
            return f"{name}: {len(a)} and {len(b)} rows; first {i} equal, row {i + 1} differs in {', '.join(columns)}"
    return f"{name}: {len(a)} and {len(b)} rows; all {shared} shared rows equal outside {', '.join(sorted(TIMING_COLUMNS))}"


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: repeat_check.py RUN_DIR OTHER_RUN_DIR", file=sys.stderr)
        return 2
    first, second = Path(argv[0]), Path(argv[1])
    for run in (first, second):
        if not (run / "metrics.csv").is_file():
            print(f"repeat_check.py: {run} has no metrics.csv; give two run directories", file=sys.stderr)
            return 2
    for name in ("metrics.csv", "eval.csv"):
        if (first / name).is_file() and (second / name).is_file():
            print(compare(name, first, second))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
