"""``grasp-affordance eval RUN``: success rate, initiation accuracy and true size of a run now.

The run is restored from its newest checkpoint and evaluated as during training (Appendix D: one greedy
rollout per start, compared with the learner's decision there), on the run's evaluation starts or, with
``--all``, on every start. Nothing is written to the run.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``eval``."""
    parser.add_argument("run", metavar="RUN", help="run directory")
    parser.add_argument("--all", action="store_true", help="evaluate every start, not only the run's subset")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from grasp_affordance.runs import format_table, load_trainer

    trainer = load_trainer(args.run)
    try:
        starts = np.arange(len(trainer.candidates)) if args.all else None
        result = trainer.evaluate(starts)
    finally:
        trainer.close()
    row = {"run": args.run, **result.row(trainer.episode)}
    print(format_table([row]))
    return 0
