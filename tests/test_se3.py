import numpy as np
import pytest

from grasp_affordance.models.se3 import (
    invert,
    make_pose,
    matrix_to_quat,
    pose_error,
    quat_to_matrix,
    rotation_about,
    rotation_angle,
)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return quat_to_matrix(q / np.linalg.norm(q))


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        R = _random_rotation(rng)
        assert np.allclose(quat_to_matrix(matrix_to_quat(R)), R, atol=1e-12)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(R), 1.0)


def test_known_quaternion() -> None:
    # The tasks' object root: -90 deg about world z maps object +y onto world +x.
    R = quat_to_matrix([0.7071068, 0, 0, -0.7071068])
    assert np.allclose(R @ [0, 1, 0], [1, 0, 0], atol=1e-6)
    assert np.allclose(rotation_about([0, 0, 1], -np.pi / 2), R, atol=1e-6)


def test_invert_is_inverse() -> None:
    rng = np.random.default_rng(1)
    T = np.stack([make_pose(rng.normal(size=3), _random_rotation(rng)) for _ in range(20)])
    assert np.allclose(invert(T) @ T, np.eye(4), atol=1e-12)
    assert np.allclose(invert(invert(T)), T, atol=1e-12)


def test_pose_error_and_angle() -> None:
    A = make_pose([0, 0, 0])
    B = make_pose([0.3, 0.4, 0.0], rotation_about([1, 0, 0], 0.25))
    pos, rot = pose_error(A, B)
    assert np.isclose(pos, 0.5)
    assert np.isclose(rot, 0.25)
    assert np.isclose(rotation_angle(rotation_about([0, 1, 0], np.pi)), np.pi)
    # IK residuals are tiny rotations: the angle stays exact there (bench ik reports them through pose_error).
    for angle in (1e-10, 1e-7, 3.0):
        assert rotation_angle(rotation_about([0.3, -1, 2], angle)) == pytest.approx(angle, rel=1e-9)


def test_bad_quaternion_raises() -> None:
    with pytest.raises(ValueError, match="quaternion"):
        quat_to_matrix([0, 0, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        quat_to_matrix([1, 0, 0])
