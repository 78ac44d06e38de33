"""The lean arm controller against robosuite's own: same torques, same trajectories (layer 3)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

from grasp_affordance.envs import (
    FORK_TORQUE_RATE_LIMIT,
    TASK_ENVS,
    TASK_NAMES,
    ArticulatedEnv,
    ControllerConfig,
    EnvConfig,
    TorqueRateLimiter,
)
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet

CANDIDATES = {task: CandidateSet.load(f"candidates/{task}.npz") for task in TASK_NAMES}


def make(task: str, backend: str, rate_limit: bool = True) -> ArticulatedEnv:
    limit = FORK_TORQUE_RATE_LIMIT if rate_limit else None
    return TASK_ENVS[task](EnvConfig(controller=ControllerConfig(backend=backend, torque_rate_limit=limit)))


@pytest.fixture(scope="module", params=TASK_NAMES)
def reference_env(request: pytest.FixtureRequest) -> Iterator[ArticulatedEnv]:
    env = make(request.param, "robosuite", rate_limit=False)
    yield env
    env.close()


def random_state(env: ArticulatedEnv, rng: np.random.Generator) -> np.ndarray:
    """A random arm configuration and velocity, finger and object state; returns a nullspace target."""
    model, data = env.sim.model._model, env.sim.data._data
    lo, hi = env.arm_limits_rad[:, 0], env.arm_limits_rad[:, 1]
    data.qpos[env.arm_qpos_adr] = rng.uniform(lo + 0.2, hi - 0.2)
    data.qpos[env.finger_qpos_adr] = rng.uniform(0.0, 0.04) * np.array([1.0, -1.0])
    data.qvel[:] = rng.normal(0.0, 0.5, size=model.nv)
    obj_lo, obj_hi = env.obj.joint_range or (0.0, 0.0)
    data.qpos[env.reader.object_qpos_adr] = rng.uniform(obj_lo, obj_hi)
    mujoco.mj_forward(model, data)
    return rng.uniform(lo + 0.2, hi - 0.2)


def test_torques_equal_robosuites_on_random_states_and_actions(reference_env: ArticulatedEnv) -> None:
    env = reference_env
    rng = np.random.default_rng(7)
    arm = env.robots[0]
    controller = arm.part_controllers["right"]
    data = env.sim.data._data
    worst = 0.0
    for _ in range(50):
        q0 = random_state(env, rng)
        action = env.config.controller.to_robosuite(rng.uniform(-1.0, 1.0, 13))
        controller.update_initial_joints(q0)
        arm.control(action, policy_step=True)
        expected = np.array(controller.torques)
        applied = data.ctrl[env.osc.actuators].copy()

        env.osc.reset(data, q0)
        env.osc.set_goal(data, action)
        got = env.osc.torques(data).copy()
        worst = max(worst, float(np.linalg.norm(got - expected) / np.linalg.norm(expected)))
        # 1e-9 relative to the torque vector's size: a single small entry of it carries the rounding of the
        # whole 7x7 solve (2.6e-9 of one entry, 2.9e-10 of the vector, with numpy 2.4's and scipy 1.17's
        # LAPACK builds), so an entry-wise relative bound would test the LAPACK build, not the control law.
        np.testing.assert_allclose(
            np.clip(got, env.osc.ctrl_low, env.osc.ctrl_high),
            applied,
            rtol=0,
            atol=1e-9 * np.linalg.norm(expected),
        )
    assert worst < 1e-9


HOME = np.array([0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])
"""An arm configuration well clear of every task's object and table."""


def rollout(env: ArticulatedEnv, start: np.ndarray, actions: np.ndarray, perturb: float = 0.0) -> np.ndarray:
    """``qpos, qvel, ctrl`` after each of ``actions`` from ``start`` (plus ``perturb`` on one joint velocity)."""
    env.start_episode(start)
    data = env.sim.data._data
    data.qvel[0] += perturb
    states = []
    for a in actions:
        env.act(a)
        states.append(np.concatenate([data.qpos, data.qvel, data.ctrl]))
    return np.array(states)


@pytest.mark.parametrize("task", TASK_NAMES)
@pytest.mark.parametrize("rate_limit", [True, False])
def test_free_space_trajectories_equal_robosuites_over_100_steps(task: str, rate_limit: bool) -> None:
    rng = np.random.default_rng(3)
    actions = np.clip(rng.normal(0.0, 0.3, size=(100, 13)), -1.0, 1.0)
    actions[:, 12] = -1.0
    lean, ref = (rollout(make(task, b, rate_limit), HOME, actions) for b in ("lean", "robosuite"))
    np.testing.assert_allclose(lean, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_in_contact_trajectories_follow_robosuites_as_closely_as_the_physics_allows(task: str) -> None:
    # Gripping the object, MuJoCo's contact solver (Newton, stopped at tolerance 1e-8) turns differences of
    # 1e-12 into jumps of up to ~1e-4 at contact events: robosuite's controller against itself with one joint
    # velocity perturbed by 1e-12 shows the same. The lean controller stays as close as that.
    candidates = CANDIDATES[task]
    start = candidates.qpos[int(np.flatnonzero(candidates.on_moving_part)[0])]
    rng = np.random.default_rng(3)
    actions = np.clip(rng.normal(0.0, 0.3, size=(100, 13)), -1.0, 1.0)
    actions[:, 12] = 1.0
    reference = make(task, "robosuite")
    ref = rollout(reference, start, actions)
    own = np.abs(rollout(reference, start, actions, perturb=1e-12) - ref).max()
    lean = np.abs(rollout(make(task, "lean"), start, actions) - ref).max()
    assert lean <= max(10.0 * own, 1e-8), (lean, own)
    assert lean < 1e-3


def test_rate_limiter_caps_the_change_then_clips() -> None:
    limiter = TorqueRateLimiter([10.0, 5.0], [-80.0, -12.0], [80.0, 12.0])
    limiter.reset([0.0, 11.0])
    np.testing.assert_allclose(limiter(np.array([100.0, -100.0])), [10.0, 6.0])
    np.testing.assert_allclose(limiter(np.array([100.0, 100.0])), [20.0, 11.0])
    limiter.reset([79.0, 0.0])
    np.testing.assert_allclose(limiter(np.array([100.0, 0.0])), [80.0, 0.0])
    with pytest.raises(InputError, match="must match"):
        TorqueRateLimiter([1.0], [0.0, 0.0], [1.0, 1.0])


def test_the_rate_limit_bounds_every_substep_of_the_lean_controller() -> None:
    env = make("lever", "lean")
    env.start_episode(CANDIDATES["lever"].qpos[0])
    data = env.sim.data._data
    limit = np.array(FORK_TORQUE_RATE_LIMIT)
    previous = data.ctrl[env.osc.actuators].copy()
    rng = np.random.default_rng(0)
    model = env.sim.model._model
    env.osc.set_goal(data, env.config.controller.to_robosuite(rng.uniform(-1, 1, 13)))
    for _ in range(50):
        mujoco.mj_step1(model, data)
        ctrl = env.osc.apply(data).copy()
        assert np.all(np.abs(ctrl - previous) <= limit + 1e-12)
        previous = ctrl
        mujoco.mj_step2(model, data)
    env.close()


def test_controller_config_rejects_bad_settings() -> None:
    with pytest.raises(InputError, match="backend"):
        ControllerConfig(backend="fast")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="7 positive numbers"):
        ControllerConfig(torque_rate_limit=(1.0, 2.0))
    with pytest.raises(InputError, match="7 positive numbers"):
        ControllerConfig(torque_rate_limit=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -1.0))


def test_compiled_models_are_cached_by_content_and_load_identically(tmp_path: Path) -> None:
    from grasp_affordance.envs.compiled_model import compile_model, model_key

    mesh = tmp_path / "tetra.obj"
    mesh.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    xml = (
        f'<mujoco><asset><mesh name="m" file="{mesh}"/></asset><worldbody><body><freejoint/>'
        '<geom type="mesh" mesh="m"/></body></worldbody></mujoco>'
    )
    first = compile_model(xml, tmp_path / "cache")
    assert len(list((tmp_path / "cache").glob("*.mjb"))) == 1
    again = compile_model(xml, tmp_path / "cache")
    assert again.nbody == first.nbody and np.array_equal(again.mesh_vert, first.mesh_vert)
    key = model_key(xml)
    os.utime(mesh, ns=(0, 0))  # an edited file is another key
    assert model_key(xml) != key
    (tmp_path / "cache" / f"{model_key(xml)}.mjb").write_bytes(b"corrupt")
    assert (
        compile_model(xml, tmp_path / "cache").nbody == first.nbody
    )  # an unreadable entry is compiled again
    assert model_key(xml.replace(str(mesh), "tetra.obj")) is None  # a relative file is never cached
