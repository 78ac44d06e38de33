"""Checkpoint states whose large numpy arrays travel as tensors, so writing one costs no extra copies.

``torch.save`` pickles numpy arrays into an in-memory buffer (``tobytes``, the pickle buffer, then the
buffer's value: transient copies of every replay row), whereas tensor storages are written to the file
straight from their memory. Measured on a tiny pixel Montezuma run (486 MiB of replay, 75 MiB of classifier
examples): ``state_dict`` plus saving peaked at 5.1× that stored experience above the live process with
plain arrays, at 1.0× (the ``state_dict`` copies alone) with converted ones. Arrays are tagged on the way out
and turned back into numpy arrays on the way in, so the learners see exactly what they saved.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

ARRAY_TAG = "__hrl_ndarray__"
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


__all__ = ["ARRAY_TAG", "MIN_BYTES", "from_checkpoint", "to_checkpoint"]
