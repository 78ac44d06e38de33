"""Hierarchical-RL experiments (FourRooms, Montezuma, AntMaze) built on grasp_affordance's learners."""
