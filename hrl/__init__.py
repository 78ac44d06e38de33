"""Hierarchical-RL experiments built on grasp_affordance's learners: the initiation-set accuracy experiments
(Algorithm 1) in MiniGrid FourRooms and Montezuma's Revenge, with a goal-conditioned Rainbow option policy.

Subpackages: ``hrl.fourrooms``, ``hrl.montezuma`` (domains), ``hrl.rainbow`` (the policy), ``hrl.accuracy``
(the experiment, its run directories and Figure 11). ``python -m hrl`` is the command line.
"""

from hrl.accuracy import AccuracyConfig, AccuracyExperiment, run_accuracy
from hrl.domain import ActFn, OptionDomain, OptionRollout
from hrl.fourrooms import FourRoomsConfig, FourRoomsDomain
from hrl.montezuma import MontezumaConfig, StartStates
from hrl.rainbow import Rainbow, RainbowConfig

__all__ = [
    "AccuracyConfig",
    "AccuracyExperiment",
    "ActFn",
    "FourRoomsConfig",
    "FourRoomsDomain",
    "MontezumaConfig",
    "OptionDomain",
    "OptionRollout",
    "Rainbow",
    "RainbowConfig",
    "StartStates",
    "run_accuracy",
]
