"""A stand-in for ur_rtde's RTDEControlInterface / RTDEReceiveInterface that records what is sent.

It integrates servoL targets as if the arm reached them, can drop the connection after N commands,
and can enter a protective stop; used to test the UR5 robot's safety logic without an arm.
"""

import numpy as np


class FakeArm:
    def __init__(self, tcp=(0.0, -0.45, 0.35, np.pi, 0.0, 0.0), drop_after: int | None = None):
        self.tcp = list(tcp)
        self.q = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
        self.sent: list[tuple] = []
        self.calls: list[str] = []
        self.connected = True
        self.protective_stop = False
        self.drop_after = drop_after


class FakeControl:
    def __init__(self, arm: FakeArm):
        self.arm = arm

    def isConnected(self):
        return self.arm.connected

    def setTcp(self, pose):
        self.arm.calls.append("setTcp")
        return True

    def servoL(self, pose, speed, acceleration, dt, lookahead, gain):
        if not self.arm.connected:
            raise RuntimeError("RTDE control script is not running")
        self.arm.sent.append(("servoL", list(pose), speed, acceleration, dt, lookahead, gain))
        self.arm.tcp = list(pose)
        if self.arm.drop_after is not None and len(self.arm.sent) >= self.arm.drop_after:
            self.arm.connected = False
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
        return self.arm.protective_stop

    def getActualQ(self):
        return list(self.arm.q)

    def getActualTCPPose(self):
        return list(self.arm.tcp)

    def disconnect(self):
        pass


ARM = FakeArm()


def factory(robot_ip: str):
    """`--robot.rtde_factory=fake_rtde:factory`: interfaces to the module-level ``ARM``."""
    return FakeControl(ARM), FakeReceive(ARM)
