"""The numbers docs/results/README.md and README.md read from these runs' files (issue 21, item 4).

Run from the repository root: ``.venv/bin/python docs/results/manipulation/paper_scale/readings.py``; the output
is committed beside this script as ``readings.txt``. Windows are blocks of 250 (or 500) episodes counted from
episode 1 (1-250, 251-500, ...), the last one shorter when a run stopped inside it.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.grasps.candidates import CandidateSet

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[3]
Row = dict[str, str]


def rows(run: str, name: str) -> list[Row]:
    with open(HERE / run / name, newline="") as f:
        return list(csv.DictReader(f))


def column(table: list[Row], key: str) -> NDArray[np.float64]:
    return np.array([float(r[key]) if r[key] != "" else np.nan for r in table])


def blocks(values: NDArray[np.float64], size: int) -> list[tuple[int, int, float]]:
    """(first episode, last episode, mean) of each block of ``size`` episodes from episode 1."""
    n = len(values)
    return [(i + 1, min(i + size, n), float(np.nanmean(values[i : i + size]))) for i in range(0, n, size)]


def config(run: str) -> dict[str, Any]:
    with open(HERE / run / "config.json") as f:
        return dict(json.load(f)["config"])


def inputs(run: str) -> dict[str, str]:
    with open(HERE / run / "inputs.json") as f:
        return dict(json.load(f))


def weighted_success(row: Row) -> float:
    """eval.csv's score-weighted success (``score_weighted_success``; ``success_rate`` in these older runs)."""
    return float(row.get("score_weighted_success") or row["success_rate"])


def main() -> None:
    runs = sorted(p.name for p in HERE.iterdir() if (p / "metrics.csv").exists())

    # The protocol these runs share.
    every = {r: int(config(r)["eval_every"]) for r in runs}
    starts = {int(config(r)["eval_starts"]) for r in runs}
    ivf = {config(r)["initiation"]["ivf"]["updates_per_transition"] for r in runs}
    cands = {inputs(r)["candidates"] for r in runs}
    offset = {config(r)["initiation"]["count_offset"] for r in runs if config(r)["optimism"] == "count"}
    print(f"protocol: {len(runs)} runs; eval_starts {sorted(starts)}; candidates {sorted(cands)}")
    print(f"protocol: ivf updates_per_transition {sorted(ivf)} (one IVF update per env step)")
    print(f"protocol: count bonus offset {sorted(offset)} (c / sqrt(N + 1)) in every count-bonus run")
    print(
        f"protocol: eval_every 500 in {sum(v == 500 for v in every.values())} runs; other: "
        + ", ".join(f"{r} {v}" for r, v in every.items() if v != 500)
    )

    # eval.csv: the score-weighted success against the fraction of evaluated starts that succeeded.
    for run in (
        "lever_weighted_count_s1",
        "lever_ivf_count_s0",
        "lever_binary_none_s0_clip",
        "lever_weighted_count_s0_clip",
    ):
        last = rows(run, "eval.csv")[-1]
        print(
            f"eval {run} episode {last['episode']}: score-weighted success {weighted_success(last):.2f}, "
            f"true size (fraction of the {last['n_starts']} starts that succeeded) {float(last['true_size']):.2f}, "
            f"accuracy {float(last['accuracy']):.2f}, predicted size {float(last['predicted_size']):.2f}"
        )
    clip = rows("lever_weighted_count_s0_clip", "eval.csv")
    upto = [float(r["predicted_size"]) for r in clip if int(r["episode"]) <= 4000]
    print(
        f"eval lever_weighted_count_s0_clip: predicted size {min(upto):.2f}-{max(upto):.2f} through episode 4000, "
        "then " + ", ".join(f"{float(r['predicted_size']):.2f}" for r in clip if int(r["episode"]) > 4000)
    )
    print(
        "eval lever_weighted_count_s0_clip (episode: score-weighted success, accuracy): "
        + "; ".join(f"{r['episode']}: {weighted_success(r):.2f}, {float(r['accuracy']):.2f}" for r in clip)
    )

    # Best 250-episode window and critic loss over the last 250 episodes, every run.
    for run in runs:
        m = rows(run, "metrics.csv")
        first, end, best = max(blocks(column(m, "success"), 250), key=lambda b: b[2])
        loss = column(m, "td3_critic_loss")
        print(
            f"window {run}: {len(m)} episodes, best 250-episode block {best:.3f} ({first}-{end}), "
            f"critic loss last 250 {np.nanmean(loss[-250:]):.4f}"
        )

    # Slide: starts with at least one success, by whether the start's grasp is on the moving part.
    cs = CandidateSet.load(ROOT / "candidates" / "slide.npz")
    moving = cs.on_moving_part
    for run in ("slide_weighted_count_s0", "slide_random_none_s0"):
        assert inputs(run)["candidates_sha256"] == cs.content_hash()
        m = rows(run, "metrics.csv")
        start = np.array([int(r["start"]) for r in m])
        won = np.unique(start[column(m, "success") == 1])
        print(
            f"slide {run}: {len(won)} of {len(moving)} starts succeeded at least once ({len(won) / len(moving):.3f}): "
            f"{int(moving[won].sum())} of the {int(moving.sum())} on the moving part, "
            f"{int((~moving[won]).sum())} of the {int((~moving).sum())} on fixed parts; "
            f"moving fraction {cs.moving_fraction:.2f}"
        )
        evals = "; ".join(
            f"{r['episode']}: {weighted_success(r):.2f}, {float(r['accuracy']):.2f}, {float(r['true_size']):.2f}, "
            f"{float(r['predicted_size']):.2f}"
            for r in rows(run, "eval.csv")
        )
        print(f"slide {run} (episode: score-weighted success, accuracy, true size, predicted size): {evals}")
        rates = ", ".join(f"{b[2]:.3f} ({b[0]}-{b[1]})" for b in blocks(column(m, "success"), 500))
        print(f"slide {run}: success per 500 {rates}; last 500 {np.mean(column(m, 'success')[-500:]):.3f}")

    # The two unclipped seed-0 weighted runs: where they part, and the second one's critic loss.
    a, b = (
        rows("lever_weighted_count_s0_earlier", "metrics.csv"),
        rows("lever_weighted_count_s0", "metrics.csv"),
    )
    for keys in (("start",), ("return", "length"), ("td3_critic_loss",)):
        ep = next(x["episode"] for x, y in zip(a, b, strict=False) if any(x[k] != y[k] for k in keys))
        print(f"seed-0 weighted runs: first episode where {' or '.join(keys)} differs: {ep}")
    for run in ("lever_weighted_count_s0_earlier", "lever_weighted_count_s0"):
        print(
            f"seed-0 weighted runs: {run} first evaluation at episode {rows(run, 'eval.csv')[0]['episode']}"
        )
    loss = column(b, "td3_critic_loss")
    print(
        f"lever_weighted_count_s0: first episode with a critic loss (TD3 updates) {int(np.argmax(~np.isnan(loss))) + 1}"
    )
    print(
        "lever_weighted_count_s0 success per 250: "
        + ", ".join(f"{v:.3f} ({f}-{t})" for f, t, v in blocks(column(b, "success"), 250))
    )
    print(
        "lever_weighted_count_s0 critic loss per 250: "
        + ", ".join(f"{v:.4f} ({f}-{t})" for f, t, v in blocks(loss, 250))
    )
    binary = column(rows("lever_binary_none_s0", "metrics.csv"), "td3_critic_loss")
    print(
        "lever_binary_none_s0 critic loss per 500: "
        + ", ".join(f"{v:.3f}" for _, _, v in blocks(binary, 500))
    )

    # Clipped seed-0 runs: critic loss per 500 episodes and in single episodes.
    per500: list[float] = []
    for run in ("lever_weighted_count_s0_clip", "lever_binary_none_s0_clip", "lever_random_none_s0_clip"):
        loss = column(rows(run, "metrics.csv"), "td3_critic_loss")
        per500 += [v for _, _, v in blocks(loss, 500)]
        print(
            f"clipped {run}: largest single-episode critic loss {np.nanmax(loss):.4f} "
            f"(episode {int(np.nanargmax(loss)) + 1})"
        )
    print(f"clipped: critic loss per 500 episodes, all three runs: {min(per500):.4f}-{max(per500):.4f}")


if __name__ == "__main__":
    main()
