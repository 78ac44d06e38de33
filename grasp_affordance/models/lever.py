"""The LEVER task's object: a bar on a floating base, hinged about world -y, lifted against gravity."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from grasp_affordance.models.mjcf_object import MJCFObject
from grasp_affordance.models.scene_object import OBJECT_QUAT_WXYZ
from grasp_affordance.models.table import LEVER_TABLE, Table

LEVER_XML = Path(__file__).resolve().parents[1] / "assets" / "objects" / "lever.xml"
"""The lever's MJCF file, written from the task spec's geometry."""


@dataclass(frozen=True)
class LeverObject(MJCFObject):
    """Lever: hinge ``Lever_hinge`` at (-0.6, y, 1.325) about world -y, range [0, 1.75] rad (the lever rests
    on the lower limit), no damping or friction loss; handle site ``Lever_handle`` on the bar, 0.25 m from the
    pivot. The name, the joint fields and the source are the shipped ``LEVER_XML``'s (not init arguments).

    Moving geoms (body ``Lever_link``, mass 0.241 kg): ``Lever_pivot`` (cylinder, x -0.60..-0.45) and
    ``Lever_lever`` (the bar to grip, x -0.45..-0.30). Fixed geoms: ``Lever_base``, ``Lever_support1`` and
    ``Lever_support2``, which touch the pivot with zero clearance. The link origin is the pivot.
    """

    name: str = field(default="Lever", init=False)
    position: tuple[float, float, float] = (-0.6, -0.5, 1.3)
    """World position [m] of the lever's root body (the paper's deterministic pose)."""
    quat_wxyz: tuple[float, float, float, float] = OBJECT_QUAT_WXYZ
    """World orientation of the root body."""
    table: Table | None = LEVER_TABLE
    """Slab under the lever, 0.2 m below its base."""
    joint_name: str | None = field(default="Lever_hinge", init=False)
    joint_kind: str | None = field(default="hinge", init=False)
    moving_body_name: str | None = field(default="Lever_link", init=False)
    handle_site_name: str | None = field(default="Lever_handle", init=False)
    joint_range: tuple[float, float] | None = field(default=(0.0, 1.75), init=False)
    source: Path = field(default=LEVER_XML, init=False)


__all__ = ["LEVER_XML", "LeverObject"]
