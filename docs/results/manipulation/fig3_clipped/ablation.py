"""The clipped-target ablation of Figure 3: each run here against the paper-protocol run of the same learner and
seed in ../fig3 (the same candidate set, settings and code; only ``clip_targets`` differs).

Run from the repository root: ``.venv/bin/python docs/results/manipulation/fig3_clipped/ablation.py``.
Per pair: episodes compared (the fewer of the two), success over the last 500 of those and over all of them, the
episode where the two first differ (start, success or return), and the critic loss's worst 500-episode mean.
Per learner: the mean ± standard error over seeds of clipped minus unclipped, over the finished pairs (both runs
with summary.json). A partial run is compared over the episodes it has, said so, and left out of the means.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "fig3"))
from readings import column, first_difference, mean_se, rows  # noqa: E402


def worst_critic(table: list[dict[str, str]], episodes: int) -> float:
    critic = column(table, "td3_critic_loss")[:episodes]
    return max(float(np.nanmean(critic[i : i + 500])) for i in range(0, episodes, 500))


def main(clipped: Path, paper: Path) -> None:
    runs = sorted(p.parent for p in clipped.glob("lever_*/config.json"))
    if not runs:
        raise SystemExit(f"no clipped runs under {clipped}")
    gains: dict[str, dict[str, list[float]]] = {}
    for run in runs:
        twin = paper / run.name
        if not (twin / "metrics.csv").is_file():
            print(f"{run.name}: no paper-protocol run at {twin}")
            continue
        config = json.loads((run / "config.json").read_text())["config"]
        if not config["clip_targets"]:
            raise SystemExit(f"{run} does not clip its targets")
        a, b = rows(twin / "metrics.csv"), rows(run / "metrics.csv")
        n = min(len(a), len(b))
        last = slice(max(0, n - 500), n)
        s_paper, s_clip = column(a, "success")[:n], column(b, "success")[:n]
        state = "finished" if (run / "summary.json").is_file() else "partial"
        print(f"{run.name} ({state}, {len(b)} episodes; compared over 1-{n})")
        print(
            f"  last 500 ({last.start + 1}-{n}): unclipped {s_paper[last].mean():.3f}, clipped "
            f"{s_clip[last].mean():.3f}; episodes 1-{n}: unclipped {s_paper.mean():.3f}, clipped {s_clip.mean():.3f}"
        )
        print(
            f"  first differ at episode {first_difference(a, b)}; worst critic loss per 500: unclipped "
            f"{worst_critic(a, n):.4f}, clipped {worst_critic(b, n):.4f}"
        )
        if state == "partial" or not (twin / "summary.json").is_file():
            continue
        gain = gains.setdefault(f"{config['learner']}+{config['optimism']}", {"last": [], "whole": []})
        gain["last"].append(float(s_clip[last].mean() - s_paper[last].mean()))
        gain["whole"].append(float(s_clip.mean() - s_paper.mean()))
    print("\nclipped minus unclipped, mean ± standard error over the finished pairs' seeds")
    for key, gain in sorted(gains.items()):
        print(f"  {key}: last 500 {mean_se(gain['last'])}")
        print(f"  {key}: all compared episodes {mean_se(gain['whole'])}")


if __name__ == "__main__":
    main(HERE, HERE.parent / "fig3")
