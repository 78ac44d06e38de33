"""The floating table slab each task object stands over."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from grasp_affordance.errors import InputError

TABLE_BODY_NAME = "table"
"""MuJoCo name of the slab's body in every compiled task scene."""
TABLE_GEOM_NAME = "table_collision"
"""MuJoCo name of the slab's collision geom in every compiled task scene."""


@dataclass(frozen=True)
class Table:
    """A box slab that takes part in collisions; the legs of the original tasks are visual only and left out."""

    top_center_world: tuple[float, float, float]
    """World position [m] of the centre of the slab's top face (robosuite's ``table_offset``)."""
    full_size_m: tuple[float, float, float] = (0.8, 0.3, 0.05)
    """Full extent [m] of the slab along world x, y and z."""

    def __post_init__(self) -> None:
        top = np.asarray(self.top_center_world, dtype=np.float64)
        size = np.asarray(self.full_size_m, dtype=np.float64)
        if top.shape != (3,) or not np.all(np.isfinite(top)):
            raise InputError(
                f"table top_center_world must be 3 finite numbers [m], got {self.top_center_world!r}"
            )
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise InputError(f"table full_size_m must be 3 positive numbers [m], got {self.full_size_m!r}")
        object.__setattr__(self, "top_center_world", tuple(float(v) for v in top))
        object.__setattr__(self, "full_size_m", tuple(float(v) for v in size))

    @property
    def half_size_m(self) -> tuple[float, float, float]:
        """Half extents [m], as MuJoCo box sizes are given."""
        x, y, z = self.full_size_m
        return (x / 2, y / 2, z / 2)

    @property
    def center_world(self) -> tuple[float, float, float]:
        """World position [m] of the slab's centre (half a thickness below the top)."""
        x, y, z = self.top_center_world
        return (x, y, z - self.full_size_m[2] / 2)

    def mesh(self) -> trimesh.Trimesh:
        """The slab as a closed box mesh in the world frame [m]."""
        box = trimesh.creation.box(extents=self.full_size_m)
        box.apply_translation(self.center_world)
        return box


DOOR_TABLE = Table(top_center_world=(-0.2, -0.35, 0.8))
"""Table of the DOOR task."""
LEVER_TABLE = Table(top_center_world=(-0.6, -0.5, 1.0))
"""Table of the LEVER task."""
SLIDE_TABLE = Table(top_center_world=(-0.6, -0.5, 0.5))
"""Table of the SLIDE task."""

__all__ = ["DOOR_TABLE", "LEVER_TABLE", "SLIDE_TABLE", "TABLE_BODY_NAME", "TABLE_GEOM_NAME", "Table"]
