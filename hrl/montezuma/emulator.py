"""The Atari emulator with the standard preprocessing: frame skip 4, max over the last two frames, grayscale,
84×84 (area interpolation), a stack of the last 4 frames; no sticky actions, all 18 actions.

The ALE is driven directly (not through gymnasium's wrappers) so that states can be cloned and restored
without a wrapper's hidden frame buffers getting out of step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from hrl.montezuma.ram import PLAYER_X, PLAYER_Y, PlayerState

FRAME_SKIP = 4
"""Emulator frames per agent step."""
FRAME_STACK = 4
"""Frames in an observation."""
FRAME_SIZE = 84
"""Side of a preprocessed frame [pixels]."""
N_ACTIONS = 18
"""Atari's full action set."""
NOOP, FIRE = 0, 1


def downsample(screen: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """A ``(210, 160)`` grayscale screen as ``(84, 84)`` with area interpolation (as Dopamine/gymnasium do)."""
    import cv2

    return np.asarray(
        cv2.resize(screen, (FRAME_SIZE, FRAME_SIZE), interpolation=cv2.INTER_AREA), dtype=np.uint8
    )


class Emulator:
    """One ALE instance of Montezuma's Revenge with agent-level steps and a 4-frame stack."""

    def __init__(self, seed: int = 0) -> None:
        from ale_py import ALEInterface, LoggerMode, roms

        ALEInterface.setLoggerMode(LoggerMode.Error)
        self.ale = ALEInterface()
        self.ale.setInt("random_seed", int(seed))
        self.ale.setFloat("repeat_action_probability", 0.0)
        rom = roms.get_rom_path("montezuma_revenge")
        if rom is None:
            raise InputError("ale-py ships no Montezuma's Revenge ROM here; install ale-py >= 0.9")
        self.ale.loadROM(rom)
        self.actions = self.ale.getLegalActionSet()
        if len(self.actions) != N_ACTIONS:
            raise InputError(f"expected Atari's {N_ACTIONS} actions, the ROM offers {len(self.actions)}")
        self.frames = np.zeros((FRAME_STACK, FRAME_SIZE, FRAME_SIZE), dtype=np.uint8)
        """The observation: the last 4 preprocessed frames, oldest first."""

    def player(self) -> PlayerState:
        """The player's state from the RAM now."""
        return PlayerState.from_ram(self.ale.getRAM())

    def step(self, action: int) -> float:
        """One agent step (4 frames, max-pooled last two); updates ``frames``; returns the summed reward."""
        reward = 0.0
        before = self.ale.getScreenGrayscale()
        for i in range(FRAME_SKIP):
            reward += self.ale.act(self.actions[action])
            if i == FRAME_SKIP - 2:
                before = self.ale.getScreenGrayscale()
            if self.ale.game_over():
                break
        last = self.ale.getScreenGrayscale()
        self.frames = np.concatenate([self.frames[1:], downsample(np.maximum(before, last))[None]])
        return reward

    def fill_stack(self) -> None:
        """Replace the stack with ``FRAME_STACK`` fresh NOOP steps (after a reset or a teleport)."""
        for _ in range(FRAME_STACK):
            self.step(NOOP)

    def clone(self) -> bytes:
        """The emulator state, serialised."""
        return bytes(self.ale.cloneState().serialize())

    def restore(self, state: bytes, frames: NDArray[np.uint8]) -> None:
        """Restore a serialised state and its frame stack ``(4, 84, 84)``."""
        from ale_py import ALEState

        self.ale.restoreState(ALEState(state))
        self.frames = np.array(frames, dtype=np.uint8)

    def teleport(self, x: int, y: int) -> None:
        """Write the player's position into the RAM (the game then carries on from there)."""
        self.ale.setRAM(PLAYER_X, int(x))
        self.ale.setRAM(PLAYER_Y, int(y))


__all__ = ["FIRE", "FRAME_SIZE", "FRAME_SKIP", "FRAME_STACK", "NOOP", "N_ACTIONS", "Emulator", "downsample"]
