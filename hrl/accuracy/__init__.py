"""Algorithm 1 (App. C.1): accuracy and true size of learned initiation sets, as run directories."""

from hrl.accuracy.config import (
    DEFAULT_ROLLOUT_BATCH,
    ENVS,
    AccuracyConfig,
    EnvName,
    default_optimism,
    encoders_for,
    paper_initiation,
)
from hrl.accuracy.experiment import AccuracyExperiment, OptionPolicy, SweepProgress, make_domain
from hrl.accuracy.initiation import METHODS, OPTIMISMS, Method, Optimism, OptionInitiationSets
from hrl.accuracy.memory import GIB, MemoryPlan, budgeted, plan_memory
from hrl.accuracy.relabel import hindsight_trajectory, option_trajectory, stack_goal
from hrl.accuracy.runner import (
    RUNNER,
    SNAPSHOT_DIR,
    SweepBar,
    list_snapshots,
    load_config,
    max_rss_gib,
    run_accuracy,
    run_accuracy_job,
    snapshot_path,
)

__all__ = [
    "DEFAULT_ROLLOUT_BATCH",
    "ENVS",
    "GIB",
    "METHODS",
    "OPTIMISMS",
    "RUNNER",
    "SNAPSHOT_DIR",
    "AccuracyConfig",
    "AccuracyExperiment",
    "EnvName",
    "MemoryPlan",
    "Method",
    "Optimism",
    "OptionInitiationSets",
    "OptionPolicy",
    "SweepBar",
    "SweepProgress",
    "budgeted",
    "default_optimism",
    "encoders_for",
    "hindsight_trajectory",
    "list_snapshots",
    "load_config",
    "make_domain",
    "max_rss_gib",
    "option_trajectory",
    "paper_initiation",
    "plan_memory",
    "run_accuracy",
    "run_accuracy_job",
    "snapshot_path",
    "stack_goal",
]
