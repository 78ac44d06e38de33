"""Protocols: named sets of settings a run starts from, and what a run's settings depart from its protocol.

``project`` is the package's defaults. ``paper`` is every setting in which the paper and the authors' code
(``abagaria/affordances``, branch ``robot``) differ from them:

- TD3 with unclipped targets (the project clips them to the progress reward's return range);
- the authors' IVF: two sigmoid heads read out as their minimum, one gradient step after each episode
  (``init_gvf.update()``; the project takes one per env step) and prioritized replay without importance
  weights;
- the authors' evaluation: over all 250 starts (every 250 episodes, as the project's), with the behaviour
  policy's noise (their loop had no evaluation mode; the project rolls out the noiseless policy on a 50-start
  subset);
- raw fingertip forces in newtons (the project feeds their ``symlog``), with the replay's guard against a
  simulation gone wrong raised to 1e5 so that hard presses (about 1000 N at most with the rate limiter) are
  kept, as the authors kept everything;
- one candidate set per seed, made with that seed and with the authors' share of grasps on the moving part
  (:data:`PAPER_MOVING_GRASPS`; :func:`paper_candidates`); the shipped sets are one set for every seed.

A protocol is a starting point, not a lock: a setting given on top of it (an ablation, e.g. clipped targets
under the paper's protocol) is kept, and :func:`departures` names it, in ``summary.json`` and on the console.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from grasp_affordance.errors import InputError
from grasp_affordance.runs.config import TrainConfig, config_from_dict, config_to_dict
from grasp_affordance.runs.rundir import flatten
from grasp_affordance.vocabulary import CANDIDATES_TASK, PROTOCOL_NAMES, ProtocolName, TaskName, check_one_of

PAPER_MOVING_GRASPS: Mapping[TaskName, int] = {"door": 39, "lever": 9, "slide": 3}
"""Of the authors' 50 kept grasps, how many closed on the moving part (``shared/specs/manipulation-tasks.md``
§6, by nearest geom): the rest lie on the fixed frame, base, supports, plate or rails."""

PAPER_SETTINGS: Mapping[str, Any] = {
    "clip_targets": False,
    "eval_starts": None,
    "eval_policy": "behaviour",
    "tip_forces": "raw",
    "replay_max_abs": 1e5,
    "initiation.ivf.n_critics": 2,
    "initiation.ivf.importance_weights": False,
    "initiation.ivf.updates_per_transition": 0.0,
    "initiation.ivf.min_updates": 1,
    "initiation.ivf.max_updates": 1,
}
"""The paper protocol's settings (dotted keys of ``TrainConfig``) where they differ from the project's."""

PROTOCOL_SETTINGS: Mapping[ProtocolName, Mapping[str, Any]] = {"project": {}, "paper": PAPER_SETTINGS}
"""Each protocol's settings on top of ``TrainConfig``'s defaults."""


def protocol_config(protocol: str, base: TrainConfig | None = None) -> TrainConfig:
    """``base`` (default: ``TrainConfig()``) with ``protocol``'s settings and its name."""
    check_one_of("protocol", protocol, PROTOCOL_NAMES)
    data = config_to_dict(base if base is not None else TrainConfig())
    for key, value in {"protocol": protocol, **PROTOCOL_SETTINGS[protocol]}.items():  # type: ignore[index]
        *parents, last = key.split(".")
        node = data
        for part in parents:
            node = node[part]
        node[last] = value
    return config_from_dict(TrainConfig, data)


def departures(config: TrainConfig) -> list[str]:
    """``key=value`` for each setting of ``config`` that its protocol fixes to another value (an ablation).

    Under the paper protocol a built-in task's run on the shipped candidate set (not its seed's own) is one.
    """
    fixed = PROTOCOL_SETTINGS[config.protocol]
    flat = flatten(config_to_dict(config))
    out = [f"{k}={flat[k]!r}" for k, v in fixed.items() if flat[k] != v]
    if config.protocol == "paper" and config.task != CANDIDATES_TASK and not config.candidates:
        out.append("candidates='' (the shipped set, not the seed's own)")
    return out


def paper_candidates_path(folder: str | Path, task: str, seed: int) -> Path:
    """Where the paper protocol's candidate set of ``task`` and ``seed`` lives in ``folder``."""
    return Path(folder) / f"{task}_paper_s{seed}.npz"


def paper_candidates(task: str, seed: int, folder: str | Path) -> Path:
    """The seed's own start states of a built-in task under the paper protocol: 50 grasps × 5 IK solutions,
    grasps and IK both drawn with ``seed``, with the authors' count of grasps on the moving part.

    Made once (a few seconds) and kept in ``folder`` (:func:`paper_candidates_path`); every learner of a seed
    then starts from the same 250 states, and the runs record the file's content hash.
    """
    if task not in PAPER_MOVING_GRASPS:
        raise InputError(
            f"the paper protocol's candidate sets are made for {', '.join(PAPER_MOVING_GRASPS)}; task {task!r} "
            "needs its own set (give candidates)"
        )
    path = paper_candidates_path(folder, task, seed)
    if path.is_file():
        return path
    # The grasp pipeline is slow to import, and only runs that make a set need it.
    from grasp_affordance.grasps.generate import CandidateConfig, generate_candidates
    from grasp_affordance.models import get_object

    cfg = CandidateConfig(moving_grasps=PAPER_MOVING_GRASPS[task])  # type: ignore[index]
    # The command that makes the same set again (as ``grasp-affordance candidates`` writes its own).
    command = (
        f"grasp-affordance candidates --object {task} --grasps {cfg.n_grasps} --ik-per-grasp {cfg.ik_per_grasp} "
        f"--pregrasp-offset 0.0 --moving-share 0.0 --moving-grasps {cfg.moving_grasps} --seed {seed} --out {path}"
    )
    made = generate_candidates(get_object(task), cfg, seed, command=command)
    if len(made) != cfg.n_grasps * cfg.ik_per_grasp:
        raise InputError(
            f"the {task} set of seed {seed} came out with {len(made)} starts, not {cfg.n_grasps * cfg.ik_per_grasp} "
            "(too few grasps of one kind were found); try another seed"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    return made.save(path)


def with_paper_candidates(config: TrainConfig, folder: str | Path) -> TrainConfig:
    """``config`` on its seed's own candidate set in ``folder`` when it runs a built-in task under the paper
    protocol without a set of its own; otherwise ``config`` as it is."""
    if config.protocol != "paper" or config.candidates or config.task == CANDIDATES_TASK:
        return config
    return dataclasses.replace(config, candidates=str(paper_candidates(config.task, config.seed, folder)))


__all__ = [
    "PAPER_MOVING_GRASPS",
    "PAPER_SETTINGS",
    "PROTOCOL_SETTINGS",
    "departures",
    "paper_candidates",
    "paper_candidates_path",
    "protocol_config",
    "with_paper_candidates",
]
