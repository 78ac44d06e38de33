"""The DOOR task's object: robosuite's door without latch, hinge damping 0.1 and no friction loss."""

from __future__ import annotations

from dataclasses import dataclass, field

from robosuite.models.objects import DoorObject as RobosuiteDoor
from robosuite.models.objects import MujocoObject

from grasp_affordance.errors import InputError
from grasp_affordance.models.scene_object import OBJECT_QUAT_WXYZ, SceneObject
from grasp_affordance.models.table import DOOR_TABLE, Table


@dataclass(frozen=True)
class DoorObject(SceneObject):
    """Door on a frame: hinge ``Door_hinge`` about world +z through (-0.455, -0.350), range [0, 0.4] rad (from
    robosuite's door.xml); opening is a pull. The hinge carries the panel body ``Door_door``; the handle site
    ``Door_handle`` is robosuite's, on the grip bar. robosuite prefixes every name with ``Door_``, so the name
    and the joint fields are fixed (not init arguments).

    Moving geoms (panel body and the latch body under it): ``Door_panel``, ``Door_handle_base`` (post),
    ``Door_handle`` (grip bar). Fixed geoms: the frame posts ``Door_r_frame`` (hinge side), ``Door_l_frame``.
    """

    name: str = field(default="Door", init=False)
    position: tuple[float, float, float] = (-0.12, -0.35, 1.1)
    """World position [m] of the door's root body (the paper's deterministic pose)."""
    quat_wxyz: tuple[float, float, float, float] = OBJECT_QUAT_WXYZ
    """World orientation of the root body."""
    table: Table | None = DOOR_TABLE
    """Slab under the door."""
    joint_name: str | None = field(default="Door_hinge", init=False)
    joint_kind: str | None = field(default="hinge", init=False)
    moving_body_name: str | None = field(default="Door_door", init=False)
    handle_site_name: str | None = field(default="Door_handle", init=False)
    joint_range: tuple[float, float] | None = field(default=(0.0, 0.4), init=False)
    damping: float = 0.1
    """Hinge damping [N m s/rad]; overrides the XML's 1 as robosuite's Door task does."""
    frictionloss: float = 0.0
    """Hinge friction loss [N m]; overrides the XML's 1 as robosuite's Door task does."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.damping >= 0 and self.frictionloss >= 0):
            raise InputError(
                f"door damping and frictionloss must be >= 0, got {self.damping!r} and {self.frictionloss!r}"
            )

    def _new_mujoco_object(self, free: bool) -> MujocoObject:
        # The door has its hinge, so it is never loose (mujoco_object refuses that first).
        return RobosuiteDoor(name=self.name, friction=self.frictionloss, damping=self.damping, lock=False)


__all__ = ["DoorObject"]
