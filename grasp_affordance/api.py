"""The common jobs in one call each, for notebooks and scripts (the command line does the same through ``cli``).

>>> import grasp_affordance as ga
>>> cs = ga.candidates_for("lever", out="runs/candidates/lever.npz")       # 50 grasps x 5 IK solutions
>>> result = ga.train(ga.TrainConfig(task="lever", episodes=100), "runs/lever")
>>> ga.rank_run("runs/lever")[:5]                                          # the most promising starts
>>> ga.evaluate_run("runs/lever", every_start=True).true_size   # fraction of starts that succeed

The package reaches this module only when one of these names is used, so ``import grasp_affordance`` stays
instant; each function imports the layers it needs when called.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from grasp_affordance.runs.config import TrainConfig

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.models.scene_object import SceneObject
    from grasp_affordance.runs import Evaluation, RankedStart, TrainResult


def train(
    config: TrainConfig, out: str | os.PathLike[str], resume: bool = False, progress: bool = True
) -> TrainResult:
    """Train ``config`` into the run directory ``out`` (or continue it with ``resume``)."""
    from grasp_affordance.runs import train as run

    return run(config, Path(out), resume=resume, progress=progress)


def candidates_for(
    obj: str | SceneObject,
    n_grasps: int = 50,
    ik_per_grasp: int = 5,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
) -> CandidateSet:
    """The candidate set of ``obj`` (a built-in object's name, ``"door"``, ``"lever"``, ``"slide"``, or a scene
    object such as ``MeshObject`` / ``MJCFObject``), saved to ``out`` when given."""
    from grasp_affordance.grasps.generate import CandidateConfig, generate_candidates
    from grasp_affordance.models import get_object

    scene_object = get_object(obj) if isinstance(obj, str) else obj
    cfg = CandidateConfig(n_grasps=n_grasps, ik_per_grasp=ik_per_grasp)
    cs = generate_candidates(scene_object, cfg, seed)
    if out is not None:
        cs.save(Path(out))
    return cs


def rank_run(path: str | os.PathLike[str]) -> list[RankedStart]:
    """A run's start states, most promising first (its learner's probability at its newest checkpoint)."""
    from grasp_affordance.runs import load_trainer, rank_starts

    trainer = load_trainer(Path(path))
    try:
        states = trainer.start_observations
        scores = trainer.learner.scores(states, starts=trainer.starts)
        return rank_starts(trainer.learner.probability(states), scores, trainer.candidates)
    finally:
        trainer.close()


def evaluate_run(path: str | os.PathLike[str], every_start: bool = False) -> Evaluation:
    """Appendix D's evaluation of a run now: on its evaluation starts, or with ``every_start`` on all of them."""
    import numpy as np

    from grasp_affordance.runs import load_trainer

    trainer = load_trainer(Path(path))
    try:
        return trainer.evaluate(np.arange(len(trainer.candidates)) if every_start else None)
    finally:
        trainer.close()


__all__ = ["TrainConfig", "candidates_for", "evaluate_run", "rank_run", "train"]
