"""A grid of Algorithm 1 runs (methods × optimism × seeds) through the shared sweep machinery.

Each run goes to ``OUT/<env>_<obs>_<method>_<optimism>_s<seed>`` as an ordinary run directory, so
``grasp-affordance plot OUT`` draws Figures 2 and 9 from the sweep; finished runs are skipped, unfinished ones
resumed and failed ones retried, on a local process pool or on Ray (``grasp_affordance.runs.run_sweep``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from grasp_affordance.errors import InputError
from grasp_affordance.runs import SweepJob, SweepOutcome, Value, format_table
from hrl.accuracy.config import AccuracyConfig, default_optimism


def accuracy_grid(
    base: AccuracyConfig,
    methods: Sequence[str],
    optimisms: Sequence[str] | None,
    seeds: Sequence[int],
    out: str | Path,
) -> list[SweepJob]:
    """One job per valid (method, optimism, seed), every other setting taken from ``base``.

    ``optimisms=None`` gives each method its paper setting (:func:`default_optimism`). Combinations the
    experiment does not define (the binary classifier takes no competence bonus) are left out, as the
    manipulation grid does; a grid with no valid combination is an error.
    """
    if not methods or (optimisms is not None and not optimisms) or not seeds:
        raise InputError("an accuracy sweep needs at least one method, one optimism setting and one seed")
    jobs = []
    # Seeds outermost, as the manipulation sweep: a campaign stopped part-way has every learner at its first seeds.
    for seed in dict.fromkeys(seeds):
        for method in dict.fromkeys(methods):
            chosen = [default_optimism(base.env, method)] if optimisms is None else optimisms
            for optimism in dict.fromkeys(chosen):
                try:
                    cfg = dataclasses.replace(base, method=method, optimism=optimism, seed=seed)
                except InputError:
                    continue
                keys = {"env": cfg.env, "method": method, "optimism": optimism, "seed": seed}
                jobs.append(SweepJob(cfg.name, cfg, Path(out) / cfg.name, keys))
    if not jobs:
        raise InputError(f"no valid run in the grid methods={list(methods)} x optimism={optimisms}")
    return jobs


def outcome_table(outcomes: Sequence[SweepOutcome]) -> str:
    """One row per run: status, attempts, final accuracy, true and predicted size, minutes."""
    rows: list[dict[str, Value | None]] = []
    for o in outcomes:
        final = dict((o.summary or {}).get("final", {}))
        rows.append(
            {
                "run": o.job.name,
                "status": o.status,
                "attempts": o.attempts,
                "episodes": int(final["episode"]) if "episode" in final else None,
                "accuracy": final.get("accuracy"),
                "true_size": final.get("true_size"),
                "predicted_size": final.get("predicted_size"),
                "minutes": o.seconds / 60,
            }
        )
    return format_table(rows)


__all__ = ["accuracy_grid", "outcome_table"]
