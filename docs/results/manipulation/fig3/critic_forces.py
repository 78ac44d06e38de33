"""Where a TD3 critic's values leave the returns the task can give, against the fingertip forces it reads.

Run from the repository root with campaign run directories (checkpoints are not committed):
``.venv/bin/python docs/results/manipulation/fig3/critic_forces.py ~/campaign/fig3/runs_clipped/lever_binary_none_s2
...``. For each run: its trainer restored from the newest checkpoint, the critic's first member evaluated on every
stored (observation, action) pair of its replay, and those values binned by the larger fingertip's |f| [N] in the
observation (entries 32-37, raw under the paper protocol). The task's returns lie in [0, high] (the progress
reward's bound, the clipped targets' range, ``return_range``: Lever 1.5, Door 1.3), so a value more than 0.5 outside
it is one no return can teach; the table gives, per force bin, how many stored steps fall there, their mean |Q| and
the share of values outside that band.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import torch

from grasp_affordance.envs.candidates_task import fitted_task
from grasp_affordance.runs import load_trainer
from grasp_affordance.runs.task_env import return_range

FORCE_EDGES_N = (0.0, 10.0, 100.0, 1000.0, np.inf)
"""Bins of the larger fingertip's |f| [N]."""
MARGIN = 0.5
"""Values farther than this outside the task's return range are ones no return can teach."""
CHUNK = 8192
"""Replay rows through the critic at a time."""


def main(run: Path) -> None:
    trainer = load_trainer(run)
    try:
        cfg = trainer.config
        spec = fitted_task(cfg.task, trainer.candidates, str(run), cfg.success_threshold, cfg.lift_height_m)
        low, high = return_range(spec, cfg.reward)
        band = (round(low - MARGIN, 6), round(high + MARGIN, 6))
        replay, size = trainer.updates.replay, len(trainer.updates.replay)
        obs_parts, q_parts = [], []
        with torch.no_grad():
            for lo in range(0, size, CHUNK):
                batch = replay.gather(np.arange(lo, min(lo + CHUNK, size)))
                obs_parts.append(batch.observations.numpy())
                q_parts.append(trainer.agent.critic(batch.observations, batch.actions)[0, :, 0].numpy())
        episode = trainer.episode
    finally:
        trainer.close()
    obs, q = np.concatenate(obs_parts), np.concatenate(q_parts)
    force = np.linalg.norm(obs[:, 32:38].reshape(-1, 2, 3), axis=2).max(axis=1)
    other = np.abs(np.delete(obs, np.s_[32:38], axis=1)).max()
    outside = (q < band[0]) | (q > band[1])
    print(
        f"{run.name}: episode {episode}, {size} stored steps; critic value median {np.median(q):.3f}, "
        f"max |Q| {np.abs(q).max():.1f}; outside [{band[0]}, {band[1]}]: {outside.mean():.4f} of the steps; "
        f"largest |entry| outside the forces {other:.1f}"
    )
    for lo, hi in itertools.pairwise(FORCE_EDGES_N):
        inside = (force >= lo) & (force < hi)
        if inside.any():
            print(
                f"  |f| in [{lo:g}, {hi:g}) N: {int(inside.sum())} steps, mean |Q| {np.abs(q[inside]).mean():.3f}, "
                f"outside the band {outside[inside].mean():.4f}"
            )


if __name__ == "__main__":
    for path in sys.argv[1:]:
        main(Path(path))
