"""What Montezuma's Revenge keeps in its 128 bytes of RAM (indices into ``ALEInterface.getRAM()``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PLAYER_X = 42
"""Player x (address 0xAA); the first screen spans about 1..157."""
PLAYER_Y = 43
"""Player y (0xAB); larger is higher: 235 top floor, 192 the ledges, 148 the bottom floor."""
ROOM = 3
"""Room number (0x83); the first screen is room 1."""
SKULL_X = 47
"""x of the rolling skull on the bottom floor of the first screen (0xAF)."""
STATUS = 30
"""Player status (0x9E): 0x00 standing, 0x2A running, 0x3E on a ladder, 0xA5 mid-air, others dying."""
RESPAWN = 55
"""Respawn timer (0xB7), positive while the player respawns."""
LIVES = 58
"""Lives left (0xBA)."""
INVENTORY = 65
"""Inventory bits (0xC1); the key sets ``KEY_BIT``."""
JUMPING = 86
"""0xFF unless the player is jumping (0xD6)."""
FALLING = 88
"""Non-zero while the player falls (0xD8)."""
KEY_BIT = 0b0000_0010
"""Inventory bit of the first screen's key."""
STANDING = 0x00
"""``STATUS`` of a player standing still."""
NOT_JUMPING = 0xFF
"""``JUMPING`` when the player is not jumping."""


@dataclass(frozen=True)
class PlayerState:
    """The few RAM facts the options and start states depend on."""

    x: int
    """Player x [RAM units]."""
    y: int
    """Player y [RAM units], larger is higher."""
    room: int
    """Room number."""
    lives: int
    """Lives left."""
    has_key: bool
    """True once the key is in the inventory."""
    skull_x: int
    """x of the skull [RAM units]."""
    standing: bool
    """On the ground and still: not jumping, not falling, not respawning, status standing."""

    @classmethod
    def from_ram(cls, ram: NDArray[np.uint8]) -> PlayerState:
        """Read the player's state from a RAM dump ``(128,)``."""
        r = [int(v) for v in ram]
        standing = r[STATUS] == STANDING and r[JUMPING] == NOT_JUMPING and r[FALLING] == 0 and r[RESPAWN] == 0
        return cls(
            x=r[PLAYER_X],
            y=r[PLAYER_Y],
            room=r[ROOM],
            lives=r[LIVES],
            has_key=bool(r[INVENTORY] & KEY_BIT),
            skull_x=r[SKULL_X],
            standing=standing,
        )


__all__ = [
    "FALLING",
    "INVENTORY",
    "JUMPING",
    "KEY_BIT",
    "LIVES",
    "NOT_JUMPING",
    "PLAYER_X",
    "PLAYER_Y",
    "RESPAWN",
    "ROOM",
    "SKULL_X",
    "STANDING",
    "STATUS",
    "PlayerState",
]
