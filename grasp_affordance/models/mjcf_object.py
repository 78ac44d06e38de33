"""``MJCFObject``: a scene object read from a robosuite-style MJCF file, with at most one hinge or slide joint.

The file format is robosuite's ``MujocoXMLObject`` one: ``<worldbody><body><body name="object">…``. robosuite
renames the ``object`` body to ``main`` and prefixes every name with ``f"{name}_"``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from robosuite.models.objects import MujocoObject, MujocoXMLObject

from grasp_affordance.errors import InputError
from grasp_affordance.models.scene_object import JOINT_KINDS, SceneObject
from grasp_affordance.models.table import Table
from grasp_affordance.paths import existing_file


@dataclass(frozen=True)
class MJCFObject(SceneObject):
    """A scene object whose robosuite model is loaded from ``source``."""

    source: Path
    """The MJCF file the object is built from."""

    _duplicate_collision_geoms: ClassVar[bool] = True
    """Whether robosuite adds a visible copy of each group-0 (collision) geom."""

    def _new_mujoco_object(self, free: bool) -> MujocoObject:
        return _GroupedXMLObject(
            str(self.source),
            name=self.name,
            # robosuite's "default": one free joint on the root body, named f"{name}_joint0".
            joints="default" if free else None,
            obj_type="all",
            duplicate_collision_geoms=self._duplicate_collision_geoms,
        )

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        position: tuple[float, float, float],
        quat_wxyz: tuple[float, float, float, float],
        table: Table | None,
        name: str = "Object",
        handle_site: str | None = None,
    ) -> MJCFObject:
        """Read, check and compile ``path``; raise ``InputError`` with the reason if it is not usable.

        ``handle_site`` names the handle site as written in the file (unprefixed); by default a site named
        ``handle`` is used when the file has one.
        """
        source = Path(path).resolve()
        joint = _read_joint(source)
        sites = {s.get("name") for s in _object_body(source).iter("site")}
        if handle_site is not None and handle_site not in sites:
            raise InputError(
                f"{str(source)!r} has no site {handle_site!r}; its sites are {sorted(map(str, sites))}"
            )
        site = handle_site if handle_site is not None else ("handle" if "handle" in sites else None)
        obj = cls(
            name=name,
            position=position,
            quat_wxyz=quat_wxyz,
            table=table,
            joint_name=f"{name}_{joint.name}" if joint else None,
            joint_kind=joint.kind if joint else None,
            moving_body_name=f"{name}_{joint.body}" if joint else None,
            handle_site_name=f"{name}_{site}" if site else None,
            joint_range=joint.range if joint else None,
            source=source,
        )
        check_compiles(obj)
        return obj


def check_compiles(obj: SceneObject) -> None:
    """Compile ``obj`` alone; turn MuJoCo's or robosuite's complaint into a one-line ``InputError``."""
    try:
        obj.compile()
    except (ValueError, AssertionError, KeyError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"object {obj.name!r} does not compile in MuJoCo: {reason}") from None


class _GroupedXMLObject(MujocoXMLObject):  # type: ignore[misc]
    """robosuite's loader needs a ``group`` on every geom; a geom without one is a collision geom (group 0)."""

    def _get_object_subtree(self) -> ET.Element:
        for geom in self.worldbody.iter("geom"):
            geom.attrib.setdefault("group", "0")
        return super()._get_object_subtree()


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    body: str
    range: tuple[float, float]


def _object_body(source: Path) -> ET.Element:
    existing_file(source, "MJCF object file")
    try:
        root = ET.parse(source).getroot()
    except ET.ParseError as exc:
        raise InputError(f"{str(source)!r} is not valid XML ({exc})") from None
    body = root.find("./worldbody/body/body[@name='object']")
    if root.tag != "mujoco" or body is None:
        raise InputError(
            f"{str(source)!r} is not a robosuite object file: expected <mujoco><worldbody><body>"
            '<body name="object"> …'
        )
    return body


def _read_joint(source: Path) -> _Joint | None:
    body = _object_body(source)
    groups = {g.get("group", "0") for g in body.iter("geom")}
    if not groups <= {"0", "1"}:
        raise InputError(
            f"{str(source)!r}: geom groups must be 0 (collision) or 1 (visual), got {sorted(groups)}"
        )
    if body.find(".//freejoint") is not None:
        raise InputError(f"{str(source)!r} has a free joint; scene objects are welded to the world")
    owners = [(owner, j) for owner in body.iter("body") for j in owner.findall("joint")]
    if len(owners) > 1:
        names = ", ".join(repr(j.get("name", "(unnamed)")) for _, j in owners)
        raise InputError(
            f"{str(source)!r} has {len(owners)} joints ({names}); an object may have at most one hinge or slide: "
            "keep the one the task should open and remove the others"
        )
    if not owners:
        return None
    owner, joint = owners[0]
    kind = joint.get("type", "hinge")
    if kind not in JOINT_KINDS:
        raise InputError(f"{str(source)!r}: joint type {kind!r} is not supported; use one of {JOINT_KINDS}")
    name = joint.get("name")
    if not name:
        raise InputError(f"{str(source)!r}: the joint needs a name")
    owner_name = "main" if owner is body else owner.get("name")
    if not owner_name:
        raise InputError(f"{str(source)!r}: the body that carries joint {name!r} needs a name")
    try:
        lo, hi = (float(v) for v in (joint.get("range") or "").split())
    except ValueError:
        raise InputError(f'{str(source)!r}: joint {name!r} needs a range="lo hi" attribute') from None
    return _Joint(name=name, kind=kind, body=owner_name, range=(lo, hi))


__all__ = ["MJCFObject", "check_compiles"]
