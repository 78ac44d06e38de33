"""Collision geometry of a scene object as exact triangle meshes in the world frame."""

from __future__ import annotations

from dataclasses import dataclass

import trimesh


@dataclass(frozen=True)
class GeomMesh:
    """One collision geom of a scene object, as the grasp sampler and the collision checkers see it."""

    name: str
    """MuJoCo geom name as it appears in the compiled task scene (e.g. ``"Lever_lever"``)."""
    body: str
    """MuJoCo name of the body that carries the geom."""
    moving: bool
    """True when the body moves with the object's joint (door panel, lever link, slider)."""
    mesh: trimesh.Trimesh
    """Exact surface in the world frame [m], at object joint position 0."""
    kind: str = "object"
    """``"object"`` for the object's own geoms, ``"table"`` for the support it stands on."""


__all__ = ["GeomMesh"]
