"""The project's own Montezuma start states: made by RAM teleporting and ALE state cloning, stored versioned.

Paper (App. A): start states scattered over the first screen where the player is on the ground (not jumping or
falling), not too close to the skull, and without the key. ``generate_starts`` teleports the player (RAM x, y)
from the settled initial state to a grid of floor and ledge cells, lets the game run a few NOOP steps, and keeps
the cells where the player stands still at the same place, alive, keyless and at least ``SKULL_MARGIN`` from
the skull. It also takes each option's goal image. The ladders are left out (not "on the ground").
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.paths import NPZ_READ_ERRORS, existing_file
from hrl.montezuma.emulator import FIRE, FRAME_SIZE, FRAME_STACK, NOOP, Emulator
from hrl.montezuma.options import OPTIONS

FORMAT_VERSION = 1
"""Bumped when the file's fields change meaning."""
REBUILD_COMMAND = "python -m hrl montezuma-starts --out hrl/data/montezuma_starts.npz"
"""How the shipped file is rebuilt."""
DEFAULT_FILE = Path(__file__).resolve().parents[1] / "data" / "montezuma_starts.npz"
"""The shipped start-state file."""
FLOORS: tuple[tuple[int, tuple[tuple[int, int], ...]], ...] = (
    (235, ((9, 53), (65, 85), (101, 145))),  # top floor: left part, start platform, right part
    (192, ((9, 33), (121, 145))),  # the left and right ledges
    (148, ((9, 53), (85, 145))),  # bottom floor, either side of the middle pit
)
"""``(y, ((x_lo, x_hi), ...))`` of the walkable stretches tried [RAM units]."""
SKULL_MARGIN = 20
"""Bottom-floor starts keep at least this x distance from the skull [RAM units]."""
SETTLE_STEPS = 8
"""NOOP agent steps a teleported player must stand still for to be kept."""

_ARRAYS = ("states", "state_lengths", "frames", "positions", "skull_x", "goal_frames", "goal_positions")
"""The array fields of :class:`StartStates`, in the file's order."""
_BYTES = ("states", "frames", "goal_frames")
"""Those of them that are uint8; the others are read as int64."""


@dataclass(frozen=True)
class StartStates:
    """Start states of the first screen and the options' goal images."""

    states: NDArray[np.uint8]
    """Serialised ALE states, zero-padded rows ``(N, L)``."""
    state_lengths: NDArray[np.int64]
    """Bytes of each serialised state, ``(N,)``."""
    frames: NDArray[np.uint8]
    """The 4-frame observation at each start, ``(N, 4, 84, 84)``."""
    positions: NDArray[np.int64]
    """Player ``(x, y)`` at each start [RAM units], ``(N, 2)``."""
    skull_x: NDArray[np.int64]
    """Skull x at each start, ``(N,)``."""
    goal_frames: NDArray[np.uint8]
    """One goal image per option (the player at the subgoal), ``(n_options, 84, 84)``."""
    goal_positions: NDArray[np.int64]
    """Player ``(x, y)`` in each goal image, ``(n_options, 2)``."""
    command: str = REBUILD_COMMAND
    """The command that rebuilds the file."""

    def __post_init__(self) -> None:
        n = len(self.states)
        for name in _BYTES:
            if getattr(self, name).dtype != np.uint8:
                raise InputError(f"{name} must be uint8, got {getattr(self, name).dtype}")
        if self.states.ndim != 2 or n == 0:
            raise InputError(f"states must be a non-empty (N, L) array, got shape {self.states.shape}")
        if self.frames.shape != (n, FRAME_STACK, FRAME_SIZE, FRAME_SIZE):
            raise InputError(
                f"frames must be ({n}, {FRAME_STACK}, {FRAME_SIZE}, {FRAME_SIZE}), got {self.frames.shape}"
            )
        if self.positions.shape != (n, 2) or self.state_lengths.shape != (n,) or self.skull_x.shape != (n,):
            raise InputError("positions (N, 2), state_lengths (N,) and skull_x (N,) must match the states")
        if np.any(self.state_lengths < 1) or np.any(self.state_lengths > self.states.shape[1]):
            raise InputError(f"state_lengths must lie in 1..{self.states.shape[1]} (the row width)")
        k = len(OPTIONS)
        if self.goal_frames.shape != (k, FRAME_SIZE, FRAME_SIZE) or self.goal_positions.shape != (k, 2):
            raise InputError(f"need one goal frame and position per option ({k})")

    def __len__(self) -> int:
        return len(self.states)

    def state(self, i: int) -> bytes:
        """The serialised ALE state of start ``i``."""
        return bytes(self.states[i, : self.state_lengths[i]])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the file atomically (``.npz``)."""
        target = Path(path)
        with atomic_path(target) as tmp, open(tmp, "wb") as f:
            members = {"format_version": np.array(FORMAT_VERSION), "command": np.array(self.command)}
            members.update((name, getattr(self, name)) for name in _ARRAYS)
            np.savez_compressed(f, allow_pickle=False, **members)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str] = DEFAULT_FILE) -> StartStates:
        """Read a file written by :meth:`save`; ``InputError`` when it is missing or of another version."""
        p = existing_file(path, "Montezuma start-state file")
        try:
            with np.load(p, allow_pickle=False) as data:
                version = int(data["format_version"])
                if version != FORMAT_VERSION:
                    raise InputError(
                        f"{str(p)!r} has start-state format {version}, expected {FORMAT_VERSION}; rebuild: {REBUILD_COMMAND}"
                    )
                arrays = {
                    name: data[name] if name in _BYTES else data[name].astype(np.int64) for name in _ARRAYS
                }
                return cls(**arrays, command=str(data["command"]))
        except NPZ_READ_ERRORS as exc:
            raise InputError(f"{str(p)!r} is not a Montezuma start-state file ({exc})") from None


def _settled(emu: Emulator) -> tuple[bytes, NDArray[np.uint8]]:
    while not emu.player().standing:
        emu.step(NOOP)
    emu.fill_stack()
    return emu.clone(), emu.frames.copy()


def _holds(emu: Emulator, x: int, y: int, lives: int) -> bool:
    p = emu.player()
    return (
        p.standing and abs(p.x - x) <= 1 and p.y == y and p.lives == lives and not p.has_key and p.room == 1
    )


def generate_starts(x_step: int = 2, max_starts: int = 100, seed: int = 0) -> StartStates:
    """Teleport-and-check every ``x_step``-th cell of ``FLOORS``; keep at most ``max_starts`` (evenly spaced)."""
    if x_step < 1 or max_starts < 1:
        raise InputError(f"x_step and max_starts must be >= 1, got {x_step}, {max_starts}")
    emu = Emulator(seed)
    base, base_frames = _settled(emu)
    lives = emu.player().lives
    kept: list[tuple[bytes, NDArray[np.uint8], tuple[int, int], int]] = []
    for y, stretches in FLOORS:
        for lo, hi in stretches:
            for x in range(lo, hi + 1, x_step):
                emu.restore(base, base_frames)
                emu.teleport(x, y)
                emu.fill_stack()
                p = emu.player()
                if not _holds(emu, x, y, lives) or (y == 148 and abs(p.x - p.skull_x) < SKULL_MARGIN):
                    continue
                state, frames = emu.clone(), emu.frames.copy()
                for _ in range(SETTLE_STEPS):
                    emu.step(NOOP)
                if _holds(emu, p.x, y, lives):
                    kept.append((state, frames, (p.x, p.y), p.skull_x))
    if not kept:
        raise InputError("no teleport produced a standing player; the ROM or ALE version may differ")
    pick = np.unique(np.linspace(0, len(kept) - 1, min(max_starts, len(kept))).round().astype(int))
    blobs, stacks, positions, skulls = zip(*(kept[i] for i in pick), strict=True)
    states = np.zeros((len(blobs), max(len(b) for b in blobs)), dtype=np.uint8)
    for i, blob in enumerate(blobs):
        states[i, : len(blob)] = np.frombuffer(blob, dtype=np.uint8)
    goal_frames, goal_positions = [], []
    for option in OPTIONS:
        emu.restore(base, base_frames)
        emu.teleport(*option.target)
        emu.fill_stack()
        if option.needs_key:
            for _ in range(20):
                emu.step(FIRE)
                if emu.player().has_key:
                    break
            if not emu.player().has_key:
                raise InputError(f"the jump at {option.target} did not collect the key")
            emu.fill_stack()
        p = emu.player()
        goal_frames.append(emu.frames[-1].copy())
        goal_positions.append((p.x, p.y))
    return StartStates(
        states=states,
        state_lengths=np.array([len(b) for b in blobs], dtype=np.int64),
        frames=np.stack(stacks),
        positions=np.array(positions, dtype=np.int64),
        skull_x=np.array(skulls, dtype=np.int64),
        goal_frames=np.stack(goal_frames),
        goal_positions=np.array(goal_positions, dtype=np.int64),
    )


__all__ = ["DEFAULT_FILE", "FLOORS", "FORMAT_VERSION", "REBUILD_COMMAND", "StartStates", "generate_starts"]
