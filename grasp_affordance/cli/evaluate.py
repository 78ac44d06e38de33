"""``grasp-affordance eval RUN``: success rate, initiation accuracy and true size of a run now.

The run is restored from its newest checkpoint and evaluated as during training (Appendix D: one greedy
rollout per start, compared with the learner's decision there), on the run's evaluation starts or, with
``--all``, on every start. ``--details FILE.csv`` also writes one row per evaluated start (its grasp, whether it
is on the moving part, the learner's probability, score and decision, and the rollout's outcome) and prints how
well the probabilities are calibrated against the outcomes. Nothing is written to the run.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class EvalConfig:
    """What ``eval`` evaluates and writes (the run itself is never written)."""

    all: bool = False
    """Evaluate every start of the candidate set, not only the run's evaluation starts."""
    details: Path | None = None
    """Also write one row per evaluated start to this ``.csv`` and print the calibration."""

    def __post_init__(self) -> None:
        if self.details is not None and Path(self.details).suffix != ".csv":
            raise InputError(f"--details expects a .csv file name, got {str(self.details)!r}")


OPTIONS: dict[str, Option] = {
    "all": Option("all", bool, "evaluate every start, not only the run's subset", switch=True),
    "details": Option(
        "details",
        Path,
        "write one row per evaluated start and print the probabilities' calibration",
        metavar="FILE.csv",
    ),
}
"""The options of ``eval`` over its ``EvalConfig``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``eval``."""
    parser.add_argument("run", metavar="RUN", help="run directory")
    add_options(parser, OPTIONS, EvalConfig)


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    import numpy as np

    from grasp_affordance.runs import MetricsTable, Value, format_table, load_trainer
    from grasp_affordance.runs.calibration import brier_score, reliability

    cfg = apply(EvalConfig(), given(args, OPTIONS), OPTIONS)
    trainer = load_trainer(args.run)
    try:
        starts = np.arange(len(trainer.candidates)) if cfg.all else None
        result = trainer.evaluate(starts)
        probabilities = trainer.learner.probability(trainer.start_observations)[result.starts]
    finally:
        trainer.close()
    print(format_table([{"run": args.run, **result.row(trainer.episode)}]))
    if cfg.details is None:
        return 0
    c = trainer.candidates
    rows: list[dict[str, Value]] = [
        {
            "start": int(s),
            "grasp": int(c.grasp_index[s]),
            "grasp_geom": str(c.grasp_geom[s]),
            "on_moving_part": bool(c.on_moving_part[s]),
            "probability": float(p),
            "score": float(result.scores[s]),
            "decision": bool(d),
            "success": bool(y),
        }
        for s, p, d, y in zip(result.starts, probabilities, result.decisions, result.successes, strict=True)
    ]
    MetricsTable(cfg.details, index="start").replace(rows)
    print(format_table([asdict(b) for b in reliability(probabilities, result.successes)]))
    moving = c.on_moving_part[result.starts]
    succeeded = result.successes
    print(
        f"Brier score {brier_score(probabilities, succeeded):.3f}; successes from grasps on the moving part: "
        f"{int((succeeded & moving).sum())} of {int(succeeded.sum())}; moving-part starts that succeed: "
        f"{int((succeeded & moving).sum())} of {int(moving.sum())}"
    )
    print(f"per-start rows: {cfg.details}")
    return 0
