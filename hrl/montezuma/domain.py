"""Montezuma's Revenge's first screen as an :class:`~hrl.domain.OptionDomain`.

A start is an ALE state from the start-state file, restored with its stored 4-frame stack as ``s_0``. Pixel
observations are the stack ``(4, 84, 84)`` and goals one frame; symbolic ones are read from the RAM. A rollout
stops on success, after ``H`` agent steps, at game over, or (if configured) when a life is lost.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hrl.domain import ActFn, OptionRollout, check_pairs
from hrl.montezuma.config import MontezumaConfig
from hrl.montezuma.emulator import FRAME_SIZE, FRAME_STACK, N_ACTIONS, Emulator
from hrl.montezuma.options import OPTIONS
from hrl.montezuma.ram import PlayerState
from hrl.montezuma.starts import DEFAULT_FILE, StartStates

EMULATORS = 16
"""ALE instances stepped in lock-step (more pairs are run in rounds)."""
X_SCALE, Y_SCALE = 160.0, 256.0
"""Symbolic positions are divided by these [RAM units]."""


def symbolic_state(p: PlayerState) -> NDArray[np.float32]:
    """``(x, y, has_key, skull_x, lives / 5)`` normalised, ``(5,)``."""
    return np.array(
        [p.x / X_SCALE, p.y / Y_SCALE, float(p.has_key), p.skull_x / X_SCALE, p.lives / 5.0], np.float32
    )


def symbolic_goal(x: float, y: float, has_key: bool) -> NDArray[np.float32]:
    """``(x, y, has_key)`` normalised, ``(3,)``."""
    return np.array([x / X_SCALE, y / Y_SCALE, float(has_key)], np.float32)


class MontezumaDomain:
    """The first screen: start states from the file, the five options, batched rollouts on several emulators."""

    name = "montezuma"
    n_actions = N_ACTIONS
    option_names = tuple(o.name for o in OPTIONS)
    n_options = len(OPTIONS)

    def __init__(
        self, cfg: MontezumaConfig | None = None, seed: int = 0, starts: StartStates | None = None
    ) -> None:
        self.cfg = cfg or MontezumaConfig()
        self.starts = starts or StartStates.load(self.cfg.starts_file or DEFAULT_FILE)
        total = len(self.starts)
        keep = total if self.cfg.max_starts is None else min(self.cfg.max_starts, total)
        self.indices = np.unique(np.linspace(0, total - 1, keep).round().astype(np.int64))
        """Rows of the start-state file in use (evenly spread over the screen's floors), ``(n_starts,)``."""
        self.n = len(self.indices)
        self.horizon = self.cfg.horizon
        self.seed = seed
        self._emulators: list[Emulator] = []
        if self.cfg.obs == "pixels":
            self.state_shape: tuple[int, ...] = (FRAME_STACK, FRAME_SIZE, FRAME_SIZE)
            self.goal_shape: tuple[int, ...] = (1, FRAME_SIZE, FRAME_SIZE)
            self.state_dtype: type[np.generic] = np.uint8
        else:
            self.state_shape, self.goal_shape, self.state_dtype = (5,), (3,), np.float32
        self._start_players = [self._restore(self._emulator(0), i) for i in range(self.n)]

    @property
    def n_starts(self) -> int:
        return self.n

    def _emulator(self, k: int) -> Emulator:
        while len(self._emulators) <= k:
            self._emulators.append(Emulator(self.seed + len(self._emulators)))
        return self._emulators[k]

    def _restore(self, emu: Emulator, start: int) -> PlayerState:
        row = int(self.indices[start])
        emu.restore(self.starts.state(row), self.starts.frames[row])
        return emu.player()

    def _observe(self, emu: Emulator, p: PlayerState) -> NDArray[Any]:
        return emu.frames.copy() if self.cfg.obs == "pixels" else symbolic_state(p)

    def _achieved(self, emu: Emulator, p: PlayerState) -> NDArray[Any]:
        return emu.frames[-1:].copy() if self.cfg.obs == "pixels" else symbolic_goal(p.x, p.y, p.has_key)

    def start_states(self) -> NDArray[Any]:
        if self.cfg.obs == "pixels":
            return self.starts.frames[self.indices].copy()
        return np.stack([symbolic_state(p) for p in self._start_players])

    def start_positions(self) -> NDArray[np.float64]:
        return self.starts.positions[self.indices].astype(np.float64)

    def option_goals(self) -> NDArray[Any]:
        if self.cfg.obs == "pixels":
            return self.starts.goal_frames[:, None].copy()
        rows = [
            symbolic_goal(float(pos[0]), float(pos[1]), o.needs_key)
            for o, pos in zip(OPTIONS, self.starts.goal_positions, strict=True)
        ]
        return np.stack(rows)

    def start_satisfies(self) -> NDArray[np.bool_]:
        tol = self.cfg.tolerance
        return np.array(
            [[o.reached(p, tol) for o in OPTIONS] for p in self._start_players], dtype=bool
        ).reshape(self.n, self.n_options)

    def her_successes(self, rollout: OptionRollout) -> NDArray[np.bool_]:
        d = np.abs(rollout.positions[1:] - rollout.positions[-1])
        return np.all(d <= self.cfg.tolerance, axis=1)

    def rollout(
        self, starts: NDArray[np.int64], options: NDArray[np.int64], act: ActFn, rng: np.random.Generator
    ) -> list[OptionRollout]:
        """Run the pairs in rounds of ``EMULATORS``; the emulator is deterministic, ``rng`` is not used."""
        starts, options = check_pairs(starts, options, self.n, self.n_options)
        out: list[OptionRollout] = []
        for lo in range(0, len(starts), EMULATORS):
            out += self._round(starts[lo : lo + EMULATORS], options[lo : lo + EMULATORS], act)
        return out

    def _round(
        self, starts: NDArray[np.int64], options: NDArray[np.int64], act: ActFn
    ) -> list[OptionRollout]:
        n = len(starts)
        emus = [self._emulator(k) for k in range(n)]
        players = [self._restore(e, int(s)) for e, s in zip(emus, starts, strict=True)]
        goals = self.option_goals()[options]
        tol = self.cfg.tolerance
        states = [[self._observe(e, p)] for e, p in zip(emus, players, strict=True)]
        achieved = [[self._achieved(e, p)] for e, p in zip(emus, players, strict=True)]
        positions = [[(p.x, p.y)] for p in players]
        actions: list[list[int]] = [[] for _ in range(n)]
        reached: list[list[bool]] = [[] for _ in range(n)]
        ended: list[list[bool]] = [[] for _ in range(n)]
        active = list(range(n))
        for _ in range(self.horizon):
            if not active:
                break
            a = act(np.stack([states[i][-1] for i in active]), goals[active])
            still = []
            for i, ai in zip(active, a, strict=True):
                e = emus[i]
                e.step(int(ai))
                p = e.player()
                hit = OPTIONS[options[i]].reached(p, tol)
                died = e.ale.game_over() or (self.cfg.end_on_life_loss and p.lives < players[i].lives)
                actions[i].append(int(ai))
                reached[i].append(hit)
                ended[i].append(died and not hit)
                states[i].append(self._observe(e, p))
                achieved[i].append(self._achieved(e, p))
                positions[i].append((p.x, p.y))
                if not (hit or died):
                    still.append(i)
            active = still
        return [
            OptionRollout(
                start_index=int(starts[i]),
                option=int(options[i]),
                states=np.stack(states[i]),
                actions=np.array(actions[i], dtype=np.int64),
                reached=np.array(reached[i], dtype=bool),
                ended=np.array(ended[i], dtype=bool),
                achieved=np.stack(achieved[i]),
                positions=np.array(positions[i], dtype=np.float64),
            )
            for i in range(n)
        ]


__all__ = ["EMULATORS", "MontezumaDomain", "symbolic_goal", "symbolic_state"]
