"""AntMaze medium for Robust DSC with the IVF: the maze as data, the ant's MJCF (D4RL's, or gymnasium's as it
comes), and goal-reaching tasks (the gymnasium-robotics maze set up like the authors' D4RL env, and a numpy
point mass). Importing it is cheap: MuJoCo and gymnasium-robotics are loaded only when an :class:`AntMazeTask`
is built."""

from hrl.antmaze.maze import MEDIUM_CELL_M, MEDIUM_MAP, TINY_CELL_M, TINY_MAP, MazeLayout
from hrl.antmaze.robot import ANT_ROBOTS, AntRobot, torso_up_z, upside_down
from hrl.antmaze.task import (
    ANT_ACTION_DIM,
    ANT_ENV_ID,
    ANT_STATE_DIM,
    AntMazeConfig,
    AntMazeTask,
    GoalTask,
    PointMazeConfig,
    PointMazeTask,
    state_xy,
)

__all__ = [
    "ANT_ACTION_DIM",
    "ANT_ENV_ID",
    "ANT_ROBOTS",
    "ANT_STATE_DIM",
    "MEDIUM_CELL_M",
    "MEDIUM_MAP",
    "TINY_CELL_M",
    "TINY_MAP",
    "AntMazeConfig",
    "AntMazeTask",
    "AntRobot",
    "GoalTask",
    "MazeLayout",
    "PointMazeConfig",
    "PointMazeTask",
    "state_xy",
    "torso_up_z",
    "upside_down",
]
