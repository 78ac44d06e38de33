"""Montezuma's Revenge's first screen for the initiation-set accuracy experiment."""

from hrl.montezuma.config import MONTEZUMA_OBS, MontezumaConfig, MontezumaObs
from hrl.montezuma.options import OPTIONS, MontezumaOption
from hrl.montezuma.ram import PlayerState
from hrl.montezuma.starts import DEFAULT_FILE, FORMAT_VERSION, REBUILD_COMMAND, StartStates, generate_starts

__all__ = [
    "DEFAULT_FILE",
    "FORMAT_VERSION",
    "MONTEZUMA_OBS",
    "OPTIONS",
    "REBUILD_COMMAND",
    "MontezumaConfig",
    "MontezumaObs",
    "MontezumaOption",
    "PlayerState",
    "StartStates",
    "generate_starts",
]
