"""AntMaze: the maze geometry and its frames, the ant against the spec's table (sec. 5) with D4RL's robot (and
gymnasium's as it comes, which flips under random actions where D4RL's does not), teleported starts, and the
numpy point maze."""

from __future__ import annotations

import ast
import itertools
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from hrl.antmaze import (
    MEDIUM_MAP,
    AntMazeConfig,
    AntMazeTask,
    GoalTask,
    MazeLayout,
    PointMazeConfig,
    PointMazeTask,
    state_xy,
    torso_up_z,
    upside_down,
)

MEDIUM = MazeLayout.medium()


@pytest.fixture(scope="module")
def ant() -> Iterator[AntMazeTask]:
    task = AntMazeTask()
    yield task
    task.close()


# ---------------------------------------------------------------------------------------------------- geometry


def test_medium_map_is_gymnasium_robotics_own() -> None:
    from gymnasium_robotics.envs.maze.maps import MEDIUM_MAZE

    assert [list(r) for r in MEDIUM_MAP] == MEDIUM_MAZE


def test_medium_frame_and_cells() -> None:
    # 26 free cells, as the spec says of MEDIUM_MAZE (counted from the map: 4 + 5 + 3 + 5 + 4 + 5)
    assert len(MEDIUM.free_cells()) == 26 and len(MEDIUM.wall_boxes()) == 64 - 26
    np.testing.assert_allclose(MEDIUM.cell_center_xy(1, 1), [-10, 10])
    np.testing.assert_allclose(MEDIUM.cell_center_xy(6, 6), [10, -10])
    for r, c in itertools.product(range(8), range(8)):
        np.testing.assert_allclose(MEDIUM.cell_center_xy(r, c), [4 * c - 14, 14 - 4 * r])
        assert MEDIUM.cell_of(MEDIUM.cell_center_xy(r, c) + np.array([1.9, -1.9])) == (r, c)
    assert MEDIUM.bounds_xy == (-12.0, -12.0, 12.0, 12.0)
    assert MEDIUM.is_free([-10, 10]) and not MEDIUM.is_free([-2, 10])  # (1, 3) is a wall
    assert not MEDIUM.is_free([-10, 10], margin_m=2.5)  # the start cell's corner walls are 2 m away
    assert not MEDIUM.is_free([30, 0])  # outside the map
    with pytest.raises(InputError, match="outside the map"):
        MEDIUM.cell_of([17, 0])


def test_wall_boxes_cover_the_wall_cells() -> None:
    boxes = MEDIUM.wall_boxes()
    assert np.all(boxes[:, 2] - boxes[:, 0] == 4) and np.all(boxes[:, 3] - boxes[:, 1] == 4)
    centres = (boxes[:, :2] + boxes[:, 2:]) / 2
    assert all(MEDIUM.walls[MEDIUM.cell_of(c)] for c in centres)
    assert not MEDIUM.free_mask(centres).any()


def test_d4rl_frame_round_trip() -> None:
    np.testing.assert_allclose(MEDIUM.from_d4rl_xy([0, 0]), [-10, 10])
    np.testing.assert_allclose(MEDIUM.from_d4rl_xy([20, 20]), [10, -10])
    np.testing.assert_allclose(MEDIUM.to_d4rl_xy([-10, 10]), [0, 0])
    xy = np.random.default_rng(0).uniform(-12, 12, (50, 2))
    np.testing.assert_allclose(MEDIUM.from_d4rl_xy(MEDIUM.to_d4rl_xy(xy)), xy)
    np.testing.assert_allclose(MEDIUM.to_d4rl_xy(xy), np.stack([xy[:, 0] + 10, 10 - xy[:, 1]], axis=1))
    # D4RL's cell (r, c) is at (4c − 4, 4r − 4)
    np.testing.assert_allclose(MEDIUM.to_d4rl_xy(MEDIUM.cell_center_xy(5, 3)), [8, 16])


@pytest.mark.parametrize("layout,margin", [(MEDIUM, 1.0), (MEDIUM, 0.0), (MazeLayout.tiny(), 0.25)])
def test_teleport_sampler_keeps_clear_of_walls(layout: MazeLayout, margin: float) -> None:
    rng = np.random.default_rng(1)
    xy = np.array([layout.sample_free_xy(rng, margin) for _ in range(2000)])
    assert np.all(layout.wall_distance(xy) > margin)
    lo, hi = np.array(layout.bounds_xy[:2]), np.array(layout.bounds_xy[2:])
    assert np.all((xy > lo) & (xy < hi))
    cells = {layout.cell_of(p) for p in xy}
    assert cells == {tuple(c) for c in layout.free_cells()}  # every free cell is covered


def test_teleport_sampler_is_reproducible_and_fails_cleanly() -> None:
    a = MEDIUM.sample_free_xy(np.random.default_rng(3), 1.0)
    np.testing.assert_array_equal(a, MEDIUM.sample_free_xy(np.random.default_rng(3), 1.0))
    with pytest.raises(InputError, match=r"no point 4\.5 m clear"):
        MEDIUM.sample_free_xy(np.random.default_rng(0), 4.5, max_tries=500)
    with pytest.raises(InputError, match="margin_m"):
        MEDIUM.sample_free_xy(np.random.default_rng(0), -1.0)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"cells": ((1, 1, 1), (1, 0, 1))}, "at least 3×3"),
        ({"cells": ((1, 1, 1), (1, 0), (1, 1, 1))}, "rectangular"),
        ({"cells": ((1, 1, 1), (1, 2, 1), (1, 1, 1))}, "only hold 0"),
        ({"cells": ((1, 1, 1), (0, 0, 1), (1, 1, 1))}, "enclosed"),
        ({"cells": ((1, 1, 1), (1, 1, 1), (1, 1, 1))}, "no free cell"),
        ({"cell_size_m": 0.0}, "cell_size_m"),
        ({"d4rl_origin_cell": (1, 3)}, "d4rl_origin_cell"),
    ],
)
def test_bad_layouts_raise(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        MazeLayout(**kwargs)  # type: ignore[arg-type]


def test_importing_the_package_loads_no_simulator() -> None:
    """MuJoCo and gymnasium-robotics are imported inside ``AntMazeTask`` only (a module-level scan: a
    subprocess import would pay for torch, which ``hrl/__init__`` loads)."""
    import hrl.antmaze

    for path in Path(hrl.antmaze.__file__).parent.glob("*.py"):
        for node in ast.parse(path.read_text()).body:
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            heavy = [n for n in names if n.split(".")[0] in ("mujoco", "gymnasium", "gymnasium_robotics")]
            assert not heavy, f"{path.name} imports {heavy} at module level"


# ---------------------------------------------------------------------------------------------------- the ant


def test_ant_matches_the_spec_table(ant: AntMazeTask) -> None:
    assert isinstance(ant, GoalTask)
    assert (ant.state_dim, ant.action_dim, ant.dt) == (29, 8, pytest.approx(0.1))
    np.testing.assert_allclose(ant.start_xy, [-10, 10])
    np.testing.assert_allclose(ant.goal_xy, [10, -10])
    s = ant.reset(np.random.default_rng(0))
    assert s.shape == (29,) and s.dtype == np.float32
    assert np.all(np.abs(state_xy(s) - ant.start_xy) <= 0.1 + 1e-6)  # D4RL's ±0.1 start noise
    assert abs(s[2] - 0.75) <= 0.1 + 1e-6  # torso height
    np.testing.assert_allclose(ant._maze.goal, [10, -10])  # the env's goal carries no noise either
    # a step's state is achieved_goal ⊕ observation, the same numbers as qpos ⊕ qvel
    s1 = ant.step(np.zeros(8))
    obs = ant._maze._get_obs(ant._ant._get_obs())
    np.testing.assert_allclose(s1[:2], obs["achieved_goal"], rtol=1e-6)
    np.testing.assert_allclose(s1[2:], obs["observation"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(s1, ant._state())


def test_default_ant_is_d4rls_robot(ant: AntMazeTask) -> None:
    # D4RL's locomotion/assets/ant.xml: gear 1 with ctrlrange ±30, 0.02 s steps, solref .02 1 and
    # solimp .8 .8 .01 on every geom (walls and floor included); frame skip 5 for its 0.1 s step.
    model = ant.model
    assert model.opt.timestep == pytest.approx(0.02) and ant.dt == pytest.approx(0.1)
    np.testing.assert_array_equal(model.actuator_gear[:, 0], np.ones(8))
    np.testing.assert_array_equal(model.actuator_ctrlrange, np.tile([-30.0, 30.0], (8, 1)))
    np.testing.assert_allclose(model.geom_solimp[:, :3], np.tile([0.8, 0.8, 0.01], (model.ngeom, 1)))
    np.testing.assert_allclose(model.geom_solref, np.tile([0.02, 1.0], (model.ngeom, 1)))
    # the agent's [−1, 1] lands on the motors as ±30 N·m (NormalizedBoxEnv's scaling), clipped beyond
    ant.reset(np.random.default_rng(0))
    ant.step(np.array([1.0, -1.0, 0.5, 0.0, 2.0, -3.0, 0.25, -0.5]))
    np.testing.assert_allclose(ant.data.ctrl, [30.0, -30.0, 15.0, 0.0, 30.0, -30.0, 7.5, -15.0])


def test_torso_up_axis_from_the_quaternion() -> None:
    states = np.zeros((3, 29))
    states[0, 3] = 1.0  # identity: upright
    states[1, 4] = 2.0  # 180° about x, unnormalised: upside down
    states[2, 3:5] = 1.0  # 90° about x: on its side
    np.testing.assert_allclose(torso_up_z(states), [1.0, -1.0, 0.0], atol=1e-12)
    assert upside_down(states).tolist() == [False, True, False]


def _random_action_flips(task: AntMazeTask, starts: int, steps: int) -> list[bool]:
    """Whether the torso turned upside down in each of ``starts`` teleported random-action rollouts."""
    rng = np.random.default_rng(11)
    flipped = []
    for _ in range(starts):
        task.reset_at(MEDIUM.sample_free_xy(rng, task.teleport_margin_m), rng)
        states = np.stack([task.step(rng.uniform(-1, 1, 8)) for _ in range(steps)])
        flipped.append(bool(upside_down(states).any()))
    return flipped


def test_d4rl_ant_stays_upright_under_random_actions_and_gymnasiums_flips(ant: AntMazeTask) -> None:
    # DSC explores with 80 % uniformly random actions. Measured over 20 starts × 300 steps, gymnasium's ant
    # (±150 N·m) was upside down in 87 % of the steps and every start flipped, D4RL's (±30 N·m) never.
    assert not any(_random_action_flips(ant, starts=4, steps=150))
    shipped = AntMazeTask(AntMazeConfig(robot="gymnasium"))
    try:
        assert shipped.dt == pytest.approx(0.1) and shipped.model.actuator_gear[0, 0] == 150.0
        assert sum(_random_action_flips(shipped, starts=4, steps=150)) >= 3
    finally:
        shipped.close()


def test_ant_reset_is_reproducible_and_noisy(ant: AntMazeTask) -> None:
    a = ant.reset(np.random.default_rng(5))
    b = ant.reset(np.random.default_rng(5))
    c = ant.reset(np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    rng = np.random.default_rng(7)
    ant.reset(rng)
    x = [ant.step(rng.uniform(-1, 1, 8)) for _ in range(5)]
    rng2 = np.random.default_rng(7)
    ant.reset(rng2)
    y = [ant.step(rng2.uniform(-1, 1, 8)) for _ in range(5)]
    np.testing.assert_array_equal(x, y)


def test_ant_never_ends_and_moves_under_random_torques(ant: AntMazeTask) -> None:
    rng = np.random.default_rng(2)
    s0 = ant.reset(rng)
    s = s0
    for _ in range(100):  # 10 s: far past anything the env's TimeLimit or goal test would cut
        s = ant.step(rng.uniform(-1, 1, 8))
    assert np.isfinite(s).all() and not np.array_equal(s, s0)
    assert MEDIUM.is_free(state_xy(s).astype(np.float64))


def test_ant_reset_at_teleports(ant: AntMazeTask) -> None:
    rng = np.random.default_rng(4)
    for _ in range(5):
        xy = MEDIUM.sample_free_xy(rng, ant.teleport_margin_m)
        s = ant.reset_at(xy, rng)
        np.testing.assert_allclose(state_xy(s), xy, atol=1e-5)
        np.testing.assert_allclose(ant.data.qpos[:2], xy)
        s1 = ant.step(np.zeros(8))
        assert np.linalg.norm(state_xy(s1) - xy) < 0.3  # it stays there, not thrown out of a wall
    with pytest.raises(InputError, match="not a free point"):
        ant.reset_at([-2.0, 10.0], rng)


def test_ant_bad_input_raises(ant: AntMazeTask) -> None:
    ant.reset(np.random.default_rng(0))
    with pytest.raises(InputError, match="8 finite numbers"):
        ant.step(np.zeros(7))
    with pytest.raises(InputError, match="8 finite numbers"):
        ant.step(np.full(8, np.nan))


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"frame_skip": 0}, "frame_skip"),
        ({"robot": "mujoco"}, "robot"),
        ({"start_qpos_noise": -0.1}, "start_qpos_noise"),
        ({"start_qvel_noise_std": float("nan")}, "start_qvel_noise_std"),
        ({"teleport_margin_m": 2.0}, "teleport_margin_m"),
        ({"start_cell": (1, 3)}, "free cell"),
        ({"goal_cell": (9, 9)}, "free cell"),
        ({"goal_cell": (1, 1)}, "must differ"),
    ],
)
def test_bad_ant_configs_raise(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        AntMazeConfig(**kwargs)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------------- the point


def test_point_walls_block_motion() -> None:
    task = PointMazeTask()
    assert isinstance(task, GoalTask) and (task.state_dim, task.action_dim) == (2, 2)
    rng = np.random.default_rng(0)
    s = task.reset(rng)
    assert np.all(np.abs(s - task.start_xy) <= 0.1 + 1e-6)
    s = task.reset_at([-2.0, 1.3], rng)  # 0.3 m above the wall between start and goal
    np.testing.assert_array_equal(task.step([0, -1]), s)  # 0.5 m down would end in the wall: no move
    np.testing.assert_allclose(task.step([0, -0.3]), [-2.0, 1.15], atol=1e-6)  # 0.15 m is allowed
    np.testing.assert_allclose(task.step([1, 0]), [-1.5, 1.15], atol=1e-6)  # along the wall is free
    for _ in range(200):  # straight at the goal through the wall: stuck
        s = task.step(task.goal_xy - task.xy)
    assert s[1] > 1.0
    rng = np.random.default_rng(1)
    for _ in range(300):  # random walk: never in a wall
        s = task.step(rng.uniform(-1.5, 1.5, 2))
        assert task.layout.is_free(task.xy, task.config.wall_margin_m)
    with pytest.raises(InputError, match="clear of the walls"):
        task.reset_at([-2.0, 0.0], rng)
    with pytest.raises(InputError, match="2 finite numbers"):
        task.step([1.0])


def _toward(xy: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.clip((target - xy) / 0.5, -1, 1)


def test_point_scripted_policy_reaches_the_goal_along_the_corridor() -> None:
    task = PointMazeTask()
    task.reset(np.random.default_rng(0))
    waypoints = [task.layout.cell_center_xy(1, 3), task.layout.cell_center_xy(3, 3), task.goal_xy]
    steps = 0
    for w in waypoints:
        while np.linalg.norm(task.xy - w) > 1e-6 and steps < 100:
            task.step(_toward(task.xy, w))
            steps += 1
    np.testing.assert_allclose(task.xy, task.goal_xy, atol=1e-6)
    assert 24 <= steps <= 26  # the 12 m centre line at 0.5 m a step: three options of horizon 10


def test_point_default_needs_more_than_one_option() -> None:
    """Search over full and half actions (a 0.25 m lattice): after 10 steps the point is still far from the
    goal, after 20 it can be there."""
    task = PointMazeTask()
    task.reset(np.random.default_rng(0))
    actions = [np.array(a) for a in itertools.product((-1, -0.5, 0, 0.5, 1), repeat=2)]
    frontier = {tuple(np.round(task.start_xy, 6))}
    seen = set(frontier)
    closest = []
    for _ in range(20):
        new = set()
        for p in frontier:
            for a in actions:
                task._xy = np.array(p)
                task.step(a)
                q = tuple(np.round(task.xy, 6))
                if q not in seen:
                    seen.add(q)
                    new.add(q)
        frontier = new
        closest.append(min(float(np.linalg.norm(np.array(q) - task.goal_xy)) for q in seen))
    assert closest[9] > 3.0 and closest[19] == pytest.approx(0.0, abs=1e-6)


def test_point_is_deterministic_given_the_rng() -> None:
    def run(seed: int) -> np.ndarray:
        task, rng = PointMazeTask(), np.random.default_rng(seed)
        task.reset(rng)
        return np.array([task.step(rng.uniform(-1, 1, 2)) for _ in range(50)])

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"start_cell": (2, 1)}, "free cell"),
        ({"goal_cell": (1, 1)}, "must differ"),
        ({"max_step_m": 0.0}, "max_step_m"),
        ({"wall_margin_m": 0.0}, "wall_margin_m"),
        ({"start_noise_m": 0.95}, "half a cell"),
        ({"teleport_margin_m": 0.05}, "teleport_margin_m"),
        ({"layout": "tiny"}, "MazeLayout"),
    ],
)
def test_bad_point_configs_raise(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        PointMazeConfig(**kwargs)  # type: ignore[arg-type]


def test_step_before_reset_raises() -> None:
    with pytest.raises(InputError, match="reset"):
        PointMazeTask().step([0.0, 0.0])
