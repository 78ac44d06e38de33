"""Comparing runs in tests: a run's metrics rows without the columns that time it."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from grasp_affordance.runs.rundir import RunDir


def untimed_rows(run: Path, timing: Iterable[str]) -> list[dict[str, str]]:
    """The rows of the run's ``metrics.csv`` without the ``timing`` columns (wall-clock time, memory): what two
    runs of the same settings must agree on exactly, however they were interrupted and resumed."""
    drop = set(timing)
    return [{k: v for k, v in row.items() if k not in drop} for row in RunDir.open(run).metrics.read_rows()]
