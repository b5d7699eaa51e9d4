"""The paper's protocol in the world and the env: the board moves relative to a fixed robot workspace,
actions and observations are in the robot's base frame, every episode starts at home, and success is
Table I's (four sub-processes in order, then the classifier)."""

import numpy as np
import pytest

from lerobot_fold.geometry.transforms import Pose, rotation_angle
from lerobot_fold.sim.cameras import ROBOT_CAMERA
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.world import FoldWorld
from lerobot_fold.sim.world_config import (
    BOARD_OFFSET_M,
    BOARD_YAW_DEG,
    GARMENT_OFFSET_M,
    GARMENT_YAW_DEG,
    ROBOT_BASE_IN_WORLD,
    WorldConfig,
    sample_randomization,
)


def test_board_placement_spans_the_protocols_range():
    draws = [sample_randomization(s) for s in range(400)]
    offsets = np.array([d.board_offset for d in draws])
    yaws = np.rad2deg([d.board_yaw for d in draws])
    assert BOARD_OFFSET_M >= 0.05 and BOARD_YAW_DEG >= 10.0
    assert np.abs(offsets).max() <= BOARD_OFFSET_M and np.abs(yaws).max() <= BOARD_YAW_DEG
    assert offsets.min(axis=0).max() < -0.045 and offsets.max(axis=0).min() > 0.045
    assert yaws.min() < -9.0 and yaws.max() > 9.0
    garments = np.array([d.garment_offset for d in draws])
    assert GARMENT_OFFSET_M >= 0.02 and GARMENT_YAW_DEG >= 5.0
    assert np.abs(garments).max() > 0.018


@pytest.fixture(scope="module")
def two_worlds():
    a, b = FoldWorld(WorldConfig(seed=3)), FoldWorld(WorldConfig(seed=4))
    yield a, b
    a.close(), b.close()


def test_the_workspace_is_fixed_and_the_board_moves_in_it(two_worlds):
    a, b = two_worlds
    assert np.linalg.norm(a.board_pose.position - b.board_pose.position) > 0.01
    for w in (a, b):
        assert np.allclose(w.robot_base_pose.matrix(), ROBOT_BASE_IN_WORLD.matrix())
        assert np.allclose(w.home_pose.matrix(), a.home_pose.matrix())
        # The camera hangs in the workspace: its eye is the nominal one plus the seed's jitter,
        # whatever the board's pose.
        eye = np.array(ROBOT_CAMERA.eye) + w.randomization.camera_jitter[ROBOT_CAMERA.name]
        assert np.allclose(w.extrinsics("workspace").position, w.nominal_board_pose.transform(eye), atol=1e-6)
    # Home is the same place for the robot, so it is not 0.5 m above the same board point.
    assert np.linalg.norm(a.home_in_board.position[:2] - b.home_in_board.position[:2]) > 0.01
    assert a.home_in_board.position[2] == pytest.approx(0.50, abs=1e-9)


def test_actions_and_observations_are_in_the_robots_base_frame():
    env = FoldEnv(
        task="left_fold", seed=5, pixels=False, flat_keys=True, depth=False, success_classifier=False
    )
    try:
        obs, _ = env.reset(seed=5)
        w = env.world
        home = w.in_base(w.plate_pose())
        assert np.allclose(obs["agent_pos"][6:9], home.position, atol=1e-6)
        assert np.allclose(obs["agent_pos"][6:9], w.in_base(w.home_pose).position, atol=2e-3)
        T = w.camera_in_base("workspace")
        assert np.allclose(obs["extrinsics.workspace"], np.concatenate([T.position, T.quat]), atol=1e-6)
        # x of the base frame is +y of the world (the base is turned 90 degrees to face the board):
        # -x draws the plate back towards the robot.
        for _ in range(4):
            obs, _, _, _, info = env.step(np.array([-0.03, 0, 0, 0, 0, 0, 0], np.float32))
            assert info["clipped"] == []
        moved = w.plate_pose().position - w.robot_base_pose.transform(home.position)
        assert moved @ np.array([0.0, 1.0, 0.0]) == pytest.approx(-0.12, abs=0.01)
        assert abs(moved[0]) < 0.01 and abs(moved[2]) < 0.01
        assert obs["agent_pos"][6] - home.position[0] == pytest.approx(-0.12, abs=0.01)
    finally:
        env.close()


def test_every_episode_starts_at_home_whatever_the_board():
    env = FoldEnv(task="right_fold", pixels=False, success_classifier=False)
    try:
        starts = []
        for seed in (11, 12):
            obs, _ = env.reset(seed=seed)
            starts.append(obs["agent_pos"].astype(float))
        assert np.allclose(starts[0], starts[1], atol=1e-4)
        home = env.world.in_base(env.world.home_pose)
        p = Pose(starts[0][6:9], starts[0][9:13])
        assert np.linalg.norm(p.position - home.position) < 2e-3
        assert rotation_angle(p.rotation, home.rotation) < 1e-2
    finally:
        env.close()


class _Judge:
    def __init__(self, verdict: bool):
        self.verdict, self.calls = verdict, []

    def accepts(self, world, task):
        self.calls.append(task)
        return self.verdict


def test_success_needs_the_four_sub_processes_and_the_classifier():
    """The expert's fold solves all four sub-processes; while the judge rejects, it is no success, the
    reward says how far it got, and the episode goes on; once the judge accepts, it is one."""
    env = FoldEnv(task="left_fold", seed=1, pixels=False, max_episode_steps=200)
    try:
        env.reset(seed=1)
        judge = env.judge = _Judge(False)
        expert, rewards, info = FoldExpert(env), [], {}
        while not expert.done():
            _, reward, terminated, _, info = env.step(expert.act())
            rewards.append(reward)
            assert not terminated and not info["is_success"]
            if not all(info["phases"].values()):
                assert (
                    judge.calls == [] and info["classifier_accepted"] is None
                )  # asked once the four are solved
        assert info["sub_processes"] == 4 and rewards[-1] == 1.0
        assert info["classifier_accepted"] is False and len(judge.calls) >= 1
        assert set(np.round(np.array(rewards) * 4)) <= {0, 1, 2, 3, 4}
        assert list(rewards) == sorted(rewards)  # the sub-processes latch
        judge.verdict = True
        _, reward, terminated, _, info = env.step(np.zeros(7, np.float32))
        assert terminated and info["is_success"] and info["classifier_accepted"] is True
    finally:
        env.close()


def test_the_shipped_classifier_judges_by_default():
    env = FoldEnv(task="left_fold", seed=1, pixels=False)
    try:
        _, info = env.reset(seed=1)
        assert info["classifier_accepted"] is None and env.judge is not None
        assert FoldEnv(task="left_fold", success_classifier=False).judge is None
    finally:
        env.close()
