"""A stand-in for ur_rtde's RTDEControlInterface / RTDEReceiveInterface: a dry run without a controller.

`--robot.rtde_factory=lerobot_robot_ur5.fake_rtde:factory` connects the `ur5` plugin to a simulated
controller that records every command it gets and reaches each target at once: servoL moves the TCP
there, servoJ the joints (and the TCP to their forward kinematics). The arm starts at the twin's
home joints (`twin_home_joints`), so frames replayed from a `ur5_sim` recording (the `fold_replay`
camera) match its pose. Faults for tests of the stop logic: the link drops after N commands, or a
protective stop comes after N observations (``FAKE_RTDE_PROTECTIVE_STOP_AFTER`` in the environment
sets it for a command-line run).
"""

from __future__ import annotations

import os

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose

PROTECTIVE_STOP_ENV = "FAKE_RTDE_PROTECTIVE_STOP_AFTER"
# The twin's home: the plate 50 cm above the board's nominal place (`lerobot_fold.sim.world_config`).
_ROBOT_BASE_IN_WORLD = Pose([0.0, -0.40, 0.0], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
_HOME_IN_WORLD_Z = 0.50
_HOME_Q_GUESS = np.array([3.79, -1.84, -0.54, -2.8, 1.03, 0.78])


def _kinematics() -> UR5Kinematics:
    return UR5Kinematics(ToolGeometry().flange_pose().inverse())


def twin_home_joints() -> np.ndarray:
    """The simulated UR5's home joints: the plate 50 cm above the board's nominal place."""
    home_world = Pose([0.0, 0.0, BoardGeometry().base_height + _HOME_IN_WORLD_Z], [1.0, 0.0, 0.0, 0.0])
    res = _kinematics().ik(_ROBOT_BASE_IN_WORLD.inverse() @ home_world, _HOME_Q_GUESS, max_iterations=200)
    return res.q


def _rotvec(pose: Pose) -> list[float]:
    import cv2

    rvec, _ = cv2.Rodrigues(pose.rotation)
    return [*map(float, pose.position), *map(float, rvec.ravel())]


class FakeArm:
    """The simulated controller's state: joints, TCP (plate) pose, what was sent, the faults."""

    def __init__(
        self,
        q=None,
        tcp=None,
        drop_after: int | None = None,
        protective_stop_after: int | None = None,
    ):
        self.kinematics = _kinematics()
        self.q = list(twin_home_joints() if q is None else q)
        self.tcp = list(tcp) if tcp is not None else _rotvec(self.kinematics.fk(np.array(self.q)))
        self.sent: list[tuple] = []
        self.calls: list[str] = []
        self.connected = True
        self.protective_stop = False
        self.drop_after = drop_after
        self.protective_stop_after = protective_stop_after
        self.reads = 0

    def command(self, entry: tuple) -> None:
        if not self.connected:
            raise RuntimeError("RTDE control script is not running")
        self.sent.append(entry)
        if self.drop_after is not None and len(self.sent) >= self.drop_after:
            self.connected = False


class FakeControl:
    def __init__(self, arm: FakeArm):
        self.arm = arm

    def isConnected(self):
        return self.arm.connected

    def setTcp(self, pose):
        self.arm.calls.append("setTcp")
        return True

    def servoL(self, pose, speed, acceleration, dt, lookahead, gain):
        self.arm.command(("servoL", list(pose), speed, acceleration, dt, lookahead, gain))
        self.arm.tcp = list(pose)
        return True

    def servoJ(self, q, speed, acceleration, dt, lookahead, gain):
        self.arm.command(("servoJ", list(q), speed, acceleration, dt, lookahead, gain))
        self.arm.q = list(q)
        self.arm.tcp = _rotvec(self.arm.kinematics.fk(np.asarray(q, dtype=float)))
        return True

    def servoStop(self, *a):
        self.arm.calls.append("servoStop")

    def stopScript(self):
        self.arm.calls.append("stopScript")

    def disconnect(self):
        self.arm.calls.append("disconnect")


class FakeReceive:
    def __init__(self, arm: FakeArm):
        self.arm = arm

    def isConnected(self):
        return self.arm.connected

    def isProtectiveStopped(self):
        self.arm.reads += 1
        after = self.arm.protective_stop_after
        if after is not None and self.arm.reads > after:
            self.arm.protective_stop = True
        return self.arm.protective_stop

    def getActualQ(self):
        return list(self.arm.q)

    def getActualTCPPose(self):
        return list(self.arm.tcp)

    def disconnect(self):
        pass


ARM: FakeArm | None = None


def factory(robot_ip: str):
    """`--robot.rtde_factory=lerobot_robot_ur5.fake_rtde:factory`: interfaces to the module-level ``ARM``
    (a new one at home if none was set; ``FAKE_RTDE_PROTECTIVE_STOP_AFTER`` observations before a
    protective stop, if set)."""
    global ARM
    if ARM is None:
        after = os.environ.get(PROTECTIVE_STOP_ENV)
        ARM = FakeArm(protective_stop_after=int(after) if after else None)
    return FakeControl(ARM), FakeReceive(ARM)
