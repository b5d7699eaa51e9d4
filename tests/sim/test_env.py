"""`lerobot_fold/Fold-v0`: spaces, actions, safety limits, bad input."""

import gymnasium as gym
import numpy as np
import pytest

from lerobot_fold.geometry.action import (
    ActionLimits,
    apply_delta_pose,
    delta_between,
    frame_to_base,
    quat_left_matrix,
)
from lerobot_fold.geometry.transforms import (
    Pose,
    axis_angle_matrix,
    quat_from_matrix,
    quat_multiply,
    rotation_angle,
)
from lerobot_fold.sim.env import FoldEnv


@pytest.fixture(scope="module")
def env():
    e = gym.make("lerobot_fold/Fold-v0", task="left_fold", garment="tshirt", seed=2)
    e.reset(seed=2)
    yield e
    e.close()


def test_observations_match_the_declared_spaces(env):
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    assert obs["pixels"]["workspace"].shape == (240, 320, 3)
    assert obs["depth"]["workspace"].dtype == np.float32
    assert set(info["phases"]) == {"approaching", "lifting", "rotating", "pushing"}
    assert info["is_success"] is False
    assert env.render().shape == (240, 320, 3)


def test_delta_pose_action_moves_the_plate(env):
    env.reset(seed=2)
    w = env.unwrapped.world
    before = w.plate_pose()
    a = np.array([0.0, 0.0, -0.03, 0.0, 0.0, 0.0, 0.0], np.float32)
    for _ in range(4):
        obs, reward, terminated, truncated, info = env.step(a)
    after = w.plate_pose()
    assert info["clipped"] == []
    assert after.position[2] - before.position[2] == pytest.approx(-0.12, abs=0.01)
    assert np.allclose(obs["agent_pos"][6:9], w.in_base(after).position, atol=1e-6)
    assert not any(info["phases"].values()) and reward == 0.0


def test_quaternion_delta_is_renormalised():
    start = Pose([0.0, 0.0, 0.3], [1, 0, 0, 0])
    goal = Pose([0.01, 0.0, 0.3], [np.cos(0.1), 0.0, 0.0, np.sin(0.1)])
    new, clipped = apply_delta_pose(start, delta_between(start, goal), ActionLimits())
    assert clipped == [] and np.allclose(new.position, goal.position)
    assert rotation_angle(new.rotation, goal.rotation) < 1e-9
    # A non-unit sum is renormalised: adding the same quaternion again keeps the orientation.
    same, _ = apply_delta_pose(goal, np.concatenate([np.zeros(3), goal.quat]), ActionLimits())
    assert rotation_angle(same.rotation, goal.rotation) < 1e-9


def test_limits_clip_and_say_why():
    limits = ActionLimits(max_linear_step=0.05, max_angular_step=0.2)
    start = Pose([0.0, 0.0, 0.3], [1, 0, 0, 0])
    big = np.array([0.3, 0.0, 0.0, 0, 0, 0, 0])
    new, clipped = apply_delta_pose(start, big, limits)
    assert np.linalg.norm(new.position - start.position) == pytest.approx(0.05)
    assert any("max_linear_step" in c for c in clipped)
    turn = delta_between(start, Pose(start.position, [np.cos(0.5), 0, 0, np.sin(0.5)]))
    new, clipped = apply_delta_pose(start, turn, limits)
    assert rotation_angle(start.rotation, new.rotation) == pytest.approx(0.2, abs=1e-6)
    assert any("max_angular_step" in c for c in clipped)
    down = np.array([0.0, 0.0, -0.05, 0, 0, 0, 0])
    low = Pose([0.5, 0.0, 0.0], [1, 0, 0, 0])
    new, clipped = apply_delta_pose(low, down, limits)
    assert new.position[2] == pytest.approx(limits.workspace_low[2])
    assert any("workspace box" in c for c in clipped)


@pytest.mark.parametrize("limit", [0.3, 0.05])  # 0.05 rad: the angular limit clips every step
def test_a_board_frame_action_is_the_same_motion_in_the_base_frame(limit):
    """frame_to_base: a step integrated in the board's frame and carried into the base frame lands where
    the mapped action takes the base-frame pose (each quaternion in its w >= 0 form, as the env keeps the
    commanded pose), through every sign of the quaternions and with the limits clipping; M is orthogonal."""
    rng = np.random.default_rng(5)
    q, b = rng.normal(size=4), rng.normal(size=4)
    np.testing.assert_allclose(quat_left_matrix(q) @ b, quat_multiply(q, b), atol=1e-12)
    board = Pose([0.45, -0.05, 0.02], quat_from_matrix(axis_angle_matrix([0, 0, 1], 2.9)))
    limits = ActionLimits(max_angular_step=limit)
    in_board = Pose([0.1, 0.2, 0.3], quat_from_matrix(axis_angle_matrix([1, 0, 0], 2.5)))  # inside the box
    signs = set()
    for _ in range(40):
        a = np.concatenate([rng.normal(size=3) * 0.02, rng.normal(size=4) * 0.3])
        base = board @ in_board  # w >= 0, as the env's commanded pose
        M = frame_to_base(board, base.quat)
        np.testing.assert_allclose(M.T @ M, np.eye(7), atol=1e-12)
        signs.add(float(np.sign(M[3, 3] * board.quat[0])))
        moved, clipped_board = apply_delta_pose(in_board, a, limits)
        sent, clipped_base = apply_delta_pose(base, M @ a, limits)
        want = board @ moved
        np.testing.assert_allclose(sent.position, want.position, atol=1e-12)
        assert rotation_angle(sent.rotation, want.rotation) < 1e-6  # arccos's resolution near 1
        assert len(clipped_board) == len(clipped_base)
        in_board = Pose(moved.position, quat_from_matrix(moved.rotation))
    assert signs == {1.0, -1.0}  # both signs were needed


def test_clipped_step_is_reported_by_the_env(env):
    env.reset(seed=2)
    *_, info = env.step(np.array([0.0, 0.0, 0.2, 0, 0, 0, 0], np.float32))
    assert any("max_linear_step" in c for c in info["clipped"])


@pytest.mark.parametrize(
    "bad",
    [
        np.full(7, np.nan, np.float32),
        np.zeros(6, np.float32),
        np.zeros((1, 7), np.float32),
        np.array([0, 0, np.inf, 0, 0, 0, 0], np.float32),
    ],
)
def test_bad_action_raises_and_leaves_the_world_as_it_was(env, bad):
    env.reset(seed=2)
    w = env.unwrapped.world
    qpos, target = w.data.qpos.copy(), w.plate_target
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    assert np.array_equal(w.data.qpos, qpos) and w.plate_target is target


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(task="diagonal_fold"), "task"),
        (dict(garment="sock"), "garment"),
        (dict(embodiment="octopus"), "embodiment"),
        (dict(control_dt=0.0123), "control_dt"),
    ],
)
def test_unknown_names_raise_a_clear_error(kwargs, field):
    with pytest.raises(ValueError, match=field):
        FoldEnv(**kwargs)


def test_doing_nothing_reaches_no_phase_and_truncates():
    env = FoldEnv(task="right_fold", seed=4, depth=False, max_episode_steps=15)
    env.reset(seed=4)
    for _ in range(15):
        _, reward, terminated, truncated, info = env.step(np.zeros(7, np.float32))
    assert truncated and not terminated and reward == 0.0
    assert not any(info["phases"].values())
    env.close()
