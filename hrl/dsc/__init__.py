"""Robust deep skill chaining (Section 4.3, Figure 5): a chain of options grown backwards from the goal, each
with a learned initiation set (binary classifier, IVF or weighted classifier), on the Ant Medium Maze."""

from hrl.dsc.chain import SkillChain, near, with_goal
from hrl.dsc.chain_figure import chain_figure_size_in, draw_chain, figure_chain
from hrl.dsc.config import DSC_ENVS, INITIATIONS, DSCConfig, DSCEnvName, GoalSampling, InitiationName
from hrl.dsc.episode import EpisodeResult, Execution, execute, run_episode
from hrl.dsc.option import GLOBAL, Option
from hrl.dsc.regions import free_grid_xy, grid_states, initiation_sizes, region_probabilities
from hrl.dsc.runner import (
    RUNNER,
    SNAPSHOT_DIR,
    DSCExperiment,
    list_snapshots,
    load_config,
    make_task,
    run_dsc,
    run_dsc_job,
    snapshot_file,
)
from hrl.dsc.snapshot import Snapshot
from hrl.dsc.view import record_dsc, strided_episodes
from hrl.dsc.viewed_run import DSCRun, open_dsc_run, option_name, option_rgb

__all__ = [
    "DSC_ENVS",
    "GLOBAL",
    "INITIATIONS",
    "RUNNER",
    "SNAPSHOT_DIR",
    "DSCConfig",
    "DSCEnvName",
    "DSCExperiment",
    "DSCRun",
    "EpisodeResult",
    "Execution",
    "GoalSampling",
    "InitiationName",
    "Option",
    "SkillChain",
    "Snapshot",
    "chain_figure_size_in",
    "draw_chain",
    "execute",
    "figure_chain",
    "free_grid_xy",
    "grid_states",
    "initiation_sizes",
    "list_snapshots",
    "load_config",
    "make_task",
    "near",
    "open_dsc_run",
    "option_name",
    "option_rgb",
    "record_dsc",
    "region_probabilities",
    "run_dsc",
    "run_dsc_job",
    "run_episode",
    "snapshot_file",
    "strided_episodes",
    "with_goal",
]
