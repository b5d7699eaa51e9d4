"""Pinocchio and MuJoCo agree on the UR5, and IK reaches what FK produces."""

import numpy as np
import pytest

from lerobot_fold.geometry.transforms import rotation_angle


def test_pinocchio_fk_equals_mujoco_plate_pose(robot_world):
    import mujoco

    w = robot_world
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        w.data.qpos[w.arm_qpos] = q
        mujoco.mj_kinematics(w.model, w.data)
        sim = w.plate_pose()
        fk = w.kinematics.fk(q)
        assert np.linalg.norm(sim.position - fk.position) < 1e-6
        assert rotation_angle(sim.rotation, fk.rotation) < 1e-6
    w.reset()


def test_ik_reaches_random_reachable_plate_poses(robot_world):
    k = robot_world.kinematics
    rng = np.random.default_rng(1)
    for _ in range(30):
        q_true = robot_world.home_q + rng.uniform(-0.6, 0.6, 6)
        target = k.fk(q_true)
        res = k.ik(target, robot_world.home_q, max_iterations=200)
        reached = k.fk(res.q)
        assert res.converged
        assert np.linalg.norm(reached.position - target.position) < 1e-3
        assert np.degrees(rotation_angle(reached.rotation, target.rotation)) < 0.5


def test_ik_reports_an_unreachable_pose(robot_world):
    from lerobot_fold.geometry.transforms import Pose

    far = Pose(robot_world.robot_base_pose.position + [2.0, 0.0, 0.5], [1, 0, 0, 0])
    res = robot_world.kinematics.ik(far, robot_world.home_q)
    assert not res.converged and res.position_error_m > 0.5


def test_home_pose_is_50_cm_above_the_board(robot_world):
    w = robot_world
    plate_board = w.board_pose.inverse() @ w.plate_pose()
    assert plate_board.position[2] == pytest.approx(0.50, abs=0.005)
