"""The SLIDE task's object: a slider between two rails on a base plate, pulled along world -x."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from grasp_affordance.models.mjcf_object import MJCFObject
from grasp_affordance.models.scene_object import OBJECT_QUAT_WXYZ
from grasp_affordance.models.table import SLIDE_TABLE, Table

SLIDE_XML = Path(__file__).resolve().parents[1] / "assets" / "objects" / "slide.xml"
"""The slide's MJCF file, written from the task spec's geometry."""


@dataclass(frozen=True)
class SlideObject(MJCFObject):
    """Slide: prismatic joint ``Slide_slide`` along world -x, range [0, 0.4] m, damping 1 N s/m, no friction
    loss; handle site ``Slide_handle`` 5 cm above the slider block's centre, in the grip post. The name, the
    joint fields and the source are those of the shipped ``SLIDE_XML`` (not init arguments).

    Moving geoms (body ``Slide_link``, mass 0.148 kg): ``Slide_slider`` (block between the rails) and
    ``Slide_grip`` (the vertical post to grip). Fixed geoms: ``Slide_base`` (plate, ends at x = -0.7),
    ``Slide_rail1`` and ``Slide_rail2``. The link origin is the slider block's centre.
    """

    name: str = field(default="Slide", init=False)
    position: tuple[float, float, float] = (-0.6, -0.5, 0.8)
    """World position [m] of the slide's root body (the paper's deterministic pose)."""
    quat_wxyz: tuple[float, float, float, float] = OBJECT_QUAT_WXYZ
    """World orientation of the root body."""
    table: Table | None = SLIDE_TABLE
    """Slab under the slide."""
    joint_name: str | None = field(default="Slide_slide", init=False)
    joint_kind: str | None = field(default="slide", init=False)
    moving_body_name: str | None = field(default="Slide_link", init=False)
    handle_site_name: str | None = field(default="Slide_handle", init=False)
    joint_range: tuple[float, float] | None = field(default=(0.0, 0.4), init=False)
    source: Path = field(default=SLIDE_XML, init=False)


__all__ = ["SLIDE_XML", "SlideObject"]
