"""DOOR / LEVER / SLIDE environments through gymnasium (layer 3)."""

from __future__ import annotations

import itertools
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium
import mujoco
import numpy as np
import pytest

import grasp_affordance.envs.gym_env as gym_env_module
from grasp_affordance.envs import (
    ACTION_DIM,
    BUILTIN_TASKS,
    ENV_IDS,
    FROM_CANDIDATES_ENV_ID,
    OBS_DIM,
    OBSERVATION_LAYOUT,
    TASK_ENVS,
    TASK_NAMES,
    ControllerConfig,
    EnvConfig,
    ManipulationTaskEnv,
    ObservationReader,
    agent_steps,
    arm_qpos_from_obs,
    builtin_task,
    symlog,
    tip_forces_newton,
)
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.models import (
    build_scene,
    get_object,
    pose_error,
    robot_contacts,
    scene_metadata,
    set_configuration,
)
from grasp_affordance.vocabulary import TaskName

HOME = np.array([0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])
NEAR_LIMIT = HOME.copy()
NEAR_LIMIT[6] = 2.85  # joint 7's limit is 2.8973 rad: inside the 0.1 rad failure margin
# A grasp across the DOOR's grip bar at (-0.13, -0.25, 1.075), approach -y, fingers closing along z
# (found offline by damped least squares IK; the test re-checks its forward kinematics and contacts).
DOOR_HANDLE_GRASP = np.array([0.3642, 0.4844, -0.4805, -2.3905, -1.5689, 1.798, -1.0922])
HOME_START, PERTURBED_START, LIMIT_START, HANDLE_START = 0, 1, 2, 3
PAST_SUCCESS = {"door": 0.35, "lever": 0.7, "slide": 0.3}


def candidate_set(task: str) -> CandidateSet:
    """Starts verified collision free with the fingers open, with their grip-site poses from the offline scene."""
    scene = build_scene(get_object(task))
    configs = [HOME, HOME + 0.05, NEAR_LIMIT] + ([DOOR_HANDLE_GRASP] if task == "door" else [])
    poses = []
    for q in configs:
        assert robot_contacts(scene, q) == []
        set_configuration(scene, q)
        poses.append(scene.T_world_grip())
    n = len(configs)
    return CandidateSet(
        qpos=np.array(configs),
        T_world_grasp=np.array(poses),
        grasp_index=np.arange(n),
        on_moving_part=np.zeros(n, dtype=bool),
        grasp_geom=np.array(["none"] * n),
        grasp_body=np.array(["none"] * n),
        ik_pos_err_m=np.zeros(n),
        ik_rot_err_rad=np.zeros(n),
        metadata=scene_metadata(get_object(task)),
    )


@pytest.fixture(scope="module")
def candidates() -> dict[str, CandidateSet]:
    return {task: candidate_set(task) for task in TASK_NAMES}


@pytest.fixture(scope="module")
def envs(candidates: dict[str, CandidateSet]) -> Iterator[dict[str, gymnasium.Env[Any, Any]]]:
    made = {task: gymnasium.make(ENV_IDS[task], candidates=candidates[task]) for task in TASK_NAMES}
    yield made
    for env in made.values():
        env.close()


def raw(env: gymnasium.Env[Any, Any]) -> tuple[mujoco.MjModel, mujoco.MjData]:
    sim = env.unwrapped.sim  # type: ignore[attr-defined]
    return sim.model._model, sim.data._data


def zero_action() -> np.ndarray:
    return np.zeros(ACTION_DIM, dtype=np.float32)


def test_ids_are_registered() -> None:
    assert ENV_IDS == {
        "door": "grasp_affordance/Door-v0",
        "lever": "grasp_affordance/Lever-v0",
        "slide": "grasp_affordance/Slide-v0",
    }
    assert gymnasium.spec(FROM_CANDIDATES_ENV_ID).kwargs == {"task": "candidates"}
    for name, task in BUILTIN_TASKS.items():
        assert gymnasium.spec(task.env_id).kwargs == {"task": name}
        assert builtin_task(name) is task and task.spec.name == name


def test_the_task_table_and_the_vocabulary_name_the_same_tasks() -> None:
    assert tuple(BUILTIN_TASKS) == TASK_NAMES == typing.get_args(TaskName)
    assert set(TASK_ENVS) == set(ENV_IDS) == set(TASK_NAMES)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_reset_and_random_steps_give_finite_51d_observations(
    task: str, candidates: dict[str, CandidateSet], tmp_path: Path
) -> None:
    path = candidates[task].save(tmp_path / f"{task}.npz")
    env = gymnasium.make(ENV_IDS[task], candidates=str(path))
    assert env.action_space.shape == (ACTION_DIM,) and env.observation_space.shape == (OBS_DIM,)
    obs, info = env.reset(seed=0, options={"start": PERTURBED_START})
    assert obs.shape == (51,) and obs.dtype == np.float32 and np.all(np.isfinite(obs))
    assert info == {
        "start": PERTURBED_START,
        "success": False,
        "is_success": False,
        "object_qpos": info["object_qpos"],
        "joint_limit_hit": False,
    }
    env.action_space.seed(0)
    for _ in range(5):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert obs.shape == (51,) and np.all(np.isfinite(obs)) and np.isfinite(float(reward))
        assert set(info) == {"start", "success", "is_success", "object_qpos", "joint_limit_hit"}
    env.close()


@pytest.mark.parametrize("task", TASK_NAMES)
def test_reset_puts_arm_at_candidate_and_grip_site_at_its_grasp(
    task: str, candidates: dict[str, CandidateSet]
) -> None:
    cs = candidates[task]
    env = gymnasium.make(ENV_IDS[task], candidates=cs, config=EnvConfig(pregrasp_steps=0))
    obs, _ = env.reset(options={"start": PERTURBED_START})
    model, data = raw(env)
    arm = env.unwrapped.robosuite_env  # type: ignore[attr-defined]
    assert np.allclose(data.qpos[arm.arm_qpos_adr], cs.qpos[PERTURBED_START], atol=1e-12)
    assert np.allclose(data.qpos[arm.finger_qpos_adr], (0.04, -0.04))
    grip = model.site("gripper0_right_grip_site").id
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = data.site_xmat[grip].reshape(3, 3), data.site_xpos[grip]
    pos_err, rot_err = pose_error(T, cs.T_world_grasp[PERTURBED_START])
    assert pos_err < 1e-3 and rot_err < 1e-3
    assert np.allclose(arm_qpos_from_obs(obs), cs.qpos[PERTURBED_START], atol=1e-5)
    assert np.allclose(obs[OBSERVATION_LAYOUT["eef_pos"]], T[:3, 3], atol=1e-6)
    assert obs[OBSERVATION_LAYOUT["object_joint_pos"]][0] == pytest.approx(0.0, abs=1e-9)
    env.close()


def test_observation_layout_is_contiguous_and_consistent(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    slices = list(OBSERVATION_LAYOUT.values())
    assert slices[0].start == 0 and slices[-1].stop == OBS_DIM == 51
    assert all(a.stop == b.start for a, b in itertools.pairwise(slices))
    env = envs["lever"]
    obs, _ = env.reset(options={"start": HOME_START})
    _, data = raw(env)
    L = OBSERVATION_LAYOUT
    w, x, y, z = data.body("robot0_right_hand").xquat
    assert np.allclose(obs[L["eef_quat_xyzw"]], (x, y, z, w), atol=1e-6)
    assert np.allclose(obs[L["handle_pos"]], data.site("Lever_handle").xpos, atol=1e-6)
    assert np.allclose(obs[L["object_pos"]], data.body("Lever_link").xpos, atol=1e-6)
    assert np.allclose(obs[L["handle_minus_eef_pos"]], obs[L["handle_pos"]] - obs[L["eef_pos"]], atol=1e-6)
    assert np.allclose(obs[L["object_minus_eef_pos"]], obs[L["object_pos"]] - obs[L["eef_pos"]], atol=1e-6)
    # Touching nothing, each fingertip sensor carries just the 10 g tip's weight.
    for force in tip_forces_newton(obs):
        assert np.linalg.norm(force) == pytest.approx(0.01 * 9.81, abs=0.02)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_object_past_threshold_is_success_and_terminates(
    task: str, envs: dict[str, gymnasium.Env[Any, Any]]
) -> None:
    env = envs[task]
    env.reset(options={"start": HOME_START})
    model, data = raw(env)
    data.qpos[env.unwrapped.robosuite_env.reader.object_qpos_adr] = PAST_SUCCESS[task]  # type: ignore[attr-defined]
    mujoco.mj_forward(model, data)
    _, reward, terminated, truncated, info = env.step(zero_action())
    assert info["success"] and terminated and not truncated and reward == 1.0


def test_progress_reward_pays_only_new_maxima(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    env = envs["door"]
    env.reset(options={"start": HOME_START})
    task_env = env.unwrapped.robosuite_env  # type: ignore[attr-defined]
    model, data = raw(env)
    running_max = task_env.running_max_qpos
    for target in (0.1, 0.05, 0.2):
        data.qpos[task_env.reader.object_qpos_adr] = target
        mujoco.mj_forward(model, data)
        _, reward, terminated, _, info = env.step(zero_action())
        assert reward == pytest.approx(np.clip(info["object_qpos"] - running_max, 0.0, 0.5))
        running_max = max(running_max, info["object_qpos"])
        assert task_env.running_max_qpos == pytest.approx(running_max) and not terminated
    assert running_max > 0.19


def test_dense_reward_is_minus_distance_to_goal(candidates: dict[str, CandidateSet]) -> None:
    env = gymnasium.make(ENV_IDS["lever"], candidates=candidates["lever"], reward="dense")
    env.reset(options={"start": HOME_START})
    for _ in range(3):
        _, reward, _, _, info = env.step(zero_action())
        assert reward == pytest.approx(-abs(0.6 - info["object_qpos"]))
    env.close()


def test_joint_near_limit_is_a_failure(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    env = envs["slide"]
    _, info = env.reset(options={"start": LIMIT_START})
    assert info["joint_limit_hit"]
    _, _, terminated, truncated, info = env.step(zero_action())
    assert info["joint_limit_hit"] and not info["success"] and terminated and not truncated
    with pytest.raises(InputError, match="reset"):
        env.step(zero_action())


def test_horizon_counts_pregrasp_steps_and_truncates(candidates: dict[str, CandidateSet]) -> None:
    env = gymnasium.make(ENV_IDS["door"], candidates=candidates["door"], config=EnvConfig(horizon=13))
    env.reset(options={"start": HOME_START})
    flags = [env.step(zero_action())[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    env.close()


def test_spec_holds_the_horizon_in_agent_steps(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    assert agent_steps(EnvConfig()) == 240  # the paper's 250-step horizon less the 10 pregrasp steps
    for env_id in ENV_IDS.values():
        assert gymnasium.spec(env_id).max_episode_steps == 240
    env = envs["door"]
    assert env.spec is not None and env.spec.max_episode_steps == 240
    env.reset(options={"start": HOME_START})
    flags = [env.step(zero_action())[2:4] for _ in range(240)]
    assert flags[-1] == (False, True) and set(flags[:-1]) == {(False, False)}
    # The env itself ends the episode there too (TimeLimit alone would let a further step through).
    with pytest.raises(InputError, match="reset"):
        env.unwrapped.step(zero_action())


def test_reset_keeps_the_compiled_model(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    env = envs["door"]
    env.reset(options={"start": HOME_START})
    sim, (model, _) = env.unwrapped.sim, raw(env)  # type: ignore[attr-defined]
    for start in (PERTURBED_START, HOME_START):
        env.reset(options={"start": start})
        assert env.unwrapped.sim is sim and raw(env)[0] is model  # type: ignore[attr-defined]


def test_same_seed_gives_the_same_episode(envs: dict[str, gymnasium.Env[Any, Any]]) -> None:
    env = envs["door"]
    actions = np.random.default_rng(3).uniform(-1, 1, (4, ACTION_DIM)).astype(np.float32)

    def episode(seed: int) -> tuple[int, np.ndarray]:
        obs, info = env.reset(seed=seed)
        trace = [obs]
        for a in actions:
            trace.append(env.step(a)[0])
        return info["start"], np.array(trace)

    # Resets must not consume NumPy's global generator (robosuite's reset noise would).
    np.random.seed(0)
    global_draw = np.random.random()
    np.random.seed(0)
    start_a, trace_a = episode(11)
    start_b, trace_b = episode(11)
    assert start_a == start_b and np.array_equal(trace_a, trace_b)
    assert np.random.random() == global_draw
    n = len(env.unwrapped.candidates)  # type: ignore[attr-defined]
    assert {env.reset(seed=s)[1]["start"] for s in range(30)} == set(range(n))


def test_scripted_pull_opens_the_door_from_a_handle_grasp(
    envs: dict[str, gymnasium.Env[Any, Any]], candidates: dict[str, CandidateSet]
) -> None:
    handle_grasp = candidates["door"].T_world_grasp[HANDLE_START]
    assert np.allclose(handle_grasp[:3, 3], (-0.13, -0.25, 1.075), atol=2e-3)
    env = envs["door"]
    obs, _ = env.reset(options={"start": HANDLE_START})
    # The pregrasp closed the fingers on the bar: both tip sensors feel the grip.
    for force in tip_forces_newton(obs):
        assert np.linalg.norm(force) > 5.0
    hinge_xy = np.array([-0.455, -0.35])
    info: dict[str, Any] = {}
    for _ in range(60):
        radius = obs[OBSERVATION_LAYOUT["handle_pos"]][:2] - hinge_xy
        tangent = np.array([-radius[1], radius[0]]) / np.linalg.norm(radius)
        action = np.zeros(ACTION_DIM, dtype=np.float32)
        action[:6] = 250.0 / 150.0 - 1.0  # kp 250
        action[6:8] = tangent
        action[12] = 1.0
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["success"]


def test_stiffness_maps_linearly_to_kp() -> None:
    config = ControllerConfig()
    a = np.zeros(ACTION_DIM)
    a[:6] = (-1.0, 0.0, 1.0, 0.5, -2.0, 3.0)
    a[6:] = (0.5, -0.5, 2.0, 0.0, 0.0, 0.0, -1.0)
    out = config.to_robosuite(a)
    assert np.allclose(out[:6], (0.0, 150.0, 300.0, 225.0, 0.0, 300.0))
    assert np.allclose(out[6:], (0.5, -0.5, 1.0, 0.0, 0.0, 0.0, -1.0))
    with pytest.raises(InputError):
        config.to_robosuite(np.zeros(12))
    with pytest.raises(InputError):
        config.to_robosuite(np.full(ACTION_DIM, np.nan))
    with pytest.raises(InputError):
        ControllerConfig(max_delta_pos_m=0.0)


def test_bad_inputs_raise_input_error(
    envs: dict[str, gymnasium.Env[Any, Any]],
    candidates: dict[str, CandidateSet],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    with pytest.raises(InputError, match="door, lever, slide"):
        ManipulationTaskEnv("drawer")
    with pytest.raises(InputError, match="does not exist"):
        ManipulationTaskEnv("door", candidates=tmp_path / "none.npz")
    monkeypatch.setattr(gym_env_module, "default_candidates_path", lambda task: tmp_path / f"{task}.npz")
    with pytest.raises(InputError, match="no candidate set"):
        ManipulationTaskEnv("door")
    with pytest.raises(InputError, match="reward"):
        EnvConfig(reward="sparse")
    env = envs["door"].unwrapped
    n = len(env.candidates)  # type: ignore[attr-defined]
    for bad in (n, -1, 1.5, True):
        with pytest.raises(InputError, match="start"):
            env.reset(options={"start": bad})
    with pytest.raises(InputError, match="unknown reset options"):
        env.reset(options={"begin": 0})
    env.reset(options={"start": HOME_START})
    with pytest.raises(InputError, match="shape"):
        env.step(np.zeros(7, dtype=np.float32))
    fresh = ManipulationTaskEnv("door", candidates=candidates["door"])
    with pytest.raises(gymnasium.error.ResetNeeded, match="call reset"):
        fresh.step(zero_action())
    fresh.close()


def test_a_refused_first_reset_leaves_the_env_usable(candidates: dict[str, CandidateSet]) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_IDS["lever"], candidates=candidates["lever"])
    state = env.unwrapped.np_random.bit_generator.state  # type: ignore[attr-defined]
    with pytest.raises(InputError, match="start"):
        env.reset(seed=3, options={"start": 999})
    assert env.unwrapped.np_random.bit_generator.state == state  # type: ignore[attr-defined]
    obs, _ = env.reset(options={"start": HOME_START})
    for _ in range(3):
        obs, *_ = env.step(zero_action())
    assert obs.shape == (OBS_DIM,)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_an_extreme_fingertip_force_still_gives_bounded_network_inputs(
    envs: dict[str, gymnasium.Env[Any, Any]],
) -> None:
    env = envs["lever"]
    env.reset(options={"start": HOME_START})
    task_env = env.unwrapped.robosuite_env  # type: ignore[attr-defined]
    _, data = raw(env)
    reader = task_env.reader
    tips = reader._tips
    data.sensordata[tips] = [8700.0, -1e6, 3.0, 0.0, 2e30, -0.5]
    obs = reader.read(data)
    assert np.all(np.isfinite(obs)) and np.abs(obs).max() < 75.0
    np.testing.assert_allclose(obs[32:38], symlog(data.sensordata[tips]), rtol=1e-6)
    np.testing.assert_allclose(tip_forces_newton(obs).ravel()[:4], [8700.0, -1e6, 3.0, 0.0], rtol=1e-5)
    raw_reader = ObservationReader(raw(env)[0], task_env.obj, "raw")
    assert raw_reader.read(data)[33] == pytest.approx(-1e6)
    with pytest.raises(InputError, match="tip_forces"):
        EnvConfig(tip_forces="clip")  # type: ignore[arg-type]
