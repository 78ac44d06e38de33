"""``TactilePandaGripper``: robosuite's Panda gripper plus the paper's two fingertip force sensors.

robosuite 1.5's Panda gripper only has the wrist force/torque sensors; the paper's fork added a site and a
MuJoCo ``force`` sensor in each fingertip body (the body holding the finger pad). Each sensor reports the
force the tip subtree (pad contacts plus the 10 g tip's weight and inertia) exerts on the finger, in the site
frame. Registered with robosuite's gripper factory under the class name, so envs can ask for it by name.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from robosuite.models.grippers import PandaGripper, register_gripper
from robosuite.utils.mjcf_utils import find_elements

TACTILE_GRIPPER_NAME = "TactilePandaGripper"
"""Name to pass as robosuite ``gripper_types``."""

# (fingertip body, site, sensor, site offset [m] in the fingertip body)
_TIPS = (
    ("finger_joint1_tip", "left_tip_site", "left_tip_force", "0.01 -0.015 -0.015"),
    ("finger_joint2_tip", "right_tip_site", "right_tip_force", "0.01 0.015 -0.015"),
)
_TIP_SITE_QUAT = "0 0 0 1"
"""Both sites are turned 180 deg about z, as in the fork."""


@register_gripper
class TactilePandaGripper(PandaGripper):  # type: ignore[misc]
    """Panda gripper with sites ``{prefix}left_tip_site`` / ``right_tip_site`` and force sensors
    ``{prefix}left_tip_force`` / ``right_tip_force`` (prefix e.g. ``gripper0_right_``)."""

    def __init__(self, idn: int | str = 0) -> None:
        super().__init__(idn=idn)
        sensors = self.root.find("sensor")
        if sensors is None:
            sensors = ET.SubElement(self.root, "sensor")
        for body_name, site, sensor, pos in _TIPS:
            body = find_elements(
                root=self.worldbody,
                tags="body",
                attribs={"name": self.naming_prefix + body_name},
                return_first=True,
            )
            ET.SubElement(
                body,
                "site",
                name=self.naming_prefix + site,
                pos=pos,
                quat=_TIP_SITE_QUAT,
                size="0.002",
                rgba="1 0 0 0",
                group="1",
            )
            ET.SubElement(sensors, "force", name=self.naming_prefix + sensor, site=self.naming_prefix + site)
            self._sites.append(site)
            self._sensors.append(sensor)


__all__ = ["TACTILE_GRIPPER_NAME", "TactilePandaGripper"]
