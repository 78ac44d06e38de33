"""Runs: the training loop, evaluation, checkpoints and exact resume, run directories, sweeps.

Importing this package loads neither robosuite nor the grasp pipeline (the ``hrl`` runners use it too): the
manipulation runner imports them when it builds an env.
"""

from grasp_affordance.runs.checkpoint import (
    DeferredInterrupt,
    capture_rng,
    checkpoint_path,
    latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    restore_rng,
    save_checkpoint,
)
from grasp_affordance.runs.config import (
    TrainConfig,
    config_from_dict,
    config_to_dict,
    train_grid,
)
from grasp_affordance.runs.evaluation import (
    ActionFunction,
    Episode,
    Evaluation,
    InitiationAgreement,
    StepCallback,
    evaluate,
    run_episode,
)
from grasp_affordance.runs.hooks import EpisodeEvent, EvaluationEvent, HookList, RolloutEvent, TrainHooks
from grasp_affordance.runs.loop import run_episodes
from grasp_affordance.runs.metrics import MetricsTable, Value, format_table
from grasp_affordance.runs.protocol import (
    PAPER_MOVING_GRASPS,
    PAPER_SETTINGS,
    PROTOCOL_SETTINGS,
    departures,
    paper_candidates,
    paper_candidates_path,
    protocol_config,
    with_paper_candidates,
)
from grasp_affordance.runs.provenance import code_version
from grasp_affordance.runs.ranking import (
    RANKING_FILE,
    RankedStart,
    moving_precision,
    rank_starts,
    write_ranking,
)
from grasp_affordance.runs.rundir import (
    CHECKPOINT_DIR,
    CONFIG_FILE,
    EVAL_FILE,
    METRICS_FILE,
    SUMMARY_FILE,
    RunDir,
    find_runs,
    flatten,
)
from grasp_affordance.runs.runner import (
    INPUTS_FILE,
    RUNNER,
    START_CACHE_DIR,
    Trainer,
    TrainResult,
    load_trainer,
    open_run,
    stored_config,
    train,
    train_job,
)
from grasp_affordance.runs.sweep import RunFunction, SweepConfig, SweepJob, SweepOutcome, run_sweep
from grasp_affordance.runs.task_env import load_candidates, make_env, resolve_task

__all__ = [
    "CHECKPOINT_DIR",
    "CONFIG_FILE",
    "EVAL_FILE",
    "INPUTS_FILE",
    "METRICS_FILE",
    "PAPER_MOVING_GRASPS",
    "PAPER_SETTINGS",
    "PROTOCOL_SETTINGS",
    "RANKING_FILE",
    "RUNNER",
    "START_CACHE_DIR",
    "SUMMARY_FILE",
    "ActionFunction",
    "DeferredInterrupt",
    "Episode",
    "EpisodeEvent",
    "Evaluation",
    "EvaluationEvent",
    "HookList",
    "InitiationAgreement",
    "MetricsTable",
    "RankedStart",
    "RolloutEvent",
    "RunDir",
    "RunFunction",
    "StepCallback",
    "SweepConfig",
    "SweepJob",
    "SweepOutcome",
    "TrainConfig",
    "TrainHooks",
    "TrainResult",
    "Trainer",
    "Value",
    "capture_rng",
    "checkpoint_path",
    "code_version",
    "config_from_dict",
    "config_to_dict",
    "departures",
    "evaluate",
    "find_runs",
    "flatten",
    "format_table",
    "latest_checkpoint",
    "list_checkpoints",
    "load_candidates",
    "load_checkpoint",
    "load_trainer",
    "make_env",
    "moving_precision",
    "open_run",
    "paper_candidates",
    "paper_candidates_path",
    "protocol_config",
    "rank_starts",
    "resolve_task",
    "restore_rng",
    "run_episode",
    "run_episodes",
    "run_sweep",
    "save_checkpoint",
    "stored_config",
    "train",
    "train_grid",
    "train_job",
    "with_paper_candidates",
    "write_ranking",
]
