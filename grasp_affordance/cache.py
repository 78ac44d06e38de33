"""The machine-wide cache of things that are slow to compute and cheap to keep (convex decompositions, compiled
MuJoCo models, start observations): ``$XDG_CACHE_HOME/grasp_affordance`` (``~/.cache/grasp_affordance`` when the
variable is unset), one folder per kind. Every entry is keyed by everything it depends on, so a stale entry is
never read, and removing the folder only costs time."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(kind: str) -> Path:
    """The cache folder of ``kind`` (e.g. ``"meshes"``); not created here."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "grasp_affordance" / kind


__all__ = ["cache_dir"]
