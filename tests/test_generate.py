"""The candidate pipeline: a small lever set is valid, collision-free and deterministic; bad input and no reach."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
import trimesh

from grasp_affordance.errors import InputError, UnreachableError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.grasps.cloud_object import ArmPointCheck, PointCloudObject
from grasp_affordance.grasps.generate import (
    CandidateConfig,
    GenerationStats,
    _ArmChecks,
    _reach_m,
    generate_candidates,
)
from grasp_affordance.grasps.hand import HandCollisionChecker, load_panda_hand
from grasp_affordance.grasps.sampler import GraspSamplerConfig
from grasp_affordance.kinematics import CollisionChecker, PandaKinematics, joint_distance_rad
from grasp_affordance.models import Table, build_scene, get_object, make_pose, robot_contacts

SMALL = CandidateConfig(n_grasps=3, ik_per_grasp=2, sampler=GraspSamplerConfig(num_samples=40))


@pytest.fixture(scope="module")
def kin() -> PandaKinematics:
    return PandaKinematics()


@pytest.fixture(scope="module")
def lever_set() -> CandidateSet:
    return generate_candidates(get_object("lever"), SMALL, seed=3, command="test")


def test_small_set_has_the_asked_shape_and_provenance(lever_set: CandidateSet) -> None:
    assert len(lever_set) == 6 and lever_set.n_grasps == 3
    assert np.all(np.bincount(lever_set.grasp_index)[np.unique(lever_set.grasp_index)] == 2)
    meta = lever_set.metadata
    assert meta["object"]["builtin"] == "lever" and meta["object"]["source_sha256"]
    assert meta["seed"] == 3 and meta["command"] == "test"
    assert meta["generator"]["candidates"]["sampler"]["num_samples"] == 40
    assert meta["generator"]["candidates"]["ik"]["margin_rad"] == pytest.approx(0.1)
    assert {"mujoco", "pin", "robosuite"} <= set(meta["versions"])
    counts = meta["counts"]
    assert counts["grasps_kept"] == 3
    assert counts["grasps_tried"] == counts["grasps_kept"] + counts["rejected_few_solutions"]
    names = {g.name: g for g in get_object("lever").collision_meshes()}
    for geom, moving in zip(lever_set.grasp_geom, lever_set.on_moving_part, strict=True):
        assert names[str(geom)].moving == moving


def test_configurations_realise_their_grasps_apart_and_inside_the_limits(
    lever_set: CandidateSet, kin: PandaKinematics
) -> None:
    np.testing.assert_allclose(kin.fk_batch(lever_set.qpos), lever_set.T_world_grasp, atol=1e-12)
    assert np.all(lever_set.ik_pos_err_m < 1e-4) and np.all(lever_set.ik_rot_err_rad < 1e-3)
    for q in lever_set.qpos:
        assert kin.within_limits(q, margin_rad=0.1 - 1e-9)
    for g in np.unique(lever_set.grasp_index):
        a, b = lever_set.qpos[lever_set.grasp_index == g]
        assert joint_distance_rad(a, b) >= 0.3
        T_a, T_b = lever_set.T_world_grasp[lever_set.grasp_index == g]
        assert np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]) < 2e-4


def test_configurations_touch_nothing_in_coal_or_mujoco(
    lever_set: CandidateSet, kin: PandaKinematics
) -> None:
    lever = get_object("lever")
    checker = CollisionChecker(kin, lever.collision_meshes())
    scene = build_scene(lever)
    for q in lever_set.qpos:
        assert not checker.in_collision(q)
        assert robot_contacts(scene, q, max_depth_m=0.0) == []


def test_same_seed_is_bit_identical_and_another_seed_differs(lever_set: CandidateSet) -> None:
    again = generate_candidates(get_object("lever"), SMALL, seed=3, command="test")
    for name, value in lever_set.arrays().items():
        np.testing.assert_array_equal(getattr(again, name), value, err_msg=name)
    other = generate_candidates(get_object("lever"), SMALL, seed=4)
    assert not np.array_equal(other.qpos, lever_set.qpos)


def test_pregrasp_offset_keeps_the_approach_clear() -> None:
    lever = get_object("lever")
    cs = generate_candidates(lever, dataclasses.replace(SMALL, pregrasp_offset_m=0.05), seed=1)
    checker = HandCollisionChecker(load_panda_hand(), [g.mesh for g in lever.collision_meshes()])
    assert not checker.collides(cs.T_world_grasp @ make_pose([0.0, 0.0, -0.05])).any()
    assert not checker.collides(cs.T_world_grasp).any()


def test_a_rejected_ik_solution_is_counted_under_the_first_check_it_fails() -> None:
    q = np.zeros(7)
    stats = GenerationStats()
    assert _ArmChecks(lambda q: False, lambda q: False, lambda q: False).accept(q, stats)
    assert not _ArmChecks(lambda q: True, lambda q: True).accept(q, stats)
    assert not _ArmChecks(lambda q: False, lambda q: True, lambda q: True).accept(q, stats)
    assert not _ArmChecks(lambda q: False, cloud_points=lambda q: True).accept(q, stats)
    counts = (
        stats.ik_rejected_arm_collision,
        stats.ik_rejected_mujoco_contact,
        stats.ik_rejected_cloud_points,
    )
    assert counts == (1, 1, 1)


def test_reach_bound_holds_for_random_configurations(kin: PandaKinematics) -> None:
    shoulder, reach = _reach_m(kin)
    q = kin.random_q(np.random.default_rng(0), 2000)
    p_base = np.array([kin.fk_base(x)[:3, 3] for x in q])
    distance = np.linalg.norm(p_base - shoulder, axis=1)
    assert distance.max() <= reach and distance.max() > 0.8 * reach


def test_object_out_of_reach_raises_unreachable_with_the_base_position() -> None:
    far = dataclasses.replace(get_object("lever"), position=(5.0, 5.0, 1.3), table=None)
    with pytest.raises(UnreachableError, match=r"out of the arm's reach.*\(-0\.56, 0, 0\.912\)") as info:
        generate_candidates(far, SMALL, seed=0)
    assert "\n" not in str(info.value)


def _cloud_box() -> tuple[np.ndarray, np.ndarray]:
    """Surface points and outward normals of a 4 x 3 x 6 cm box standing in front of the robot [m]."""
    box = trimesh.creation.box((0.04, 0.03, 0.06), make_pose([0.0, 0.0, 1.05]))
    points, faces = trimesh.sample.sample_surface_even(box, 1500, seed=0)
    return np.asarray(points), np.asarray(box.face_normals[faces])


def test_point_cloud_set_keeps_points_out_of_hand_and_arm(kin: PandaKinematics) -> None:
    points, normals = _cloud_box()
    table = Table(top_center_world=(0.0, 0.0, 1.02), full_size_m=(0.3, 0.3, 0.02))
    obj = PointCloudObject("Box", points, normals, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), table)
    cs = generate_candidates(obj, SMALL, seed=0)
    assert len(cs) == 6 and set(cs.grasp_geom) == {""} and not cs.on_moving_part.any()
    hand = load_panda_hand()
    from scipy.spatial import cKDTree

    assert not hand.touches_points(cs.T_world_grasp, points, cKDTree(points)).any()
    check = ArmPointCheck(kin, points)
    assert not any(check.hits(q) for q in cs.qpos)
    assert cs.metadata["object"]["n_points"] == len(points)


def test_arm_point_check_finds_points_inside_a_link(kin: PandaKinematics) -> None:
    q = np.array([0.0, 0.3, 0.0, -2.0, 0.0, 2.3, 0.8])
    T = kin.fk(q)
    palm_inside = T[:3, 3] - 0.07 * T[:3, 2]  # the hand body spans 0.031 to 0.123 m behind the grip site
    assert ArmPointCheck(kin, palm_inside[None, :]).hits(q)
    assert not ArmPointCheck(kin, T[:3, 3][None, :]).hits(q)  # between the open fingers
    assert not ArmPointCheck(kin, palm_inside[None, :] + [0.0, 0.0, 0.6]).hits(q)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_grasps": 0},
        {"ik_per_grasp": 0},
        {"ik_attempts_per_grasp": 2},
        {"min_separation_rad": -0.1},
        {"clearance_m": float("nan")},
        {"max_contact_depth_m": -1e-3},
        {"pregrasp_offset_m": -0.05},
        {"max_sampling_rounds": 0},
        {"sampler": {"num_samples": 3}},
    ],
)
def test_bad_config_raises_input_error(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InputError):
        CandidateConfig(**kwargs)


def test_bad_point_cloud_raises_input_error() -> None:
    with pytest.raises(InputError, match=r"\(P, 3\)"):
        PointCloudObject("Box", np.zeros((4, 2)), np.zeros((4, 2)), (0, 0, 0), (1, 0, 0, 0), None)


def test_candidates_benchmark_smoke() -> None:
    from grasp_affordance.bench.candidates import run_candidates_benchmark

    result = run_candidates_benchmark(seed=0, n_ik_targets=20, n_ikpy=4, objects=("lever",))
    assert [s.name for s in result.sets] == ["lever"] and result.sets[0].n_configurations == 250
    text = result.format()
    assert "ikpy" in text and "full-set target" in text and "lever" in text
    with pytest.raises(InputError, match=r"non-empty selection"):
        run_candidates_benchmark(objects=("drawer",))
