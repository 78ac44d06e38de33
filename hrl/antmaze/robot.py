"""The ant's MJCF: gymnasium's ``ant.xml`` as it comes, or edited into D4RL's ant (the one the authors' maze used),
and the torso's orientation read from a state.

D4RL's ``locomotion/assets/ant.xml`` is gymnasium's ant with three physical differences, each applied here:
the time step (0.02 s against 0.01 s), the contact softness of every geom (``solref=".02 1"
solimp=".8 .8 .01"`` against MuJoCo's defaults, ``solimp="0.9 0.95 0.001"``) and the motors (gear 1 with
``ctrlrange`` ±30, so at most ±30 N·m, against gear 150 with ±1, so ±150 N·m). The rest (bodies, joints and
their ranges, armature, damping, friction, density, RK4) is the same; colours and the camera are left as they
are. D4RL's agent acted in [−1, 1] through ``NormalizedBoxEnv``, which scales an action onto the control range;
:class:`~hrl.antmaze.task.AntMazeTask` does the same, so the agent's actions are in [−1, 1] with either ant.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.errors import InputError

AntRobot = Literal["d4rl", "gymnasium"]
ANT_ROBOTS: tuple[AntRobot, ...] = ("d4rl", "gymnasium")
D4RL_TIMESTEP_S = 0.02
"""D4RL's MuJoCo time step [s] (gymnasium's ant: 0.01)."""
D4RL_TORQUE_NM = 30.0
"""D4RL's largest motor torque [N·m]: gear 1, ``ctrlrange`` ±30 (gymnasium's ant: gear 150 × ±1)."""
D4RL_SOLREF = ".02 1"
"""D4RL's contact ``solref`` of every geom (MuJoCo's default, written out in D4RL's file)."""
D4RL_SOLIMP = ".8 .8 .01"
"""D4RL's contact ``solimp`` of every geom: softer than MuJoCo's default ``0.9 0.95 0.001``."""
STEP_FRAME_SKIP: dict[AntRobot, int] = {"d4rl": 5, "gymnasium": 10}
"""MuJoCo steps per task step that make D4RL's 0.1 s step with each ant's time step (D4RL's own frame skip is
5; gymnasium's default, 5, would give 0.05 s)."""


def d4rl_ant_xml() -> str:
    """The MJCF text of D4RL's ant, made from gymnasium's ``ant.xml`` (see the module notes)."""
    from gymnasium.envs.mujoco import ant_v5

    # The file gymnasium-robotics' AntMaze_*-v5 loads by default.
    source = os.path.join(os.path.dirname(ant_v5.__file__), "assets", "ant.xml")
    root = ET.parse(source).getroot()
    option, geom_default = root.find("option"), root.find("default/geom")
    motors = root.findall("actuator/motor")
    if option is None or geom_default is None or len(motors) != 8:
        raise InputError(
            f"{source} is not the ant these edits are for (no option, default geom or 8 motors); "
            "install gymnasium 1.x with gymnasium-robotics 1.4.2"
        )
    option.set("timestep", str(D4RL_TIMESTEP_S))
    geom_default.set("solref", D4RL_SOLREF)
    geom_default.set("solimp", D4RL_SOLIMP)
    for motor in motors:
        motor.set("gear", "1")
        motor.set("ctrlrange", f"{-D4RL_TORQUE_NM} {D4RL_TORQUE_NM}")
    return ET.tostring(root, encoding="unicode")


def torso_up_z(states: NDArray[Any]) -> NDArray[np.float64]:
    """The world z component of the torso's up axis, ``(...)`` for ant states ``(..., 29)``: 1 upright,
    −1 upside down. The quaternion (w, x, y, z) at state indices 3-6 is normalised first (start noise perturbs
    it unnormalised)."""
    q = np.asarray(states, dtype=np.float64)[..., 3:7]
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.asarray((w * w - x * x - y * y + z * z) / np.sum(q * q, axis=-1))


def upside_down(states: NDArray[Any]) -> NDArray[np.bool_]:
    """True where the torso's up axis points below the horizon, ``(...)`` for ant states ``(..., 29)``."""
    return torso_up_z(states) < 0.0


__all__ = [
    "ANT_ROBOTS",
    "D4RL_SOLIMP",
    "D4RL_SOLREF",
    "D4RL_TIMESTEP_S",
    "D4RL_TORQUE_NM",
    "STEP_FRAME_SKIP",
    "AntRobot",
    "d4rl_ant_xml",
    "torso_up_z",
    "upside_down",
]
