"""Checkpoints: everything a runner needs to continue exactly, one ``torch.save`` file per checkpoint.

A checkpoint is a plain dict (networks, optimisers, replay buffers, learner state, counters, RNG states)
written atomically to ``checkpoints/ckpt_<episode>.pt``. Older ones are removed only after the new one is on
disk, so a crash at any moment leaves at least one complete checkpoint. A run directory may come from someone
else, so checkpoints are loaded with torch's ``weights_only`` unpickler: containers, numbers, strings, tensors,
and numpy arrays and scalars of plain dtypes (``SAFE_NUMPY``), nothing that could run code; a file holding
any other object is refused. ``DeferredInterrupt`` lets Ctrl-C wait for a consistent moment to take one.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import random
import re
import signal
import sys
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import torch
from numpy._core.multiarray import _reconstruct  # type: ignore[attr-defined]
from numpy._core.multiarray import scalar as _scalar  # type: ignore[attr-defined]

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError

_NAME = re.compile(r"^ckpt_(\d+)\.pt$")

SAFE_NUMPY: tuple[Any, ...] = (
    _reconstruct,
    _scalar,
    np.ndarray,
    np.dtype,
    *(
        type(np.dtype(t))
        for t in (np.bool_, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64)
    ),
    *(type(np.dtype(t)) for t in (np.float16, np.float32, np.float64, np.str_)),
)
"""What a checkpoint may hold besides torch's own safe types: numpy arrays and scalars of plain dtypes (an
object array's items would need other globals, and are refused)."""


def checkpoint_path(directory: str | os.PathLike[str], episode: int) -> Path:
    """Where the checkpoint taken after ``episode`` episodes lives."""
    return Path(directory) / f"ckpt_{episode:07d}.pt"


def list_checkpoints(directory: str | os.PathLike[str]) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every checkpoint in ``directory``, oldest first."""
    return sorted(
        (int(m.group(1)), p) for p in Path(directory).glob("ckpt_*.pt") if (m := _NAME.match(p.name))
    )


def latest_checkpoint(directory: str | os.PathLike[str]) -> tuple[int, Path] | None:
    """The newest checkpoint, or ``None`` when there is none."""
    found = list_checkpoints(directory)
    return found[-1] if found else None


ARRAY_TAG = "__ndarray__"
"""Key of the one-entry dict that stands in for a converted array."""
MIN_BYTES = 1 << 16
"""Smaller arrays are left to pickle: converting them saves nothing worth a storage record."""
_TORCH_DTYPES = frozenset(
    np.dtype(t) for t in (np.bool_, np.uint8, np.int8, np.int16, np.int32, np.int64, np.float32, np.float64)
)


def to_checkpoint(state: Any) -> Any:
    """``state`` with every large numpy array (in nested dicts, lists and tuples) wrapped as a shared tensor."""
    if isinstance(state, np.ndarray):
        if state.nbytes < MIN_BYTES or state.dtype not in _TORCH_DTYPES or any(s < 0 for s in state.strides):
            return state
        return {ARRAY_TAG: torch.from_numpy(state)}
    if isinstance(state, dict):
        return {k: to_checkpoint(v) for k, v in state.items()}
    if type(state) in (list, tuple):
        return type(state)(to_checkpoint(v) for v in state)
    return state


def from_checkpoint(state: Any) -> Any:
    """Undo :func:`to_checkpoint`: tagged tensors become numpy arrays again (sharing their memory)."""
    if isinstance(state, dict):
        if len(state) == 1 and ARRAY_TAG in state:
            return state[ARRAY_TAG].numpy()
        return {k: from_checkpoint(v) for k, v in state.items()}
    if type(state) in (list, tuple):
        return type(state)(from_checkpoint(v) for v in state)
    return state


def save_checkpoint(
    directory: str | os.PathLike[str], episode: int, state: Mapping[str, Any], keep: int = 1
) -> Path:
    """Write ``state`` as the checkpoint after ``episode`` episodes; keep the newest ``keep`` checkpoints.

    Large numpy arrays (replay buffers) are written as tensors: ``torch.save`` pickles numpy arrays through
    several in-memory copies, while tensor storages go to the file straight from memory. Measured on a pixel
    Montezuma run, saving peaked at 5.1× the stored experience above the live process with plain arrays and
    at 1.0× with converted ones. ``load_checkpoint`` turns them back into numpy arrays.
    """
    if keep < 1:
        raise InputError(f"keep must be at least 1 checkpoint, got {keep}")
    target = checkpoint_path(directory, episode)
    with atomic_path(target) as tmp:
        torch.save(to_checkpoint(dict(state, episode=episode)), tmp)
    for _, old in list_checkpoints(directory)[:-keep]:
        old.unlink(missing_ok=True)
    return target


def load_checkpoint(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a checkpoint written by ``save_checkpoint``."""
    p = Path(path)
    try:
        with torch.serialization.safe_globals(list(SAFE_NUMPY)):
            state = torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        if any(sign in str(exc) for sign in ("Unsupported global", "Can only build")):
            raise InputError(
                f"{str(p)!r} holds pickled objects other than tensors, numpy arrays and plain values; such a "
                "file could run code when loaded, so it is refused (grasp-affordance never writes them)"
            ) from None
        raise InputError(
            f"{str(p)!r} is not a readable checkpoint (it is corrupt or not a torch file)"
        ) from None
    except (OSError, RuntimeError, EOFError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{str(p)!r} is not a readable checkpoint ({first})") from None
    if not isinstance(state, dict) or "episode" not in state:
        raise InputError(f"{str(p)!r} is not a checkpoint written by save_checkpoint")
    return from_checkpoint(state)


class DeferredInterrupt:
    """Within the block, Ctrl-C only sets ``requested``: the loop finishes its step, checkpoints and stops.

    SIGTERM (what a cluster scheduler sends before it preempts a job) is treated the same way. A second
    signal raises ``KeyboardInterrupt`` at once. Outside the main thread (a Ray worker) signals cannot be
    caught, so there the block changes nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    """The signals that ask for a checkpoint-then-stop."""

    def __init__(self, notice: str) -> None:
        self.notice = notice
        """Printed on the first Ctrl-C."""
        self.requested = False
        """True once Ctrl-C was pressed."""
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print(f"\n{self.notice} (a second Ctrl-C stops at once)", file=sys.stderr)

    def __enter__(self) -> DeferredInterrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handler) for sig in self.SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous = {}


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` as Ctrl-C does, so that a stop that comes before
    a ``DeferredInterrupt`` takes over (a run still starting) unwinds through the run's clean-up instead of
    ending the process where it stands. Outside the main thread it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def capture_rng(generators: Mapping[str, np.random.Generator]) -> dict[str, Any]:
    """The state of the given generators and of the process-wide ones (python, numpy legacy, torch)."""
    state: dict[str, Any] = {
        "generators": {name: g.bit_generator.state for name, g in generators.items()},
        "python": random.getstate(),
        "numpy_global": np.random.get_state(),
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: Mapping[str, Any], generators: Mapping[str, np.random.Generator]) -> None:
    """Put every generator back where ``capture_rng`` found it."""
    saved = state["generators"]
    missing = sorted(set(generators) - set(saved))
    if missing:
        raise InputError(f"checkpoint has no RNG state for {missing}; it holds {sorted(saved)}")
    for name, g in generators.items():
        g.bit_generator.state = saved[name]
    random.setstate(state["python"])
    np.random.set_state(state["numpy_global"])
    torch.set_rng_state(state["torch"])
    if "torch_cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["torch_cuda"])


__all__ = [
    "ARRAY_TAG",
    "MIN_BYTES",
    "DeferredInterrupt",
    "capture_rng",
    "checkpoint_path",
    "from_checkpoint",
    "latest_checkpoint",
    "list_checkpoints",
    "load_checkpoint",
    "restore_rng",
    "save_checkpoint",
    "terminate_as_interrupt",
    "to_checkpoint",
]
