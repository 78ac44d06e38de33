"""Settings of the Montezuma's Revenge domain (kept apart from the emulator code, so configs load without ALE)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from grasp_affordance.errors import InputError

MontezumaObs = Literal["pixels", "symbolic"]
MONTEZUMA_OBS: tuple[MontezumaObs, ...] = ("pixels", "symbolic")


@dataclass(frozen=True)
class MontezumaConfig:
    """The first screen of Montezuma's Revenge with five options (paper Sec. 4.1 / App. A)."""

    obs: MontezumaObs = "pixels"
    """``pixels``: 4 stacked 84×84 grayscale frames (the paper); ``symbolic``: player position, key and
    skull read from the RAM (fast; for CPU checks)."""
    starts_file: str = ""
    """Start-state file (``.npz``); empty for the shipped ``hrl/data/montezuma_starts.npz``."""
    max_starts: int | None = None
    """Use only this many start states, evenly spaced through the file (``None``: all); for short runs."""
    horizon: int = 200
    """Option horizon ``H`` [agent steps of 4 frames] (Table 1)."""
    tolerance: float = 4.0
    """A position subgoal holds when the player is within this many RAM units of it in x and in y (the
    authors' code demanded exact equality, which depends on where the 4-frame steps happen to land)."""
    end_on_life_loss: bool = False
    """End a rollout (as a failure) when a life is lost. Off by default, as the authors' code: the player
    respawns and the option runs on; the paper does not say."""

    def __post_init__(self) -> None:
        if self.obs not in MONTEZUMA_OBS:
            raise InputError(f"obs {self.obs!r} unknown; valid: {', '.join(MONTEZUMA_OBS)}")
        if self.horizon < 1:
            raise InputError(f"horizon must be >= 1, got {self.horizon}")
        if self.max_starts is not None and self.max_starts < 1:
            raise InputError(f"max_starts must be None or >= 1, got {self.max_starts}")
        if not self.tolerance >= 0:
            raise InputError(f"tolerance must be >= 0, got {self.tolerance}")


__all__ = ["MONTEZUMA_OBS", "MontezumaConfig", "MontezumaObs"]
