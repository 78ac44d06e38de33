"""Q(s, a) of a run's checkpointed TD3 critic against the discounted returns its replay's episodes got: per 250
episodes at their first step, then at every step of the last 250, and which observations the highest-Q states
carry (q_vs_return.txt in a run's folder is this script's output on its checkpoint).

    MUJOCO_GL=osmesa python docs/results/manipulation/paper_scale/q_vs_return.py RUN_DIR
"""

from __future__ import annotations

import csv
import sys

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.errors import GraspAffordanceError
from grasp_affordance.runs.runner import Trainer, load_trainer

BLOCK = 250
"""Episodes per line of the first table, and episodes at the end read step by step."""
TOP_Q_STATES = 2000
"""How many of the last episodes' highest-Q states are compared with all of them."""
OBSERVATION_PARTS = {
    "joint_vel |max|": slice(14, 21),
    "tip force symlog |max|": slice(32, 38),
    "object q": slice(50, 51),
    "gripper qpos": slice(28, 30),
}
"""Slices of the 51-D Lever observation read for the highest-Q states."""


def returns_to_go(
    rewards: NDArray[np.float32], terminals: NDArray[np.float32], gamma: float
) -> NDArray[np.float64]:
    """One episode's discounted return from every step, not bootstrapping past a terminal step."""
    out = np.zeros(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc * (1.0 - float(terminals[t]))
        out[t] = acc
    return out


def q_values(
    trainer: Trainer, observations: NDArray[np.float32], actions: NDArray[np.float32]
) -> NDArray[np.float32]:
    """The first critic's Q at each row, ``(N,)``."""
    with torch.no_grad():
        q = trainer.agent.critic(torch.from_numpy(observations), torch.from_numpy(actions))
    return np.asarray(q[0, :, 0].numpy())


def report(run: str) -> None:
    trainer = load_trainer(run)
    try:
        n = len(trainer.updates.replay)
        batch = trainer.updates.replay.gather(np.arange(n))
        obs = batch.observations.numpy()
        act = batch.actions.numpy()
        rew = batch.rewards.numpy()
        term = batch.terminals.numpy()
        with open(f"{run}/metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))[: trainer.episode]
        lengths = np.array([int(r["length"]) for r in rows])
        if lengths.sum() != n:
            raise SystemExit(
                f"q_vs_return.py: {n} transitions in the replay but {lengths.sum()} in metrics.csv"
            )
        ends = np.cumsum(lengths)
        starts = ends - lengths
        gamma = trainer.agent.cfg.gamma
        print("episodes", len(rows), "transitions", n)
        large = {i: round(float(v), 1) for i, v in enumerate(np.abs(obs).max(0)) if v > 10}
        print("obs |max| per dim >10:", large)
        for lo in range(0, len(rows), BLOCK):
            idx = np.arange(lo, min(lo + BLOCK, len(rows)))
            q = q_values(trainer, obs[starts[idx]], act[starts[idx]])
            g = np.array(
                [returns_to_go(rew[starts[e] : ends[e]], term[starts[e] : ends[e]], gamma)[0] for e in idx]
            )
            success = np.mean([float(rows[e]["success"]) for e in idx])
            print(
                f"episodes {lo + 1}-{idx[-1] + 1}: Q(s0,a0) mean {q.mean():.3f} (max {q.max():.2f})  "
                f"MC return mean {g.mean():.3f} (max {g.max():.2f})  success {success:.2f}"
            )
        first = max(0, len(rows) - BLOCK)
        tail = slice(starts[first], n)
        q = q_values(trainer, obs[tail], act[tail])
        g = np.concatenate(
            [
                returns_to_go(rew[starts[e] : ends[e]], term[starts[e] : ends[e]], gamma)
                for e in range(first, len(rows))
            ]
        )
        print(
            f"last {BLOCK} episodes, every step: Q mean {q.mean():.3f}, MC mean {g.mean():.3f}, "
            f"Q-MC mean {np.mean(q - g):.3f}, |Q-MC| 95th pct {np.percentile(np.abs(q - g), 95):.3f}, "
            f"Q max {q.max():.2f}, Q min {q.min():.2f}"
        )
        print("reward: max", float(rew.max()), "terminal fraction", float(term.mean()))
        top = np.argsort(q)[-TOP_Q_STATES:]
        for name, part in OBSERVATION_PARTS.items():
            top_mean = np.abs(obs[tail][top][:, part]).max(1).mean()
            all_mean = np.abs(obs[tail][:, part]).max(1).mean()
            print(f"{name}: top-Q states {top_mean:.3f}  all {all_mean:.3f}")
        print(
            "top-Q states: Q mean",
            q[top].mean(),
            "reward mean",
            rew[tail][top].mean(),
            "terminal",
            term[tail][top].mean(),
        )
    finally:
        trainer.close()


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: q_vs_return.py RUN_DIR", file=sys.stderr)
        return 2
    try:
        report(argv[0])
    except GraspAffordanceError as e:
        print(f"q_vs_return.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
