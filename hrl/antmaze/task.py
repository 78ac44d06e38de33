"""Goal-reaching tasks in a maze, as the DSC agent sees them: a state vector whose first two numbers are the
agent's ``(x, y)`` [m, gym frame], continuous actions, a reset at the true start and a teleported reset.

A task never ends an episode and gives no reward: the agent decides what reaching a goal means (tolerance,
budget), so the simulator's own reward and termination are ignored. Two tasks:

- :class:`AntMazeTask`: gymnasium-robotics' ``AntMaze_Medium-v5`` set up like the authors' D4RL
  ``antmaze-medium-play-v0``: D4RL's ant (:mod:`hrl.antmaze.robot`), 29-d state in D4RL order, 0.1 s steps,
  D4RL's start noise.
- :class:`PointMazeTask`: a 2-d point mass in numpy, for fast tests and debugging the agent.
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypeVar, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp_affordance.errors import InputError
from hrl.antmaze.maze import MazeLayout
from hrl.antmaze.robot import ANT_ROBOTS, STEP_FRAME_SKIP, AntRobot, d4rl_ant_xml

ANT_ENV_ID = "AntMaze_Medium-v5"
"""The gymnasium-robotics env the ant task wraps."""
ANT_STATE_DIM = 29
"""D4RL's ant state: qpos (x, y, z, quaternion w x y z, 8 joint angles) ⊕ qvel (6 torso, 8 joints)."""
ANT_ACTION_DIM = 8
"""Hip and ankle torques of the four legs, each in [−1, 1] (scaled onto the motors' control range)."""
_NEVER = 10**9
"""A ``max_episode_steps`` no run reaches: the task never truncates (the agent counts its own budget)."""

ScalarT = TypeVar("ScalarT", bound=np.generic)


@runtime_checkable
class GoalTask(Protocol):
    """What the DSC agent programs against: a maze, a start, a goal, and a simulator it resets and steps."""

    @property
    def state_dim(self) -> int:
        """Length of a state vector (29 for the ant, 2 for the point); ``(x, y)`` are its first two numbers."""

    @property
    def action_dim(self) -> int:
        """Length of an action vector; every component is in [−1, 1]."""

    @property
    def layout(self) -> MazeLayout:
        """The maze the agent moves in (gym frame)."""

    @property
    def start_xy(self) -> NDArray[np.float64]:
        """The true start ``(2,)`` [m], before the start noise."""

    @property
    def goal_xy(self) -> NDArray[np.float64]:
        """The task goal ``(2,)`` [m]."""

    def reset(self, rng: np.random.Generator) -> NDArray[np.float32]:
        """Put the agent at the true start with the start noise drawn from ``rng``; the state ``(state_dim,)``."""

    def reset_at(self, xy: NDArray[Any], rng: np.random.Generator) -> NDArray[np.float32]:
        """``reset``, then place the agent at ``xy`` [m] (a teleported training start); the state."""

    def step(self, action: NDArray[Any]) -> NDArray[np.float32]:
        """Apply ``action (action_dim,)`` for one step; the next state. The task never ends an episode."""

    def close(self) -> None:
        """Release the simulator."""


def state_xy(states: NDArray[ScalarT]) -> NDArray[ScalarT]:
    """The agent's ``(x, y)`` [m] of states ``(..., state_dim)`` of either task: ``(..., 2)`` (a view)."""
    return states[..., :2]


def _action(action: ArrayLike, dim: int) -> NDArray[np.float64]:
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (dim,) or not np.isfinite(a).all():
        raise InputError(f"an action must be {dim} finite numbers in [-1, 1], got shape {a.shape}: {a!r}")
    return np.clip(a, -1.0, 1.0)


def _check_cells(layout: MazeLayout, start_cell: tuple[int, int], goal_cell: tuple[int, int]) -> None:
    rows, cols = layout.shape
    for what, cell in (("start_cell", start_cell), ("goal_cell", goal_cell)):
        r, c = cell
        if not (0 <= r < rows and 0 <= c < cols) or layout.walls[r, c]:
            free = ", ".join(f"({a}, {b})" for a, b in layout.free_cells()[:6])
            raise InputError(f"{what} {cell} must be a free cell of the maze (e.g. {free}, ...)")
    if start_cell == goal_cell:
        raise InputError(f"start_cell and goal_cell must differ, both are {start_cell}")


def _nonnegative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{name} must be a finite number >= 0, got {value}")


# --------------------------------------------------------------------------------------------------------------
# The ant


@dataclass(frozen=True)
class AntMazeConfig:
    """``AntMaze_Medium-v5`` as the authors' D4RL ``antmaze-medium-play-v0``.

    There is no seed: every random draw (the start noise, and the seed of the env's own generator, which
    draws nothing once its position noise is off) comes from the ``rng`` passed to ``reset``, so a task is
    reproducible given that generator.
    """

    robot: AntRobot = "d4rl"
    """The ant: ``d4rl``, D4RL's (the authors': at most ±30 N·m, 0.02 s MuJoCo steps, softer contacts), or
    ``gymnasium``, gymnasium-robotics' as it comes (±150 N·m, 0.01 s), kept for comparison and for the runs
    made with it. Under uniformly random actions, 20 teleported starts × 300 steps, gymnasium's torso was
    upside down in 87 % of the steps and every start flipped (after a median of 30.5 steps), none upright again
    by the end; D4RL's never flipped, nor in 20 × 1000 steps."""
    frame_skip: int | None = None
    """MuJoCo steps per task step; ``None`` is replaced by the robot's own that make D4RL's 0.1 s step
    (``d4rl`` 5 × 0.02 s, ``gymnasium`` 10 × 0.01 s), so a 1000-step budget and H = 200 mean the same simulated
    time as in the paper. It is stored as that number: ``dataclasses.replace`` with another robot keeps it."""
    start_qpos_noise: float = 0.1
    """Half-width of the uniform noise added to every qpos coordinate at ``reset`` (D4RL's ant: 0.1) [m, rad;
    the quaternion's four numbers are perturbed unnormalised, as D4RL does; MuJoCo renormalises them]."""
    start_qvel_noise_std: float = 0.1
    """Standard deviation of the normal noise added to every qvel coordinate at ``reset`` (D4RL: 0.1)
    [m/s, rad/s]."""
    teleport_margin_m: float = 1.0
    """Smallest distance [m] from a teleported start to a wall block. The ant's feet reach 0.86 m along x and y
    from the torso centre at the reset pose (1.21 m along the leg diagonal). Measured over 300 teleports each:
    with no margin (the authors' D4RL code rejected only points inside a block) 40 % start with a leg in a wall
    (up to 0.91 m deep), with 0.5 m 23 %, with 1.0 m 0.3 % (a foot grazing a convex wall corner, < 0.07 m).
    Larger margins shrink the 4 m corridors the starts cover."""
    start_cell: tuple[int, int] = (1, 1)
    """Cell ``(r, c)`` of the true start: (1, 1), centre (−10, 10) m (D4RL's (0, 0))."""
    goal_cell: tuple[int, int] = (6, 6)
    """Cell ``(r, c)`` of the task goal: (6, 6), centre (10, −10) m (D4RL's (20, 20) before its goal noise)."""

    def __post_init__(self) -> None:
        if self.robot not in ANT_ROBOTS:
            raise InputError(f"robot {self.robot!r} unknown; valid: {', '.join(ANT_ROBOTS)}")
        if self.frame_skip is None:
            object.__setattr__(self, "frame_skip", STEP_FRAME_SKIP[self.robot])  # stored as the number used
        if not (isinstance(self.frame_skip, int) and self.frame_skip >= 1):
            raise InputError(
                f"frame_skip must be an integer >= 1 or None (the robot's 0.1 s step), got {self.frame_skip}"
            )
        _nonnegative("start_qpos_noise", self.start_qpos_noise)
        _nonnegative("start_qvel_noise_std", self.start_qvel_noise_std)
        layout = MazeLayout.medium()
        if not (
            math.isfinite(self.teleport_margin_m) and 0 <= self.teleport_margin_m < layout.cell_size_m / 2
        ):
            raise InputError(
                f"teleport_margin_m must be in [0, {layout.cell_size_m / 2}) m, got {self.teleport_margin_m}"
            )
        _check_cells(layout, self.start_cell, self.goal_cell)


def _import_gymnasium_robotics() -> Any:
    """``gymnasium_robotics``, imported without its import-time notice (printed on stderr) or warnings."""
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import gymnasium_robotics
    except ImportError as exc:
        raise InputError(
            f"the ant maze needs gymnasium-robotics 1.4.2 (pip install -e '.[hrl]'): {exc}"
        ) from None
    return gymnasium_robotics


class AntMazeTask:
    """The ant in the medium maze: state = ``achieved_goal`` (x, y) ⊕ ``observation`` (27) = qpos ⊕ qvel, D4RL's
    29-d order (the authors' ``expose_all_qpos`` state), float32; actions ``(8,)`` in [−1, 1], scaled onto the
    motors' control range as D4RL's ``NormalizedBoxEnv`` did (×30 N·m for D4RL's ant); one step is ``dt`` =
    0.1 s with the default frame skip.

    The env's own reset noise (±1 m on start and goal) is switched off; the start gets D4RL's noise instead and
    the goal is the goal cell's centre exactly. The env is stepped unwrapped (no TimeLimit, no order or
    passive checks), and its reward and termination are ignored.
    """

    def __init__(self, config: AntMazeConfig | None = None) -> None:
        self.config = config or AntMazeConfig()
        robotics = _import_gymnasium_robotics()
        import gymnasium as gym

        gym.register_envs(robotics)
        self.layout = MazeLayout.medium()
        settings: dict[str, Any] = {
            "continuing_task": False,
            "include_cfrc_ext_in_observation": False,
            "frame_skip": self.config.frame_skip,
            "max_episode_steps": _NEVER,
            "disable_env_checker": True,
        }
        if self.config.robot == "gymnasium":
            self._env = gym.make(ANT_ENV_ID, **settings)
        else:
            # The maze env reads the robot's file once, while it is built, so the file need not outlive make.
            with tempfile.TemporaryDirectory() as tmp:
                xml = Path(tmp) / "ant_d4rl.xml"
                xml.write_text(d4rl_ant_xml())
                self._env = gym.make(ANT_ENV_ID, xml_file=str(xml), **settings)
        self._maze: Any = cast(Any, self._env.unwrapped)  # gymnasium-robotics is untyped
        # Not a make-kwarg (passing it crashes): an attribute read at every reset.
        self._maze.position_noise_range = 0.0
        self._ant: Any = self._maze.ant_env
        self.model: Any = self._ant.model
        """The MuJoCo model (``mujoco.MjModel``) of the maze with the ant."""
        self.data: Any = self._ant.data
        """The MuJoCo data (``mujoco.MjData``) the task steps (the env keeps this one object)."""
        if tuple(map(tuple, self._maze.maze.maze_map)) != self.layout.cells:
            raise InputError(
                f"{ANT_ENV_ID}'s map differs from MazeLayout.medium(); install gymnasium-robotics 1.4.2"
            )
        model = self.model
        if (model.nq, model.nv, model.nu) != (15, 14, ANT_ACTION_DIM):
            raise InputError(
                f"{ANT_ENV_ID} has nq, nv, nu = {model.nq}, {model.nv}, {model.nu}, not the ant's 15, 14, 8; "
                "install gymnasium-robotics 1.4.2"
            )
        self.state_dim = ANT_STATE_DIM
        self.action_dim = ANT_ACTION_DIM
        self.start_xy = self.layout.cell_center_xy(*self.config.start_cell)
        self.goal_xy = self.layout.cell_center_xy(*self.config.goal_cell)
        self.teleport_margin_m = self.config.teleport_margin_m
        self.dt = float(self._ant.dt)
        """Seconds of simulated time per ``step`` (frame skip × the robot's MuJoCo time step)."""
        # An action a in [−1, 1] drives the motors with centre + half · a, as D4RL's NormalizedBoxEnv did (for
        # gymnasium's ±1 range that is a itself).
        low, high = self.model.actuator_ctrlrange.T.astype(np.float64)
        self._ctrl_centre, self._ctrl_half = (high + low) / 2, (high - low) / 2
        self._options = {"reset_cell": list(self.config.start_cell), "goal_cell": list(self.config.goal_cell)}
        self._was_reset = False

    def _state(self) -> NDArray[np.float32]:
        # qpos ⊕ qvel is exactly achieved_goal ⊕ observation without contact forces (a test checks it)
        return np.concatenate([self._ant.data.qpos, self._ant.data.qvel]).astype(np.float32)

    def reset(self, rng: np.random.Generator) -> NDArray[np.float32]:
        """The ant at ``start_xy`` with D4RL's start noise on qpos and qvel; the 29-d state."""
        self._maze.reset(seed=int(rng.integers(2**31)), options=self._options)
        qpos = self._ant.data.qpos.copy()
        qvel = self._ant.data.qvel.copy()
        qpos += rng.uniform(-self.config.start_qpos_noise, self.config.start_qpos_noise, qpos.shape)
        qvel += rng.normal(0.0, self.config.start_qvel_noise_std, qvel.shape)
        self._ant.set_state(qpos, qvel)
        self._was_reset = True
        return self._state()

    def reset_at(self, xy: ArrayLike, rng: np.random.Generator) -> NDArray[np.float32]:
        """``reset``, then move the torso to ``xy`` [m] (qpos[:2]; pose, height and velocities keep their
        start noise); an ``InputError`` if ``xy`` is inside a wall block."""
        p = np.asarray(xy, dtype=np.float64)
        if not self.layout.is_free(p):
            raise InputError(f"cannot teleport the ant to {p!r}: not a free point of the maze")
        self.reset(rng)
        qpos = self._ant.data.qpos.copy()
        qpos[:2] = p
        self._ant.set_state(qpos, self._ant.data.qvel.copy())
        return self._state()

    def step(self, action: ArrayLike) -> NDArray[np.float32]:
        """One step of ``dt`` seconds with ``action (8,)`` (clipped to [−1, 1], then scaled onto the control
        range); the next state."""
        if not self._was_reset:
            raise InputError("call reset() or reset_at() before step()")
        ctrl = self._ctrl_centre + self._ctrl_half * _action(action, ANT_ACTION_DIM)
        obs, *_ = self._maze.step(ctrl)
        return np.concatenate([obs["achieved_goal"], obs["observation"]]).astype(np.float32)

    def close(self) -> None:
        """Close the env."""
        self._env.close()


# --------------------------------------------------------------------------------------------------------------
# The point


@dataclass(frozen=True)
class PointMazeConfig:
    """A point mass that moves ``max_step_m · action`` per step in a maze (numpy only).

    Default numbers: the U-turn :meth:`MazeLayout.tiny` (2 m cells), start (−2, 2) and goal (−2, −2), 4 m
    apart through the wall, 12 m apart along the corridor's centre line. The point must go from x ≈ −2 to beyond
    x = 1.1, down past the wall and back, at ≤ 0.5 m per axis per step: a search over actions on a 0.25 m lattice
    finds it still 3.25 m from the goal after 10 steps and within 0.5 m after 16. So one option of horizon 10
    cannot get from start to goal, two can (with near-optimal moves), three comfortably (the centre line is 24
    steps).
    """

    layout: MazeLayout = field(default_factory=MazeLayout.tiny)
    """The maze."""
    start_cell: tuple[int, int] = (1, 1)
    """Cell ``(r, c)`` whose centre is the true start."""
    goal_cell: tuple[int, int] = (3, 1)
    """Cell ``(r, c)`` whose centre is the task goal."""
    max_step_m: float = 0.5
    """Displacement per step at full action, per axis [m] (a diagonal step moves 0.71 m)."""
    wall_margin_m: float = 0.1
    """A step is refused (the point stays where it is) when its straight path would come within this distance
    of a wall [m]; > 0, as the path is checked at points this far apart, which then can never cross a wall."""
    start_noise_m: float = 0.1
    """Half-width of the uniform noise on each start coordinate at ``reset`` [m] (like the ant's 0.1)."""
    teleport_margin_m: float = 0.25
    """Smallest wall distance of a teleported start [m] (>= ``wall_margin_m``, so the point can move off it)."""

    def __post_init__(self) -> None:
        if not isinstance(self.layout, MazeLayout):
            raise InputError(f"layout must be a MazeLayout, got {type(self.layout).__name__}")
        _check_cells(self.layout, self.start_cell, self.goal_cell)
        if not (math.isfinite(self.max_step_m) and self.max_step_m > 0):
            raise InputError(f"max_step_m must be a finite distance > 0 [m], got {self.max_step_m}")
        half = self.layout.cell_size_m / 2
        if not (math.isfinite(self.wall_margin_m) and 0 < self.wall_margin_m < half):
            raise InputError(
                f"wall_margin_m must be in (0, {half}) m (half a cell), got {self.wall_margin_m}"
            )
        _nonnegative("start_noise_m", self.start_noise_m)
        if self.start_noise_m + self.wall_margin_m >= half:
            raise InputError(
                f"start_noise_m + wall_margin_m must stay below half a cell ({half} m) so a noisy start is free, "
                f"got {self.start_noise_m} + {self.wall_margin_m}"
            )
        if not (
            math.isfinite(self.teleport_margin_m) and self.wall_margin_m <= self.teleport_margin_m < half
        ):
            raise InputError(
                f"teleport_margin_m must be in [wall_margin_m, {half}) = [{self.wall_margin_m}, {half}) m, "
                f"got {self.teleport_margin_m}"
            )


class PointMazeTask:
    """A point at ``(x, y)`` [m]: state = xy (float32, ``(2,)``); action ``(2,)`` in [−1, 1] moves it by
    ``max_step_m · action``, unless the move's path comes within ``wall_margin_m`` of a wall, in which case it
    does not move at all (no sliding along the wall: simpler, and a policy learns to aim off the wall).
    Deterministic given the ``rng`` of ``reset``."""

    state_dim = 2
    action_dim = 2

    def __init__(self, config: PointMazeConfig | None = None) -> None:
        self.config = config or PointMazeConfig()
        self.layout = self.config.layout
        self.start_xy = self.layout.cell_center_xy(*self.config.start_cell)
        self.goal_xy = self.layout.cell_center_xy(*self.config.goal_cell)
        self.teleport_margin_m = self.config.teleport_margin_m
        self._xy: NDArray[np.float64] | None = None

    @property
    def xy(self) -> NDArray[np.float64]:
        """Where the point is now [m], ``(2,)`` (a copy)."""
        if self._xy is None:
            raise InputError("call reset() or reset_at() first")
        return self._xy.copy()

    def reset(self, rng: np.random.Generator) -> NDArray[np.float32]:
        """The point at ``start_xy`` plus uniform noise of ±``start_noise_m`` per axis; the state."""
        n = self.config.start_noise_m
        self._xy = self.start_xy + rng.uniform(-n, n, 2)
        return self._xy.astype(np.float32)

    def reset_at(self, xy: ArrayLike, rng: np.random.Generator) -> NDArray[np.float32]:
        """``reset``, then put the point at ``xy`` [m]; an ``InputError`` if ``xy`` is within ``wall_margin_m``
        of a wall (the point could not be there)."""
        p = np.asarray(xy, dtype=np.float64)
        if not self.layout.is_free(p, self.config.wall_margin_m):
            raise InputError(
                f"cannot put the point at {p!r}: not {self.config.wall_margin_m} m clear of the walls"
            )
        self.reset(rng)
        self._xy = p.copy()
        return self._xy.astype(np.float32)

    def step(self, action: ArrayLike) -> NDArray[np.float32]:
        """Move by ``max_step_m · clip(action, −1, 1)`` unless the path nears a wall; the next state."""
        if self._xy is None:
            raise InputError("call reset() or reset_at() before step()")
        delta = self.config.max_step_m * _action(action, 2)
        margin = self.config.wall_margin_m
        # Points at most `margin` apart, each more than `margin` from the walls: every point between two of
        # them is then more than margin/2 from the walls (distance is 1-Lipschitz), so no step crosses a wall.
        n = max(1, math.ceil(float(np.hypot(*delta)) / margin))
        path = self._xy + np.arange(1, n + 1)[:, None] / n * delta
        if self.layout.free_mask(path, margin).all():
            self._xy = path[-1]
        return self._xy.astype(np.float32)

    def close(self) -> None:
        """Nothing to release."""


__all__ = [
    "ANT_ACTION_DIM",
    "ANT_ENV_ID",
    "ANT_STATE_DIM",
    "AntMazeConfig",
    "AntMazeTask",
    "GoalTask",
    "PointMazeConfig",
    "PointMazeTask",
    "state_xy",
]
