"""The start observations of a candidate set, computed once and cached by content, never by path.

Every run scores its starts by the observation each produces right after its reset and pregrasp; computing them
takes one reset per start (about 250 × 30 ms). They depend on the candidate set's content, the task, the
episode settings that shape a reset (controller, pregrasp, observation) and the simulator's versions, and are
cached under a key made of exactly those: in the run directory, and in the machine-wide cache shared by all runs
(``grasp_affordance.cache``). A changed candidate file has
another key, so a stale cache is never read; an unreadable or mis-shaped cache file is recomputed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tokenize
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path

FORMAT = 1
"""Raised whenever the reset procedure changes in a way the versions below do not show."""
_IGNORED = ("reward", "horizon")
"""Episode settings that do not change a start's observation."""


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "none"


def start_observations_key(candidates_sha256: str, task: str, env_config: Any) -> str:
    """The cache key (hex) of a set's start observations in ``task`` with the dataclass ``env_config``."""
    settings = {k: v for k, v in dataclasses.asdict(env_config).items() if k not in _IGNORED}
    record = {
        "format": FORMAT,
        "candidates": candidates_sha256,
        "task": task,
        "env": settings,
        "versions": {p: _version(p) for p in ("grasp-affordance", "mujoco", "robosuite")},
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()


def _read(path: Path, shape: tuple[int, ...]) -> NDArray[np.float32] | None:
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError):
        # A damaged header can fail numpy's parser in any of these ways; the cache is then only recomputed.
        return None
    if array.shape != shape or not np.all(np.isfinite(array)):
        return None
    return np.asarray(array, dtype=np.float32)


def cached_start_observations(
    key: str,
    shape: tuple[int, ...],
    compute: Callable[[], NDArray[np.float32]],
    places: Iterable[Path],
) -> NDArray[np.float32]:
    """The array of ``shape`` stored as ``<key>.npy`` in the first of ``places`` (folders) that holds a good
    copy, else ``compute()``; whichever it was, it is then written (atomically) wherever it was missing.
    A place that cannot be written is skipped: the cache only saves time."""
    folders = list(places)
    found: NDArray[np.float32] | None = None
    missing = []
    for folder in folders:
        array = _read(folder / f"{key}.npy", shape)
        if array is None:
            missing.append(folder)
        elif found is None:
            found = array
    result = found if found is not None else np.asarray(compute(), dtype=np.float32)
    for folder in missing:
        try:
            with atomic_path(folder / f"{key}.npy") as tmp:
                np.save(tmp, result)
        except OSError:
            continue
    return result


__all__ = ["FORMAT", "cached_start_observations", "start_observations_key"]
