"""Runs: the training loop, evaluation, checkpoints and exact resume, run directories, sweeps."""

from grasp_affordance.runs.checkpoint import (
    capture_rng,
    checkpoint_path,
    latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    restore_rng,
    save_checkpoint,
)
from grasp_affordance.runs.hooks import EpisodeEvent, EvaluationEvent, HookList, RolloutEvent, TrainHooks
from grasp_affordance.runs.metrics import MetricsTable, format_table
from grasp_affordance.runs.ranking import (
    RANKING_FILE,
    RankedStart,
    moving_precision,
    rank_starts,
    write_ranking,
)
from grasp_affordance.runs.rundir import RunDir, find_runs, flatten
from grasp_affordance.runs.sweep import RunFunction, SweepConfig, SweepJob, SweepOutcome, run_sweep

__all__ = [
    "RANKING_FILE",
    "EpisodeEvent",
    "EvaluationEvent",
    "HookList",
    "MetricsTable",
    "RankedStart",
    "RolloutEvent",
    "RunDir",
    "RunFunction",
    "SweepConfig",
    "SweepJob",
    "SweepOutcome",
    "TrainHooks",
    "capture_rng",
    "checkpoint_path",
    "find_runs",
    "flatten",
    "format_table",
    "latest_checkpoint",
    "list_checkpoints",
    "load_checkpoint",
    "moving_precision",
    "rank_starts",
    "restore_rng",
    "run_sweep",
    "save_checkpoint",
    "write_ranking",
]
