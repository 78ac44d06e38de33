"""``MeshObject``: a rigid object from a user triangle mesh (STL, OBJ, PLY), welded to the world.

MuJoCo collides with the convex hull of each mesh geom, so the mesh is given to it as convex parts: a convex
mesh as is, otherwise each connected piece (``split()``) as is when convex, else cut up by V-HACD. The parts,
a visual copy of the exact mesh and the generated MJCF live in a cache folder named by the content hash of
the input, so the decomposition runs once per mesh. The grasp pipeline gets the exact mesh, not the parts.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import trimesh

from grasp_affordance.atomic import write_text_atomic
from grasp_affordance.cache import cache_dir
from grasp_affordance.errors import InputError
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.mjcf_object import MJCFObject, check_compiles
from grasp_affordance.models.table import TABLE_BODY_NAME, TABLE_GEOM_NAME, Table
from grasp_affordance.paths import existing_file

MESH_SUFFIXES = (".stl", ".obj", ".ply")
"""File types ``MeshObject.from_file`` reads."""

_CACHE_FORMAT = 1
"""Bumped whenever the cached files change layout, so stale caches are not reused."""


@dataclass(frozen=True)
class ConvexDecompositionConfig:
    """V-HACD settings for the non-convex pieces of a mesh."""

    max_convex_hulls: int = 16
    """Most convex parts per non-convex piece."""
    resolution: int = 100_000
    """Voxels V-HACD uses to approximate the piece; more is finer and slower."""
    max_vertices_per_hull: int = 64
    """Most vertices of one convex part."""

    def __post_init__(self) -> None:
        if self.max_convex_hulls < 1:
            raise InputError(f"max_convex_hulls must be >= 1, got {self.max_convex_hulls}")
        if self.resolution < 1000:
            raise InputError(f"resolution must be >= 1000 voxels, got {self.resolution}")
        if self.max_vertices_per_hull < 4:
            raise InputError(f"max_vertices_per_hull must be >= 4, got {self.max_vertices_per_hull}")


def default_cache_dir() -> Path:
    """Where convex decompositions are cached: ``cache_dir("meshes")`` (see ``grasp_affordance.cache``)."""
    return cache_dir("meshes")


@dataclass(frozen=True)
class MeshObject(MJCFObject):
    """A welded rigid mesh; ``source`` is the generated MJCF with one mesh geom per convex part."""

    mesh_local: trimesh.Trimesh = field(compare=False, repr=False)
    """The exact user mesh [m] in the object's root frame."""
    n_convex_parts: int
    """How many convex parts MuJoCo collides with (geoms ``f"{name}_part_{k:03d}"``)."""
    mesh_file: Path
    """The user's mesh file (absolute) the object was read from; candidate sets record it and its hash."""
    scale: float
    """Mesh units to metres: the file's vertices times ``scale`` give ``mesh_local``."""
    decomposition: ConvexDecompositionConfig
    """The V-HACD settings that made the convex parts."""

    _duplicate_collision_geoms: ClassVar[bool] = False

    def collision_meshes(self) -> list[GeomMesh]:
        """The exact user mesh in the world frame (geom ``f"{name}_mesh"``, its visual in MuJoCo) plus the table."""
        mesh = self.mesh_local.copy()
        mesh.apply_transform(self.T_world_root)
        out = [GeomMesh(name=f"{self.name}_mesh", body=self.root_body_name, moving=False, mesh=mesh)]
        if self.table is not None:
            out.append(GeomMesh(TABLE_GEOM_NAME, TABLE_BODY_NAME, False, self.table.mesh(), kind="table"))
        return out

    @classmethod
    def from_file(  # type: ignore[override]
        cls,
        path: str | Path,
        position: tuple[float, float, float],
        quat_wxyz: tuple[float, float, float, float],
        table: Table | None,
        name: str = "Mesh",
        scale: float = 1.0,
        decomposition: ConvexDecompositionConfig | None = None,
        cache_dir: str | Path | None = None,
    ) -> MeshObject:
        """Load ``path`` (vertices times ``scale`` give metres), decompose it (cached) and compile the object."""
        mesh, digest = _load_mesh(Path(path), scale)
        config = decomposition or ConvexDecompositionConfig()
        key = hashlib.sha256(
            json.dumps([digest, scale, asdict(config), _CACHE_FORMAT], sort_keys=True).encode()
        ).hexdigest()[:24]
        folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        xml_path = folder / key / "object.xml"
        if not xml_path.is_file():
            _write_cache(xml_path.parent, mesh, convex_parts(mesh, config))
        n_parts = len(list(xml_path.parent.glob("part_*.stl")))
        obj = cls(
            name=name,
            position=position,
            quat_wxyz=quat_wxyz,
            table=table,
            joint_name=None,
            joint_kind=None,
            moving_body_name=None,
            handle_site_name=None,
            joint_range=None,
            source=xml_path,
            mesh_local=mesh,
            n_convex_parts=n_parts,
            mesh_file=Path(path).resolve(),
            scale=float(scale),
            decomposition=config,
        )
        check_compiles(obj)
        return obj


def _load_mesh(path: Path, scale: float) -> tuple[trimesh.Trimesh, str]:
    existing_file(path, "mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"mesh file {str(path)!r} must end in one of {MESH_SUFFIXES}")
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"mesh scale must be a positive number, got {scale!r}")
    raw = path.read_bytes()
    try:
        loaded = trimesh.load_mesh(path, process=False)
    except Exception as exc:  # trimesh's loaders raise many unrelated types on corrupt input
        raise InputError(f"mesh file {str(path)!r} could not be read ({type(exc).__name__}: {exc})") from None
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.to_geometry() if loaded.geometry else trimesh.Trimesh()
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError(f"mesh file {str(path)!r} holds no triangle mesh (got {type(loaded).__name__})")
    if len(loaded.faces) == 0:
        raise InputError(f"mesh file {str(path)!r} has no faces")
    vertices = np.asarray(loaded.vertices, dtype=np.float64)
    if not np.all(np.isfinite(vertices)):
        raise InputError(f"mesh file {str(path)!r} has non-finite vertex coordinates")
    mesh = trimesh.Trimesh(vertices * scale, np.asarray(loaded.faces), process=True)
    if len(mesh.faces) == 0:
        raise InputError(f"mesh file {str(path)!r} has only degenerate faces")
    return mesh, hashlib.sha256(raw).hexdigest()


def convex_parts(mesh: trimesh.Trimesh, config: ConvexDecompositionConfig) -> list[trimesh.Trimesh]:
    """Convex pieces that MuJoCo can collide with in place of ``mesh``."""
    if mesh.is_convex:
        return [mesh]
    parts: list[trimesh.Trimesh] = []
    for piece in mesh.split(only_watertight=False):
        if piece.is_convex:
            parts.append(piece)
            continue
        hulls = piece.convex_decomposition(
            maxConvexHulls=config.max_convex_hulls,
            resolution=config.resolution,
            maxNumVerticesPerCH=config.max_vertices_per_hull,
        )
        parts.extend(hulls if isinstance(hulls, list) else [hulls])
    return parts


def _write_cache(folder: Path, mesh: trimesh.Trimesh, parts: list[trimesh.Trimesh]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    mesh.export(folder / "visual.stl")
    names = [f"part_{k:03d}" for k in range(len(parts))]
    for name, part in zip(names, parts, strict=True):
        part.export(folder / f"{name}.stl")
    assets = "".join(f'\n    <mesh name="{n}" file="{n}.stl"/>' for n in names)
    geoms = "".join(
        f'\n        <geom name="{n}" type="mesh" mesh="{n}" group="0" rgba="0 0 0 0"/>' for n in names
    )
    xml = f"""<mujoco model="mesh_object">
  <asset>
    <mesh name="visual" file="visual.stl"/>{assets}
  </asset>
  <worldbody>
    <body>
      <body name="object">
        <geom name="mesh" type="mesh" mesh="visual" group="1" contype="0" conaffinity="0" rgba="0.7 0.6 0.5 1"/>{geoms}
      </body>
    </body>
  </worldbody>
</mujoco>
"""
    # The XML is written last and atomically: its presence marks a complete cache entry.
    write_text_atomic(folder / "object.xml", xml)


__all__ = ["MESH_SUFFIXES", "ConvexDecompositionConfig", "MeshObject", "convex_parts", "default_cache_dir"]
