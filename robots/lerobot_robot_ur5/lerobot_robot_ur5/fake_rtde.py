"""A stand-in for ur_rtde's RTDEControlInterface / RTDEReceiveInterface: a dry run without a controller.

`--robot.rtde_factory=lerobot_robot_ur5.fake_rtde:factory` connects the `ur5` plugin to a simulated
controller that records every command it gets and reaches each target at once: servoL moves the TCP
there, servoJ the joints (and the TCP to their forward kinematics). The arm starts at the twin's
home joints (`twin_home_joints`), so frames replayed from a `ur5_sim` recording (the `fold_replay`
camera) match its pose. Faults for tests of the stop logic: the link drops after N commands, or a
protective stop comes (``protective_stop``; for a command-line run, once the file that
``FAKE_RTDE_PROTECTIVE_STOP_FILE`` in the environment names exists). ``FAKE_RTDE_LOG`` names a
JSON-lines file that gets every command and call, for a test to read what a command-line run did.
"""

from __future__ import annotations

import json
import os

import numpy as np

from lerobot_fold.geometry.board import BoardGeometry
from lerobot_fold.geometry.kinematics import UR5Kinematics
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose
from lerobot_robot_ur5.ur5 import pose_to_rotvec

PROTECTIVE_STOP_ENV = "FAKE_RTDE_PROTECTIVE_STOP_FILE"
LOG_ENV = "FAKE_RTDE_LOG"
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


class FakeArm:
    """The simulated controller's state: joints, TCP (plate) pose, what was sent, the faults."""

    def __init__(
        self,
        q=None,
        tcp=None,
        drop_after: int | None = None,
        protective_stop_file: str | None = None,
        log: str | None = None,
    ):
        self.kinematics = _kinematics()
        self.q = list(twin_home_joints() if q is None else q)
        self.tcp = list(tcp) if tcp is not None else pose_to_rotvec(self.kinematics.fk(np.array(self.q)))
        self.sent: list[tuple] = []
        self.calls: list[str] = []
        self.connected = True
        self.protective_stop = False
        self.drop_after = drop_after
        self.protective_stop_file = protective_stop_file
        self.log = log

    def record(self, **entry) -> None:
        if self.log:
            with open(self.log, "a") as f:
                f.write(json.dumps(entry) + "\n")

    def call(self, name: str) -> None:
        self.calls.append(name)
        self.record(call=name)

    def command(self, entry: tuple) -> None:
        if not self.connected:
            raise RuntimeError("RTDE control script is not running")
        self.sent.append(entry)
        self.record(
            command=entry[0], target=list(map(float, entry[1])), speed=entry[2], acceleration=entry[3]
        )
        if self.drop_after is not None and len(self.sent) >= self.drop_after:
            self.connected = False


class FakeControl:
    def __init__(self, arm: FakeArm):
        self.arm = arm

    def isConnected(self):
        return self.arm.connected

    def setTcp(self, pose):
        self.arm.call("setTcp")
        return True

    def servoL(self, pose, speed, acceleration, dt, lookahead, gain):
        self.arm.command(("servoL", list(pose), speed, acceleration, dt, lookahead, gain))
        self.arm.tcp = list(pose)
        return True

    def servoJ(self, q, speed, acceleration, dt, lookahead, gain):
        self.arm.command(("servoJ", list(q), speed, acceleration, dt, lookahead, gain))
        self.arm.q = list(q)
        self.arm.tcp = pose_to_rotvec(self.arm.kinematics.fk(np.asarray(q, dtype=float)))
        return True

    def servoStop(self, *a):
        self.arm.call("servoStop")

    def stopScript(self):
        self.arm.call("stopScript")

    def disconnect(self):
        self.arm.call("disconnect")


class FakeReceive:
    def __init__(self, arm: FakeArm):
        self.arm = arm

    def isConnected(self):
        return self.arm.connected

    def isProtectiveStopped(self):
        trigger = self.arm.protective_stop_file
        if trigger and not self.arm.protective_stop and os.path.exists(trigger):
            self.arm.protective_stop = True
            self.arm.record(call="protective_stop")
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
    (a new one at home if none was set, its faults and log from the environment)."""
    global ARM
    if ARM is None:
        ARM = FakeArm(protective_stop_file=os.environ.get(PROTECTIVE_STOP_ENV), log=os.environ.get(LOG_ENV))
    return FakeControl(ARM), FakeReceive(ARM)
