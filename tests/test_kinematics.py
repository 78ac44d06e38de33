"""Pinocchio kinematics of the Panda against MuJoCo: FK, IK, diverse solutions, collision verdicts, bad input."""

from __future__ import annotations

import itertools
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from grasp_affordance.errors import InputError
from grasp_affordance.kinematics import (
    CollisionChecker,
    IKConfig,
    PandaKinematics,
    diverse_solutions,
    joint_distance_rad,
    solve_ik,
)
from grasp_affordance.models.geometry import GeomMesh
from grasp_affordance.models.robot import (
    ARM_JOINT_LIMITS_RAD,
    BASE_POS_WORLD,
    FINGER_OPEN_M,
    GRIP_SITE,
    INIT_QPOS,
    T_WORLD_BASE,
    panda_mjcf,
)
from grasp_affordance.models.se3 import make_pose

# A Door-like table slab (top at z = 0.8) and a box in the arm's workspace, in the world frame.
TABLE_CENTER, TABLE_HALF = np.array([-0.2, -0.35, 0.775]), np.array([0.4, 0.15, 0.025])
BOX_CENTER, BOX_HALF = np.array([0.0, 0.25, 1.15]), np.array([0.08, 0.1, 0.12])
MjPair = tuple[mujoco.MjModel, mujoco.MjData]


def _box_geom(name: str, center: np.ndarray, half: np.ndarray) -> str:
    return f'<geom name="{name}" type="box" size="{" ".join(map(str, half))}" pos="{" ".join(map(str, center))}"/>'


@pytest.fixture(scope="module")
def kin() -> PandaKinematics:
    return PandaKinematics()


@pytest.fixture(scope="module")
def mj() -> MjPair:
    """The same robosuite robot + gripper XML compiled by MuJoCo at the task base pose, plus table and box."""
    obstacles = _box_geom("table", TABLE_CENTER, TABLE_HALF) + _box_geom("box", BOX_CENTER, BOX_HALF)
    xml = panda_mjcf(BASE_POS_WORLD).replace("<worldbody>", "<worldbody>" + obstacles, 1)
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


@pytest.fixture(scope="module")
def checker(kin: PandaKinematics) -> CollisionChecker:
    return CollisionChecker(kin, _obstacles())


def _obstacles() -> list[GeomMesh]:
    table = trimesh.creation.box(2 * TABLE_HALF, make_pose(TABLE_CENTER))
    box = trimesh.creation.box(2 * BOX_HALF, make_pose(BOX_CENTER))
    return [GeomMesh("table", "world", False, table, "table"), GeomMesh("box", "world", False, box)]


def _mj_site_pose(mj: MjPair, q: np.ndarray) -> np.ndarray:
    model, data = mj
    data.qpos[:7] = q
    data.qpos[7:9] = (FINGER_OPEN_M, -FINGER_OPEN_M)
    mujoco.mj_kinematics(model, data)
    site = model.site(GRIP_SITE).id
    return make_pose(data.site_xpos[site], data.site_xmat[site].reshape(3, 3))


def _errors(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Position [m] and rotation [rad] error; log3 stays accurate at tiny angles, unlike arccos of the trace."""
    rot = float(np.linalg.norm(pin.log3(T_a[:3, :3].T @ T_b[:3, :3])))
    return float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])), rot


def _mj_contact_pairs(mj: MjPair, q: np.ndarray) -> set[tuple[str, str]]:
    model, data = mj
    data.qpos[:7] = q
    data.qpos[7:9] = (FINGER_OPEN_M, -FINGER_OPEN_M)
    mujoco.mj_forward(model, data)
    return {
        tuple(sorted((model.geom(c.geom1).name, model.geom(c.geom2).name)))  # type: ignore[misc]
        for c in data.contact[: data.ncon]
    }


# --- (a) forward kinematics --------------------------------------------------------------------------------


def test_fk_matches_mujoco_grip_site(kin: PandaKinematics, mj: MjPair) -> None:
    Q = kin.random_q(np.random.default_rng(0), 50)
    for q in Q:
        pos_err, rot_err = _errors(kin.fk(q), _mj_site_pose(mj, q))
        assert pos_err < 1e-6 and rot_err < 1e-6


def test_fk_batch_equals_fk_and_base_frame(kin: PandaKinematics) -> None:
    Q = kin.random_q(np.random.default_rng(1), 10)
    batch = kin.fk_batch(Q)
    assert batch.shape == (10, 4, 4)
    for q, T in zip(Q, batch, strict=True):
        np.testing.assert_allclose(T, kin.fk(q), atol=1e-12)
        np.testing.assert_allclose(T, T_WORLD_BASE @ kin.fk_base(q), atol=1e-12)


def test_constants_match_the_models(kin: PandaKinematics, mj: MjPair) -> None:
    np.testing.assert_allclose(kin.limits_rad, ARM_JOINT_LIMITS_RAD)
    np.testing.assert_allclose(mj[0].jnt_range[:7], ARM_JOINT_LIMITS_RAD)
    from robosuite.models.robots import Panda

    np.testing.assert_allclose(INIT_QPOS, Panda(idn=0).init_qpos)
    # robosuite's init pose: grip site 0.457 m ahead of the base, pointing down, closing along base y.
    T = kin.fk_base(INIT_QPOS)
    np.testing.assert_allclose(T[:3, 3], [0.457, 0.0, 0.099], atol=2e-3)
    np.testing.assert_allclose(T[:3, 2], [0.127, 0.0, -0.992], atol=2e-3)
    np.testing.assert_allclose(np.abs(T[:3, 0]), [0.0, 1.0, 0.0], atol=1e-3)


def test_random_q_respects_margin(kin: PandaKinematics) -> None:
    Q = kin.random_q(np.random.default_rng(2), 500, margin_rad=0.1)
    assert Q.shape == (500, 7)
    assert np.all(kin.lower_rad + 0.1 <= Q) and np.all(kin.upper_rad - 0.1 >= Q)


# --- (b, c) inverse kinematics -----------------------------------------------------------------------------


def test_ik_solves_random_reachable_targets(kin: PandaKinematics) -> None:
    cfg = IKConfig()
    # Targets and solver seeds come from independent generators, so no solve can start at its answer.
    targets = kin.fk_batch(kin.random_q(np.random.default_rng(10), 50, margin_rad=cfg.margin_rad))
    rng = np.random.default_rng(20)
    pos_errors = []
    for T in targets:
        res = solve_ik(kin, T, rng, cfg)
        pos_errors.append(res.pos_err_m)
        assert res.success
        assert res.pos_err_m < cfg.pos_tol_m and res.rot_err_rad < cfg.rot_tol_rad
        assert kin.within_limits(res.q, cfg.margin_rad)
        pos_err, rot_err = _errors(kin.fk(res.q), T)
        assert pos_err < cfg.pos_tol_m and rot_err < cfg.rot_tol_rad
        assert pos_err == pytest.approx(res.pos_err_m, abs=1e-12)
    # The polishing steps after convergence take typical residuals far below the tolerance.
    assert np.median(pos_errors) < 1e-8


def test_fk_of_ik_matches_target_in_mujoco(kin: PandaKinematics, mj: MjPair) -> None:
    cfg = IKConfig()
    targets = kin.fk_batch(kin.random_q(np.random.default_rng(11), 20, margin_rad=cfg.margin_rad))
    rng = np.random.default_rng(21)
    for T in targets:
        res = solve_ik(kin, T, rng, cfg)
        pos_err, rot_err = _errors(_mj_site_pose(mj, res.q), T)
        assert res.success and pos_err < cfg.pos_tol_m and rot_err < cfg.rot_tol_rad


def test_ik_from_the_answer_needs_no_iteration(kin: PandaKinematics) -> None:
    q = kin.random_q(np.random.default_rng(12), 1, margin_rad=0.1)[0]
    res = solve_ik(kin, kin.fk(q), np.random.default_rng(0), IKConfig(polish_iters=0), q_init=q)
    assert res.success and res.iters == 0 and res.attempts == 1
    np.testing.assert_allclose(res.q, q)


def test_unreachable_target_is_a_result_not_an_error(kin: PandaKinematics) -> None:
    far = make_pose(BASE_POS_WORLD + np.array([3.0, 0.0, 0.0]))
    cfg = IKConfig(max_restarts=3)
    res = solve_ik(kin, far, np.random.default_rng(0), cfg)
    assert not res.success and res.attempts == 4 and res.pos_err_m > 1.0
    assert kin.within_limits(res.q, cfg.margin_rad)


# --- (d) diverse solutions ---------------------------------------------------------------------------------


def test_diverse_solutions_are_pairwise_separated_and_accepted(
    kin: PandaKinematics, checker: CollisionChecker
) -> None:
    rng = np.random.default_rng(3)
    q_free = next(q for q in kin.random_q(rng, 100, margin_rad=0.1) if not checker.in_collision(q))
    target = kin.fk(q_free)
    sols = diverse_solutions(
        kin,
        target,
        5,
        np.random.default_rng(3),
        min_separation_rad=0.3,
        accept=lambda q: not checker.in_collision(q),
    )
    assert len(sols) == 5
    for a, b in itertools.combinations(sols, 2):
        assert joint_distance_rad(a.q, b.q) >= 0.3
    for s in sols:
        pos_err, rot_err = _errors(kin.fk(s.q), target)
        assert s.success and pos_err < 1e-4 and rot_err < 1e-3
        assert not checker.in_collision(s.q)


def test_diverse_solutions_with_nothing_accepted_is_empty(kin: PandaKinematics) -> None:
    target = kin.fk(INIT_QPOS)
    assert (
        diverse_solutions(kin, target, 3, np.random.default_rng(4), accept=lambda q: False, max_attempts=20)
        == []
    )


# --- (e) collision checks ----------------------------------------------------------------------------------


def test_collision_verdicts_agree_with_mujoco(
    kin: PandaKinematics, mj: MjPair, checker: CollisionChecker
) -> None:
    Q = kin.random_q(np.random.default_rng(5), 400)
    n_colliding = n_obstacle = n_disagree = 0
    for q in Q:
        mj_pairs = _mj_contact_pairs(mj, q)
        ours = {tuple(sorted(p)) for p in checker.colliding_pairs(q)}
        assert checker.in_collision(q) == bool(ours)
        n_colliding += bool(mj_pairs)
        n_obstacle += any("box" in p or "table" in p for p in mj_pairs)
        if ours != mj_pairs:
            n_disagree += 1
            distances = {tuple(sorted(k)): v for k, v in checker.distances_m(q).items()}
            assert all(p in distances and abs(distances[p]) < 1e-3 for p in ours ^ mj_pairs)
    # Uniform configurations collide often enough for both kinds of contact to be exercised.
    assert n_colliding >= 40 and n_obstacle >= 5
    assert n_disagree <= 0.01 * len(Q)


def test_margin_turns_near_misses_into_collisions(kin: PandaKinematics) -> None:
    # A configuration whose nearest pair is a few cm apart, found among random ones.
    exact = CollisionChecker(kin, _obstacles())
    rng = np.random.default_rng(6)
    while True:
        q = kin.random_q(rng, 1)[0]
        gap = min(exact.distances_m(q).values())
        if 0.005 < gap < 0.05:
            break
    assert not exact.in_collision(q)
    assert CollisionChecker(kin, _obstacles(), margin_m=gap + 1e-3).in_collision(q)
    assert not CollisionChecker(kin, _obstacles(), margin_m=gap - 1e-3).in_collision(q)


def test_self_collision_can_be_switched_off(kin: PandaKinematics, mj: MjPair) -> None:
    only_obstacles = CollisionChecker(kin, _obstacles(), self_collision=False)
    assert all(p[1] in ("table", "box") for p in only_obstacles.pair_names)
    rng = np.random.default_rng(7)
    for q in kin.random_q(rng, 100):
        mj_obstacle_contact = any("box" in p or "table" in p for p in _mj_contact_pairs(mj, q))
        assert only_obstacles.in_collision(q) == mj_obstacle_contact


# --- (f) bad input -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("q", [np.zeros(6), np.zeros((1, 7)), np.full(7, np.nan)])
def test_bad_configuration_raises(kin: PandaKinematics, checker: CollisionChecker, q: np.ndarray) -> None:
    with pytest.raises(InputError):
        kin.fk(q)
    with pytest.raises(InputError):
        checker.in_collision(q)


def test_bad_batch_and_target_raise(kin: PandaKinematics) -> None:
    with pytest.raises(InputError):
        kin.fk_batch(np.zeros((3, 6)))
    with pytest.raises(InputError):
        solve_ik(kin, np.eye(3), np.random.default_rng(0))
    skewed = np.eye(4)
    skewed[0, 1] = 0.5
    with pytest.raises(InputError):
        solve_ik(kin, skewed, np.random.default_rng(0))
    with pytest.raises(InputError):
        solve_ik(kin, kin.fk(INIT_QPOS), np.random.default_rng(0), q_init=np.zeros(3))
    with pytest.raises(InputError):
        diverse_solutions(kin, kin.fk(INIT_QPOS), 0, np.random.default_rng(0))


@pytest.mark.parametrize(
    "kwargs",
    [{"damping": 0.0}, {"max_iters": 0}, {"max_restarts": -1}, {"pos_tol_m": 0.0}, {"margin_rad": 0.6}],
)
def test_bad_ik_config_raises(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InputError):
        IKConfig(**kwargs)


def test_bad_model_and_checker_arguments_raise(kin: PandaKinematics) -> None:
    with pytest.raises(InputError):
        PandaKinematics(finger_open_m=0.1)
    with pytest.raises(InputError):
        panda_mjcf((0.0, 0.0))
    with pytest.raises(InputError):
        CollisionChecker(kin, _obstacles() + _obstacles())
    with pytest.raises(InputError):
        CollisionChecker(kin, _obstacles(), margin_m=-0.01)
    with pytest.raises(InputError):
        kin.random_q(np.random.default_rng(0), 3, margin_rad=2.0)


# --- IK benchmark ------------------------------------------------------------------------------------------


def test_ikpy_chain_fk_matches_pinocchio(kin: PandaKinematics) -> None:
    pytest.importorskip("ikpy")
    from grasp_affordance.bench.ik import chain_bounds, ikpy_chain

    chain = ikpy_chain(kin, margin_rad=0.1)
    lo, hi = chain_bounds(chain)
    np.testing.assert_allclose(lo, kin.lower_rad + 0.1)
    np.testing.assert_allclose(hi, kin.upper_rad - 0.1)
    for q in kin.random_q(np.random.default_rng(8), 10):
        np.testing.assert_allclose(chain.forward_kinematics(np.r_[0.0, q, 0.0]), kin.fk_base(q), atol=1e-12)


def test_ik_benchmark_smoke() -> None:
    pytest.importorskip("ikpy")
    from grasp_affordance.bench.ik import run_ik_benchmark

    result = run_ik_benchmark(n_targets=6, seed=1, n_ikpy=2)
    assert (
        result.ours.n_targets == 6
        and result.ikpy.n_targets == 2
        and result.ours_on_ikpy_subset.n_targets == 2
    )
    assert result.ours.success_rate == 1.0 and result.ours.max_pos_err_solved_m < result.pos_tol_m
    assert len(result.format()) == 5 and result.as_dict()["speedup"] == result.speedup
    with pytest.raises(InputError):
        run_ik_benchmark(n_targets=3, n_ikpy=4)
