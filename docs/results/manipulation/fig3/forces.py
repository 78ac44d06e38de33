"""Raw fingertip forces in a paper-protocol run's TD3 replay, against its critic-loss spikes.

Run from the repository root with a campaign run directory (checkpoints are not committed):
``.venv/bin/python docs/results/manipulation/fig3/forces.py ~/campaign/fig3/runs/lever_weighted_count_s0``.
Reads the newest checkpoint's replay (observation entries 32-37: left and right fingertip forces [N], raw under
the paper protocol) and metrics.csv, and prints the force magnitudes, the episodes with the largest readings
and when the critic loss (a mean over batches drawn from the whole replay) exceeded 0.5.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import torch


def main(run: Path) -> None:
    checkpoint = sorted((run / "checkpoints").glob("ckpt_*.pt"))[-1]
    state = torch.load(checkpoint, weights_only=False, map_location="cpu")
    replay = state["replay"]
    obs = np.asarray(replay["observations"]["__ndarray__"])[: int(replay.get("size", 10**9))]
    force = np.linalg.norm(obs[:, 32:38].reshape(-1, 2, 3), axis=2).max(axis=1)  # the larger fingertip's |f|
    with (run / "metrics.csv").open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["episode"]) <= int(checkpoint.stem.split("_")[1])]
    ends = np.array([int(r["total_steps"]) for r in rows])
    starts = np.concatenate([[0], ends[:-1]])
    loss = np.array([float(r["td3_critic_loss"]) if r["td3_critic_loss"] not in ("", "nan") else 0.0 for r in rows])
    # Each episode's largest reading, against when the critic loss (a mean over replay batches) spiked.
    peak = np.array([force[lo:hi].max() if hi > lo else 0.0 for lo, hi in zip(starts, ends, strict=True)])
    spikes = np.flatnonzero(loss > 0.5) + 1
    print(f"{run.name}: {checkpoint.name}, {len(force)} stored steps, {len(rows)} episodes")
    q = np.percentile(force, [50, 99, 99.9])
    print(
        f"  larger fingertip |f| over all stored steps: median {q[0]:.1f} N, 99th percentile {q[1]:.1f} N, "
        f"99.9th {q[2]:.1f} N, max {force.max():.1f} N"
    )
    top = np.argsort(peak)[::-1][:8]
    print("  episodes with the largest readings: " + ", ".join(f"{i + 1}: {peak[i]:.0f} N" for i in sorted(top)))
    if len(spikes):
        print(f"  episodes with critic loss > 0.5: {len(spikes)}, from {spikes[0]} to {spikes[-1]}")
        before = peak[: spikes[0] - 1]
        print(f"  largest reading stored before the first of them: {before.max() if len(before) else 0:.0f} N")
    else:
        print("  episodes with critic loss > 0.5: none")

if __name__ == "__main__":
    main(Path(sys.argv[1]))
