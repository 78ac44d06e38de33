"""The learners' calibration at the start states against rollouts, for the finished Figure 3 runs.

Run from the repository root on the campaign's run directories (their checkpoints are not committed):
``.venv/bin/python docs/results/manipulation/fig3/calibration.py ~/campaign/fig3/runs/lever_weighted_count_s0 ...``.
For each run it restores the newest checkpoint, rolls the run's evaluation policy out once from every one of the
250 starts (the paper protocol's evaluation), and compares the outcomes with what the learner predicted at each
start: the classifier's probability and, for a learner with an IVF, the IVF's value V(s0). Prints per predictor
the Brier score and the success rate per probability bin. Nothing is written to the runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from grasp_affordance.runs import load_trainer
from grasp_affordance.runs.calibration import brier_score, reliability


def main(runs: list[Path]) -> None:
    for run in runs:
        trainer = load_trainer(run)
        try:
            starts = np.arange(len(trainer.candidates))
            result = trainer.evaluate(starts)
            states = trainer.start_observations
            predictors = {"classifier probability": trainer.learner.probability(states)}
            # The run's learner sits inside its gestation wrapper.
            ivf = getattr(getattr(trainer.learner, "learner", trainer.learner), "ivf", None)
            if ivf is not None:
                predictors["IVF value"] = ivf.value(states)
        finally:
            trainer.close()
        succeeded = result.successes
        print(
            f"{run.name} at episode {trainer.episode}: {int(succeeded.sum())} of {len(starts)} starts succeeded"
        )
        for name, p in predictors.items():
            bins = ", ".join(
                f"[{b.low:.1f}, {b.high:.1f}): {b.success_rate:.2f} of {b.n_starts}"
                if b.n_starts
                else f"[{b.low:.1f}, {b.high:.1f}): none"
                for b in reliability(np.asarray(p)[result.starts], succeeded)
            )
            print(f"  {name}: Brier {brier_score(np.asarray(p)[result.starts], succeeded):.3f}; {bins}")


if __name__ == "__main__":
    main([Path(a).expanduser() for a in sys.argv[1:]])
