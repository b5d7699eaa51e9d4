"""The floor's rigid-transform maths (numpy only) on cases with known answers, and against MuJoCo's."""

import mujoco
import numpy as np
import pytest

from lerobot_fold.geometry.transforms import (
    Pose,
    axis_angle_matrix,
    kabsch,
    matrix_from_quat,
    minimum_jerk,
    quat_from_matrix,
    quat_multiply,
    rotation_angle,
    slerp,
)


def _random_rotations(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [axis_angle_matrix(rng.normal(size=3), rng.uniform(-np.pi, np.pi)) for _ in range(n)]


def test_a_quarter_turn_about_z_has_the_textbook_quaternion():
    q = quat_from_matrix(axis_angle_matrix([0, 0, 1], np.pi / 2))
    np.testing.assert_allclose(q, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)
    np.testing.assert_allclose(matrix_from_quat(q) @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-12)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]])
def test_half_turns_take_the_branch_with_w_zero(axis):
    R = axis_angle_matrix(axis, np.pi)
    q = quat_from_matrix(R)
    assert abs(q[0]) < 1e-12
    np.testing.assert_allclose(np.abs(q[1:]), np.abs(np.asarray(axis) / np.linalg.norm(axis)), atol=1e-12)
    np.testing.assert_allclose(matrix_from_quat(q), R, atol=1e-12)


def test_matrix_and_quaternion_are_mujocos_to_the_bit_and_round_trip():
    """Bit for bit: a world built from these poses must simulate as one built with MuJoCo's maths."""
    for R in _random_rotations(2000):
        q = quat_from_matrix(R)
        ref = np.zeros(4)
        mujoco.mju_mat2Quat(ref, R.ravel())
        ref = ref if ref[0] >= 0 else -ref
        assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_array_equal(q, ref)
        np.testing.assert_allclose(matrix_from_quat(q), R, atol=1e-12)
        R_mj = np.zeros(9)
        mujoco.mju_quat2Mat(R_mj, q / np.linalg.norm(q))
        np.testing.assert_array_equal(matrix_from_quat(q), R_mj.reshape(3, 3))


def test_the_quaternion_product_composes_rotations_as_mujoco_does_to_the_bit():
    for A, B in zip(_random_rotations(2000, 1), _random_rotations(2000, 2), strict=True):
        qa, qb = quat_from_matrix(A), quat_from_matrix(B)
        ref = np.zeros(4)
        mujoco.mju_mulQuat(ref, qa, qb)
        np.testing.assert_array_equal(quat_multiply(qa, qb), ref)
        np.testing.assert_allclose(matrix_from_quat(quat_multiply(qa, qb)), A @ B, atol=1e-12)


def test_slerp_runs_at_constant_angular_speed_the_short_way():
    q0 = quat_from_matrix(np.eye(3))
    q1 = quat_from_matrix(axis_angle_matrix([0, 0, 1], 1.2))
    for s in (0.0, 0.25, 0.5, 1.0):
        assert rotation_angle(np.eye(3), matrix_from_quat(slerp(q0, q1, s))) == pytest.approx(
            1.2 * s, abs=1e-9
        )
    # -q1 is the same rotation: still the 1.2 rad way, not the 2 pi - 1.2 one
    assert rotation_angle(np.eye(3), matrix_from_quat(slerp(q0, -q1, 0.5))) == pytest.approx(0.6, abs=1e-9)


def test_minimum_jerk_starts_and_stops_at_rest():
    s = np.linspace(0, 1, 1001)
    x = minimum_jerk(s)
    assert x[0] == 0 and x[-1] == 1 and minimum_jerk(0.5) == pytest.approx(0.5)
    v = np.gradient(x, s)
    assert abs(v[0]) < 1e-4 and abs(v[-1]) < 1e-4 and v.max() == pytest.approx(1.875, abs=1e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_kabsch_recovers_a_known_rigid_motion(dim):
    rng = np.random.default_rng(dim)
    a = rng.normal(size=(12, dim))
    R = axis_angle_matrix([0, 0, 1], 0.7)[:2, :2] if dim == 2 else axis_angle_matrix([1, 2, 3], 0.7)
    t = rng.normal(size=dim)
    R_fit, t_fit = kabsch(a, a @ R.T + t)
    np.testing.assert_allclose(R_fit, R, atol=1e-10)
    np.testing.assert_allclose(t_fit, t, atol=1e-10)


def test_kabsch_returns_a_rotation_even_for_mirrored_points():
    a = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    R, _ = kabsch(a, a * [1, 1, -1])  # a reflection: the best proper rotation, never det -1
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_pose_inverse_and_composition():
    T = Pose([0.1, -0.2, 0.3], quat_from_matrix(axis_angle_matrix([1, 0, 1], 0.9)))
    ident = T @ T.inverse()
    np.testing.assert_allclose(ident.matrix(), np.eye(4), atol=1e-12)
    p = np.array([0.5, 0.0, -0.1])
    np.testing.assert_allclose(T.inverse().transform(T.transform(p)), p, atol=1e-12)
