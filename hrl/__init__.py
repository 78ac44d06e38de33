"""Hierarchical-RL experiments built on grasp_affordance's learners: the initiation-set accuracy experiments
(Algorithm 1) in MiniGrid FourRooms and Montezuma's Revenge, with a goal-conditioned Rainbow option policy.

Subpackages: ``hrl.fourrooms``, ``hrl.montezuma`` (domains), ``hrl.rainbow`` (the policy), ``hrl.accuracy``
(the experiment, its run directories and Figure 11). ``python -m hrl`` is the command line.
"""

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hrl.accuracy import AccuracyConfig, AccuracyExperiment, run_accuracy
    from hrl.domain import ActFn, OptionDomain, OptionRollout
    from hrl.fourrooms import FourRoomsConfig, FourRoomsDomain
    from hrl.montezuma import MontezumaConfig, StartStates
    from hrl.rainbow import Rainbow, RainbowConfig

_SUBPACKAGES = {
    "hrl.accuracy": ("AccuracyConfig", "AccuracyExperiment", "run_accuracy"),
    "hrl.domain": ("ActFn", "OptionDomain", "OptionRollout"),
    "hrl.fourrooms": ("FourRoomsConfig", "FourRoomsDomain"),
    "hrl.montezuma": ("MontezumaConfig", "StartStates"),
    "hrl.rainbow": ("Rainbow", "RainbowConfig"),
}
"""The package's API by the subpackage that defines it, imported on first use: ``python -m hrl --help`` and
the commands that need no learner do not pay for torch."""
_API = {name: module for module, names in _SUBPACKAGES.items() for name in names}


def __getattr__(name: str) -> object:
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'hrl' has no attribute {name!r}")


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
