"""``grasp-affordance rank RUN [--top N]``: a run's start states ranked by learned initiation probability.

Prints the best ``N`` starts with their grasp, the geom it closes on and whether that geom moves with the
object, and writes the full ranking to ``RUN/ranking.csv``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from grasp_affordance.cli.options import Option, add_options, apply, given
from grasp_affordance.errors import InputError


@dataclass(frozen=True)
class RankConfig:
    """What ``rank`` prints (``ranking.csv`` always holds every start)."""

    top: int = 20
    """How many of the best starts to print."""

    def __post_init__(self) -> None:
        if not (isinstance(self.top, int) and self.top >= 1):
            raise InputError(f"--top must be at least 1, got {self.top!r}")


OPTIONS: dict[str, Option] = {"top": Option("top", int, "how many starts to print")}
"""The options of ``rank`` over its ``RankConfig``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rank``."""
    parser.add_argument("run", metavar="RUN", help="run directory")
    add_options(parser, OPTIONS, RankConfig)


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict
    from pathlib import Path

    from grasp_affordance.atomic import check_writable
    from grasp_affordance.runs import (
        RANKING_FILE,
        format_table,
        load_trainer,
        moving_precision,
        rank_starts,
        write_ranking,
    )

    top = apply(RankConfig(), given(args, OPTIONS), OPTIONS).top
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
    print(format_table([asdict(r) for r in ranked[:top]]))
    top = min(top, len(ranked))
    print(
        f"on the moving part: {moving_precision(ranked, top):.2f} of the top {top}, "
        f"{moving_precision(ranked, len(ranked)):.2f} of all {len(ranked)} starts"
    )
    print(f"after {trainer.episode} episodes; full ranking: {path}")
    return 0
