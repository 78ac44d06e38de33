"""``CandidateSet``: the start configurations of a task, as one record of named arrays.

On disk it is one ``.npz`` file (no pickles) holding the arrays below plus ``metadata``, a JSON string with
the format version, the object and its pose, the robot, the seed, the generator parameters and the exact
command that produced the file. Other tools read the array names, so they are part of the format.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import atomic_path
from grasp_affordance.errors import InputError
from grasp_affordance.models.object_record import object_from_metadata, record_kind
from grasp_affordance.models.robot import ARM_JOINT_LIMITS_RAD, N_ARM_JOINTS
from grasp_affordance.models.scene_object import SceneObject

if TYPE_CHECKING:
    from grasp_affordance.grasps.cloud_object import PointCloudObject
from grasp_affordance.paths import NPZ_READ_ERRORS, existing_file

FORMAT_VERSION = 1
"""Bumped whenever a required array or metadata key changes meaning."""


@dataclass(frozen=True)
class CandidateSet:
    """N start configurations: arm joints, the grasp each one realises, and where that grasp closes."""

    qpos: NDArray[np.float64]
    """Arm joint positions [rad], shape ``(N, 7)``; the fingers are open (0.04 m each) at these starts."""
    T_world_grasp: NDArray[np.float64]
    """Pose of the grip site in the world frame at ``qpos``, shape ``(N, 4, 4)``."""
    grasp_index: NDArray[np.int64]
    """Which grasp (row of the sampler's output) each configuration realises, shape ``(N,)``."""
    on_moving_part: NDArray[np.bool_]
    """True when the grasp closes on a body that moves with the object joint, shape ``(N,)``."""
    grasp_geom: NDArray[np.str_]
    """MuJoCo name of the geom the grasp closes on, shape ``(N,)``."""
    grasp_body: NDArray[np.str_]
    """MuJoCo name of the body that carries ``grasp_geom``, shape ``(N,)``."""
    ik_pos_err_m: NDArray[np.float64]
    """Position error of the IK solution against the grasp target [m], shape ``(N,)``."""
    ik_rot_err_rad: NDArray[np.float64]
    """Rotation error of the IK solution against the grasp target [rad], shape ``(N,)``."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """Provenance: ``format_version``, ``object``, ``object_pose``, ``robot``, ``seed``, ``generator``,
    ``command``."""

    def __post_init__(self) -> None:
        _validate(self.arrays(), source="CandidateSet")

    def __len__(self) -> int:
        return int(self.qpos.shape[0])

    @property
    def n_grasps(self) -> int:
        """Number of distinct grasps behind the configurations."""
        return int(np.unique(self.grasp_index).size)

    @property
    def moving_fraction(self) -> float:
        """Fraction of configurations whose grasp is on the moving part."""
        return float(np.mean(self.on_moving_part)) if len(self) else 0.0

    def scene_object(self) -> SceneObject | PointCloudObject:
        """The object the set was made for, rebuilt from its scene record (``models.object_from_metadata``; a
        point-cloud set's cloud read again from its recorded file); ``InputError`` when it cannot be."""
        from grasp_affordance.grasps.cloud_object import PointCloudObject

        if record_kind(self.metadata) == "point_cloud":
            return PointCloudObject.from_metadata(self.metadata)
        return object_from_metadata(self.metadata)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The named arrays, as stored on disk."""
        return {name: getattr(self, name) for name in _SPEC}

    def content_hash(self) -> str:
        """SHA-256 (hex) of the arrays and the metadata: equal for equal sets, whatever file they came from.

        ``format_version`` is left out of the metadata, so a set hashes the same before and after ``save``.
        """
        digest = hashlib.sha256()
        for name, array in self.arrays().items():
            a = np.ascontiguousarray(array)
            text = a.dtype.kind == "U"  # hashed as text, so that the string width does not matter
            digest.update(f"{name}:{'str' if text else a.dtype.str}:{a.shape}".encode())
            digest.update("\0".join(a.tolist()).encode() if text else a.tobytes())
        meta = {k: v for k, v in self.metadata.items() if k != "format_version"}
        digest.update(json.dumps(meta, sort_keys=True).encode())
        return digest.hexdigest()

    def subset(self, rows: NDArray[np.int64] | list[int]) -> CandidateSet:
        """A candidate set with only ``rows`` (metadata kept, ``subset_of`` recorded)."""
        idx = np.asarray(rows, dtype=np.int64)
        meta = dict(self.metadata, subset_of=len(self))
        return CandidateSet(**{k: v[idx] for k, v in self.arrays().items()}, metadata=meta)

    def save(self, path: str | Path) -> Path:
        """Write the set to ``path`` (``.npz``) atomically and return the path."""
        target = Path(path)
        if target.suffix != ".npz":
            raise InputError(f"candidate files end in .npz, got {str(target)!r}")
        meta = dict(self.metadata, format_version=FORMAT_VERSION)
        with atomic_path(target) as tmp:
            payload: dict[str, Any] = dict(self.arrays(), metadata=np.array(json.dumps(meta, sort_keys=True)))
            np.savez_compressed(tmp, **payload)
        return target

    @classmethod
    def load(cls, path: str | Path) -> CandidateSet:
        """Read and validate a candidate file; raise ``InputError`` with the reason if it is not usable."""
        p = existing_file(path, "candidate file")
        try:
            with np.load(p, allow_pickle=False) as data:
                contents = {k: data[k] for k in data.files}
        except NPZ_READ_ERRORS as exc:
            raise InputError(f"{str(p)!r} is not a readable candidate .npz file ({exc})") from None
        if "metadata" not in contents:
            raise InputError(
                f"{str(p)!r} has no 'metadata' record; expected a file written by CandidateSet.save"
            )
        try:
            meta = json.loads(str(contents.pop("metadata")))
        except json.JSONDecodeError as exc:
            raise InputError(f"{str(p)!r}: metadata is not valid JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise InputError(f"{str(p)!r}: metadata must be a JSON object")
        version = meta.get("format_version")
        if version != FORMAT_VERSION:
            raise InputError(
                f"{str(p)!r}: format_version {version!r} is not supported (expected {FORMAT_VERSION})"
            )
        missing = sorted(set(_SPEC) - set(contents))
        if missing:
            raise InputError(f"{str(p)!r} lacks the arrays {missing}; a candidate file holds {sorted(_SPEC)}")
        _validate(contents, source=repr(str(p)))
        arrays = {k: np.asarray(contents[k]).astype(_SPEC[k][0]) for k in _SPEC}
        return cls(**arrays, metadata=meta)


# name -> (dtype, per-row shape)
_SPEC: dict[str, tuple[Any, tuple[int, ...]]] = {
    "qpos": (np.float64, (N_ARM_JOINTS,)),
    "T_world_grasp": (np.float64, (4, 4)),
    "grasp_index": (np.int64, ()),
    "on_moving_part": (np.bool_, ()),
    "grasp_geom": (np.str_, ()),
    "grasp_body": (np.str_, ()),
    "ik_pos_err_m": (np.float64, ()),
    "ik_rot_err_rad": (np.float64, ()),
}


def _validate(arrays: dict[str, NDArray[Any]], source: str) -> None:
    n = None
    for name, (dtype, row_shape) in _SPEC.items():
        a = np.asarray(arrays[name])
        if a.ndim != 1 + len(row_shape) or a.shape[1:] != row_shape:
            want = ("N", *row_shape)
            raise InputError(f"{source}: array {name!r} has shape {a.shape}, expected {want}")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise InputError(f"{source}: array {name!r} has {a.shape[0]} rows, expected {n} like 'qpos'")
        if dtype is np.str_:
            if a.dtype.kind not in "U":
                raise InputError(f"{source}: array {name!r} must hold strings, got dtype {a.dtype}")
        elif dtype is np.bool_:
            if a.dtype.kind != "b":
                raise InputError(f"{source}: array {name!r} must be boolean, got dtype {a.dtype}")
        elif a.dtype.kind not in "iuf" or (dtype is np.int64 and a.dtype.kind == "f"):
            raise InputError(
                f"{source}: array {name!r} must be numeric ({np.dtype(dtype).name}), got {a.dtype}"
            )
        elif not np.all(np.isfinite(a)):
            raise InputError(f"{source}: array {name!r} holds non-finite values")
    if not n:
        raise InputError(f"{source}: a candidate set needs at least one configuration, got 0")
    T = np.asarray(arrays["T_world_grasp"], dtype=np.float64)
    R = T[:, :3, :3]
    ortho = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max()
    if ortho > 1e-6 or np.abs(T[:, 3] - [0, 0, 0, 1]).max() > 1e-9:
        raise InputError(
            f"{source}: 'T_world_grasp' rows are not rigid transforms (rotation error {ortho:.2e})"
        )
    if np.any(np.asarray(arrays["grasp_index"]) < 0):
        raise InputError(f"{source}: 'grasp_index' must be non-negative")
    q = np.asarray(arrays["qpos"], dtype=np.float64)
    low, high = ARM_JOINT_LIMITS_RAD[:, 0] - 1e-6, ARM_JOINT_LIMITS_RAD[:, 1] + 1e-6
    outside = np.flatnonzero(np.any((q < low) | (q > high), axis=1))
    if len(outside):
        row = int(outside[0])
        raise InputError(
            f"{source}: {len(outside)} arm configurations lie outside the Panda's joint limits (first: row {row}, "
            f"{np.round(q[row], 3).tolist()} [rad]; limits {np.round(ARM_JOINT_LIMITS_RAD, 3).tolist()})"
        )


__all__ = ["FORMAT_VERSION", "CandidateSet"]
