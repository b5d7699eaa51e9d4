"""`--robot.type=ur5`: the safety logic of the real-arm driver, against a fake RTDE interface."""

import numpy as np
import pytest

from lerobot_fold.geometry.action import ACTION_NAMES  # noqa: E402
from lerobot_robot_ur5 import UR5, UR5Config, fake_rtde  # noqa: E402
from lerobot_robot_ur5.ur5 import rotvec_to_pose  # noqa: E402


@pytest.fixture
def arm(tmp_path):
    fake_rtde.ARM = fake_rtde.FakeArm(
        q=[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], tcp=(0.0, -0.45, 0.35, np.pi, 0.0, 0.0)
    )
    robot = UR5(
        UR5Config(
            rtde_factory="lerobot_robot_ur5.fake_rtde:factory",
            calibration_dir=tmp_path,
            max_linear_step=0.02,
            max_angular_step=0.1,
        )
    )
    robot.connect()
    yield robot, fake_rtde.ARM
    if robot.control is not None:
        robot.disconnect()


def _action(dx=0.0, dy=0.0, dz=0.0, dq=(0.0, 0.0, 0.0, 0.0)):
    return dict(zip(ACTION_NAMES, [dx, dy, dz, *dq], strict=True))


def test_connect_sets_the_plate_as_tcp_and_reads_the_pose(arm):
    robot, fake = arm
    assert "setTcp" in fake.calls
    obs = robot.get_observation()
    assert set(robot.observation_features) <= set(obs)
    assert obs["plate_z.pos"] == pytest.approx(0.35)


def test_small_step_is_sent_as_is(arm):
    robot, fake = arm
    sent = robot.send_action(_action(dz=-0.01))
    assert sent["delta_z.vel"] == pytest.approx(-0.01)
    assert fake.sent[-1][1][2] == pytest.approx(0.34)
    assert fake.sent[-1][2:4] == (robot.config.speed, robot.config.acceleration)


def test_large_step_is_clipped_to_the_maximum(arm):
    robot, fake = arm
    sent = robot.send_action(_action(dx=0.5))
    assert np.hypot(sent["delta_x.vel"], sent["delta_y.vel"]) == pytest.approx(0.02)
    assert fake.sent[-1][1][0] == pytest.approx(0.02)


def test_rotation_step_is_clipped(arm):
    robot, fake = arm
    q = robot.commanded.quat
    turn = np.array([np.cos(0.5), 0, 0, np.sin(0.5)])  # 1 rad about z, composed below
    from lerobot_fold.geometry.transforms import quat_multiply

    goal = quat_multiply(q, turn)
    robot.send_action(_action(dq=tuple(goal - q)))
    R0 = rotvec_to_pose(
        fake_rtde.FakeArm(
            q=[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], tcp=(0.0, -0.45, 0.35, np.pi, 0.0, 0.0)
        ).tcp
    ).rotation
    R1 = rotvec_to_pose(fake.sent[-1][1]).rotation
    assert np.arccos((np.trace(R0.T @ R1) - 1) / 2) == pytest.approx(0.1, abs=1e-6)


def test_workspace_box_holds_the_plate(arm):
    robot, fake = arm
    for _ in range(40):
        robot.send_action(_action(dz=-0.02))
    assert fake.sent[-1][1][2] == pytest.approx(robot.config.workspace_low[2])


def test_dry_run_sends_nothing(tmp_path):
    fake_rtde.ARM = fake_rtde.FakeArm(
        q=[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], tcp=(0.0, -0.45, 0.35, np.pi, 0.0, 0.0)
    )
    robot = UR5(
        UR5Config(rtde_factory="lerobot_robot_ur5.fake_rtde:factory", calibration_dir=tmp_path, dry_run=True)
    )
    robot.connect()
    robot.send_action(_action(dz=-0.01))
    assert fake_rtde.ARM.sent == []
    assert robot.commanded.position[2] == pytest.approx(0.34)
    robot.disconnect()


def test_connection_lost_mid_episode_stops_the_arm_and_raises(arm):
    robot, fake = arm
    fake.drop_after = 3
    for _ in range(3):
        robot.send_action(_action(dz=-0.005))
    with pytest.raises(ConnectionError, match="lost mid-episode"):
        robot.send_action(_action(dz=-0.005))
    assert "servoStop" in fake.calls and "stopScript" in fake.calls
    assert len(fake.sent) == 3  # nothing more was sent after the link dropped


def test_protective_stop_raises(arm):
    robot, fake = arm
    fake.protective_stop = True
    with pytest.raises(RuntimeError, match="protective stop"):
        robot.get_observation()


def test_missing_action_key_is_a_clear_error(arm):
    robot, _ = arm
    with pytest.raises(ValueError, match="delta_qz"):
        robot.send_action(dict.fromkeys(ACTION_NAMES[:-1], 0.0))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(speed=3.0), "speed"),
        (dict(frequency=500.0), "frequency"),
        (dict(max_linear_step=0.0), "max_linear_step"),
    ],
)
def test_unsafe_config_is_refused(kwargs, field):
    with pytest.raises(ValueError, match=field):
        UR5Config(**kwargs)
