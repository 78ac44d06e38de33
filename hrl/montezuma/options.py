"""The five options of the first screen (paper App. A): the two doors, bottom-left, bottom-right, the key."""

from __future__ import annotations

from dataclasses import dataclass

from hrl.montezuma.ram import PlayerState


@dataclass(frozen=True)
class MontezumaOption:
    """An option's subgoal: a place on the first screen, or holding the key."""

    name: str
    """Short name."""
    target: tuple[int, int]
    """``(x, y)`` [RAM units] of the subgoal; for the key, where the goal image is taken (after the jump)."""
    needs_key: bool = False
    """The subgoal is having the key (wherever the player is), not a place."""

    def reached(self, player: PlayerState, tolerance: float) -> bool:
        """True when the player satisfies the subgoal (within ``tolerance`` in x and y for places)."""
        if self.needs_key:
            return player.has_key
        x, y = self.target
        return player.room == 1 and abs(player.x - x) <= tolerance and abs(player.y - y) <= tolerance


OPTIONS: tuple[MontezumaOption, ...] = (
    # The doors block the top floor at x = 24 and x = 130; standing against one is reaching it.
    MontezumaOption("left_door", (24, 235)),
    MontezumaOption("right_door", (130, 235)),
    # The feet of the left and right ladders on the bottom floor.
    MontezumaOption("bottom_left", (21, 148)),
    MontezumaOption("bottom_right", (133, 148)),
    # A jump from the left ledge (x 9..17, y 192) collects the key.
    MontezumaOption("key", (15, 192), needs_key=True),
)
"""The options in the paper's order of mention (doors, bottom-right and bottom-left swapped to left first)."""

__all__ = ["OPTIONS", "MontezumaOption"]
