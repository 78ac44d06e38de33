"""Reading a rerun recording back in tests: its chunks by entity path."""

from __future__ import annotations

from pathlib import Path

import rerun as rr
from rerun.chunk import RrdReader


def rrd_entities(path: Path) -> dict[str, list[rr.chunk.Chunk]]:
    """Every chunk of the ``.rrd`` file at ``path``, grouped by entity path."""
    out: dict[str, list[rr.chunk.Chunk]] = {}
    for chunk in RrdReader(path).stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out
