"""The scene record of a candidate set: what its object is, where it stands, and the one function that rebuilds it.

A candidate set's metadata holds three scene entries, written by :func:`scene_metadata`:

- ``object``: ``kind`` (a built-in ``door`` / ``lever`` / ``slide``, ``mjcf``, ``mesh``, or ``point_cloud``,
  which the grasp pipeline writes), ``name``, ``class``, ``builtin`` (the built-in name when the object is that
  built-in at its task pose, else None), ``source`` (the absolute path of the file it was read from) and its
  ``source_sha256``, the full MuJoCo names of its ``joint``, ``moving_body`` and ``handle_site``, the
  ``joint_kind`` and ``joint_range``, and for meshes the ``scale`` and ``decomposition`` settings;
- ``object_pose``: ``position`` [m] and ``quat_wxyz`` of the root body in the world frame;
- ``table``: the slab's ``top_center_world`` and ``full_size_m`` [m], or None.

:func:`object_from_metadata` rebuilds the object from them, checking that the source file is still there and
unchanged; every task, view and run goes through it. Sets written before ``kind`` was recorded are read by
their ``class``.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from grasp_affordance.errors import InputError
from grasp_affordance.models.mesh_object import ConvexDecompositionConfig, MeshObject
from grasp_affordance.models.mjcf_object import MJCFObject
from grasp_affordance.models.registry import OBJECT_NAMES, get_object
from grasp_affordance.models.scene_object import SceneObject
from grasp_affordance.models.table import Table

OBJECT_KINDS = (*OBJECT_NAMES, "mjcf", "mesh", "point_cloud")
"""Values of the record's ``kind``: the built-in objects (at any pose), an MJCF file, a mesh file, a point
cloud (grasps only: it has no model a task can simulate)."""

POSE_TOL_M = 1e-6
"""Positions (object and table) closer than this [m] are the same pose."""
QUAT_TOL = 1e-6
"""Orientations whose unit quaternions differ by less than this (up to sign) are the same."""

_KIND_OF_CLASS = {
    "DoorObject": "door",
    "LeverObject": "lever",
    "SlideObject": "slide",
    "MJCFObject": "mjcf",
    "MeshObject": "mesh",
    "PointCloudObject": "point_cloud",
}
"""The kind of sets that recorded only the object's class (written before ``kind`` existed)."""


def file_sha256(path: Path) -> str:
    """SHA-256 (hex) of the file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def object_kind(obj: SceneObject) -> str:
    """The record's ``kind`` of ``obj`` (see ``OBJECT_KINDS``)."""
    if isinstance(obj, MeshObject):
        return "mesh"
    builtin = [n for n in OBJECT_NAMES if type(get_object(n)) is type(obj)]
    if builtin:
        return builtin[0]
    if isinstance(obj, MJCFObject):
        return "mjcf"
    raise InputError(
        f"object {obj.name!r} of class {type(obj).__name__} has no record kind; valid kinds: mjcf, mesh"
    )


def source_file(obj: SceneObject) -> Path:
    """The file ``obj`` is built from: a mesh's user file, an MJCF object's file, a built-in's model file."""
    if isinstance(obj, MeshObject):
        return obj.mesh_file
    if isinstance(obj, MJCFObject):
        return Path(obj.source).resolve()
    return Path(obj.mujoco_object().file).resolve()


def object_record(obj: SceneObject) -> dict[str, Any]:
    """The ``object`` entry of a candidate set's metadata for ``obj`` (see the module docstring)."""
    kind = object_kind(obj)
    source = source_file(obj)
    exact = kind in OBJECT_NAMES and same_object(obj, get_object(kind)) is None
    record: dict[str, Any] = {
        "kind": kind,
        "name": obj.name,
        "class": type(obj).__name__,
        "builtin": kind if exact else None,
        "source": str(source),
        "source_sha256": file_sha256(source),
        "joint": obj.joint_name,
        "joint_kind": obj.joint_kind,
        "joint_range": list(obj.joint_range) if obj.joint_range is not None else None,
        "moving_body": obj.moving_body_name,
        "handle_site": obj.handle_site_name,
    }
    if isinstance(obj, MeshObject):
        record |= {"scale": obj.scale, "decomposition": dataclasses.asdict(obj.decomposition)}
    return record


def scene_metadata(obj: SceneObject) -> dict[str, Any]:
    """The scene entries of a candidate set's metadata: ``object``, ``object_pose`` and ``table``."""
    return {
        "object": object_record(obj),
        "object_pose": {"position": list(obj.position), "quat_wxyz": list(obj.quat_wxyz)},
        "table": dataclasses.asdict(obj.table) if obj.table is not None else None,
    }


def record_kind(meta: Mapping[str, Any]) -> str:
    """The object kind a candidate set's metadata records; ``InputError`` when it records none it knows."""
    record = meta.get("object")
    if not isinstance(record, Mapping):
        raise InputError(
            "the candidate set records no object (metadata 'object' is missing); sets written by "
            "'grasp-affordance candidates' or generate_candidates carry one"
        )
    kind = record.get("kind") or _KIND_OF_CLASS.get(str(record.get("class")))
    if kind not in OBJECT_KINDS:
        raise InputError(
            f"the candidate set records an object of kind {kind!r} (class {record.get('class')!r}); "
            f"valid kinds: {', '.join(OBJECT_KINDS)}"
        )
    return str(kind)


def object_from_metadata(meta: Mapping[str, Any]) -> SceneObject:
    """The object a candidate set was made for, at its pose and over its table, rebuilt from its metadata.

    ``InputError`` (one line) when the record is incomplete, names a point cloud (no model to simulate), or
    its source file is missing or no longer has the recorded sha256.
    """
    kind = record_kind(meta)
    record: Mapping[str, Any] = meta["object"]
    if kind == "point_cloud":
        raise InputError(
            "the candidate set was made from a point cloud, which has no object model to simulate or draw as "
            "a mesh; make the set from the object's mesh (--mesh) or MJCF file (--mjcf)"
        )
    position, quat = recorded_pose(meta)
    table = recorded_table(meta)
    if kind in OBJECT_NAMES:
        recorded_source(meta)
        obj: SceneObject = dataclasses.replace(
            get_object(kind), position=position, quat_wxyz=quat, table=table
        )
    else:
        name = _text(record, "name")
        source = recorded_source(meta)
        if kind == "mjcf":
            handle = record.get("handle_site")
            prefix = f"{name}_"
            site = (
                handle.removeprefix(prefix) if isinstance(handle, str) and handle.startswith(prefix) else None
            )
            obj = MJCFObject.from_file(source, position, quat, table, name=name, handle_site=site)
        else:
            scale, decomposition = _scale(record), _decomposition(record)
            obj = MeshObject.from_file(
                source, position, quat, table, name=name, scale=scale, decomposition=decomposition
            )
    _check_parts(record, obj)
    return obj


def recorded_source(meta: Mapping[str, Any]) -> Path:
    """The source file a candidate set's object record names, checked to exist and to have the recorded sha256
    (for every kind; a built-in's is its model file wherever it is installed now)."""
    kind = record_kind(meta)
    record: Mapping[str, Any] = meta["object"]
    recorded = record.get("source_sha256")
    if kind in OBJECT_NAMES:
        source, what = source_file(get_object(kind)), f"built-in {kind} model"
    else:
        source, what = Path(_text(record, "source")), f"{kind} source"
    if not isinstance(recorded, str):
        raise InputError(f"the candidate set's object record lacks 'source_sha256' for its {what}")
    if not source.is_file():
        raise InputError(
            f"the {what} {str(source)!r} of this candidate set is missing; restore it (sha256 {recorded[:12]}…) or "
            "make the set again"
        )
    now = file_sha256(source)
    if now != recorded:
        raise InputError(
            f"the {what} {str(source)!r} changed since the candidate set was made (sha256 {now[:12]}…, the set "
            f"recorded {recorded[:12]}…); restore that file or make the set again"
        )
    return source


def same_object(a: SceneObject, b: SceneObject) -> str | None:
    """None when ``a`` and ``b`` are the same object at the same pose over the same table, else what differs."""
    if type(a) is not type(b) or a.name != b.name:
        return f"object {a.name} ({type(a).__name__}) against {b.name} ({type(b).__name__})"
    if isinstance(a, MJCFObject) and source_file(a) != source_file(b):
        return f"source {str(source_file(a))!r} against {str(source_file(b))!r}"
    if not np.allclose(a.position, b.position, rtol=0.0, atol=POSE_TOL_M):
        return f"object position {_fmt(a.position)} against {_fmt(b.position)} [m]"
    qa, qb = np.asarray(a.quat_wxyz), np.asarray(b.quat_wxyz)
    if min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) > QUAT_TOL:
        return f"object orientation {_fmt(a.quat_wxyz)} against {_fmt(b.quat_wxyz)} (w x y z)"
    # A missing table has no numbers, so it matches only another missing one.
    ta, tb = ([] if t is None else [*t.top_center_world, *t.full_size_m] for t in (a.table, b.table))
    if len(ta) != len(tb) or not np.allclose(ta, tb, rtol=0.0, atol=POSE_TOL_M):
        return f"table {_table_text(a.table)} against {_table_text(b.table)}"
    return None


def _fmt(values: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


def _table_text(table: Table | None) -> str:
    if table is None:
        return "none"
    return f"top {_fmt(table.top_center_world)} size {_fmt(table.full_size_m)}"


def _text(record: Mapping[str, Any], key: str) -> str:
    value = record.get(key)
    if not isinstance(value, str) or not value:
        raise InputError(f"the candidate set's object record lacks '{key}' (a non-empty string)")
    return value


def recorded_pose(
    meta: Mapping[str, Any],
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The object pose a candidate set records: world position [m] and orientation (w, x, y, z)."""
    pose = meta.get("object_pose")
    try:
        position = tuple(float(v) for v in pose["position"])  # type: ignore[index]
        quat = tuple(float(v) for v in pose["quat_wxyz"])  # type: ignore[index]
    except (TypeError, KeyError, ValueError):
        raise InputError(
            "the candidate set's metadata lacks 'object_pose' with 'position' (3 numbers [m]) and 'quat_wxyz' "
            "(4 numbers)"
        ) from None
    if len(position) != 3 or len(quat) != 4:
        raise InputError(
            f"the candidate set's object pose needs 3 + 4 numbers, got {len(position)} + {len(quat)}"
        )
    return (position[0], position[1], position[2]), (quat[0], quat[1], quat[2], quat[3])


def recorded_table(meta: Mapping[str, Any]) -> Table | None:
    """The table a candidate set records, or None."""
    if "table" not in meta:
        raise InputError("the candidate set's metadata lacks 'table' (the slab under the object, or null)")
    table = meta["table"]
    if table is None:
        return None
    try:
        top = tuple(float(v) for v in table["top_center_world"])
        size = tuple(float(v) for v in table["full_size_m"])
    except (TypeError, KeyError, ValueError):
        raise InputError(
            "the candidate set's table needs 'top_center_world' and 'full_size_m' (3 numbers [m] each)"
        ) from None
    if len(top) != 3 or len(size) != 3:
        raise InputError(f"the candidate set's table needs 3 + 3 numbers, got {len(top)} + {len(size)}")
    return Table(top_center_world=(top[0], top[1], top[2]), full_size_m=(size[0], size[1], size[2]))


def _scale(record: Mapping[str, Any]) -> float:
    scale = record.get("scale")
    if not isinstance(scale, int | float) or isinstance(scale, bool):
        raise InputError(
            "the candidate set's mesh record lacks 'scale' (sets made before it was recorded: make the set again)"
        )
    return float(scale)


def _decomposition(record: Mapping[str, Any]) -> ConvexDecompositionConfig:
    settings = record.get("decomposition")
    if settings is None:
        return ConvexDecompositionConfig()
    names = {f.name for f in dataclasses.fields(ConvexDecompositionConfig)}
    if not isinstance(settings, Mapping) or set(settings) - names:
        raise InputError(
            f"the candidate set's mesh 'decomposition' must be an object with keys among {sorted(names)}"
        )
    return ConvexDecompositionConfig(**settings)


def _check_parts(record: Mapping[str, Any], obj: SceneObject) -> None:
    """The rebuilt object has the joint, moving body and handle site the record names (where it names them)."""
    for key, value in (
        ("joint", obj.joint_name),
        ("moving_body", obj.moving_body_name),
        ("handle_site", obj.handle_site_name),
    ):
        if key in record and record[key] != value:
            raise InputError(
                f"the candidate set's object record names {key} {record[key]!r}, but the rebuilt object has "
                f"{value!r}; make the set again from its source"
            )


__all__ = [
    "OBJECT_KINDS",
    "POSE_TOL_M",
    "QUAT_TOL",
    "file_sha256",
    "object_from_metadata",
    "object_kind",
    "object_record",
    "record_kind",
    "recorded_pose",
    "recorded_source",
    "recorded_table",
    "same_object",
    "scene_metadata",
    "source_file",
]
