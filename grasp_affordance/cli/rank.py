"""``grasp-affordance rank RUN [--top N]``: a run's start states ranked by learned initiation probability.

Prints the best ``N`` starts with their grasp, the geom it closes on and whether that geom moves with the
object, and writes the full ranking to ``RUN/ranking.csv``.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rank``."""
    parser.add_argument("run", metavar="RUN", help="run directory")
    parser.add_argument("--top", type=int, default=20, help="how many starts to print (default 20)")


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict
    from pathlib import Path

    from grasp_affordance.atomic import check_writable
    from grasp_affordance.errors import InputError
    from grasp_affordance.runs import (
        RANKING_FILE,
        format_table,
        load_trainer,
        moving_precision,
        rank_starts,
        write_ranking,
    )

    if args.top < 1:
        raise InputError(f"--top must be at least 1, got {args.top}")
    check_writable(Path(args.run) / RANKING_FILE)
    trainer = load_trainer(args.run)
    try:
        states = trainer.start_observations
        scores = trainer.learner.scores(states, starts=trainer.starts)
        ranked = rank_starts(trainer.learner.probability(states), scores, trainer.candidates)
    finally:
        trainer.close()
    path = trainer.run.path / RANKING_FILE
    write_ranking(path, ranked)
    print(format_table([asdict(r) for r in ranked[: args.top]]))
    top = min(args.top, len(ranked))
    print(
        f"on the moving part: {moving_precision(ranked, top):.2f} of the top {top}, "
        f"{moving_precision(ranked, len(ranked)):.2f} of all {len(ranked)} starts"
    )
    print(f"after {trainer.episode} episodes; full ranking: {path}")
    return 0
