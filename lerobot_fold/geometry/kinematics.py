"""UR5 kinematics with pinocchio: forward and inverse kinematics of the plate frame.

The plate frame is the tool's contact frame (see `lerobot_fold.geometry.tool`); the base frame is the
UR5's ``base_link`` as mounted in the world by ``base_pose``. Angles in radians, lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.geometry.ur5 import JOINT_NAMES, T_WRIST3_TOOL0, ur5_urdf_path

# Practical joint limits (radians): the URDF allows +-2pi on most joints; we keep the arm in one
# configuration family (elbow up, wrist clear of the table).
JOINT_LOWER = np.array([-2 * np.pi, -np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi])
JOINT_UPPER = -JOINT_LOWER
# The largest joint change of one IK iteration (rad).
MAX_IK_STEP_RAD = 0.25


@dataclass
class IKResult:
    q: np.ndarray
    converged: bool
    position_error_m: float
    rotation_error_rad: float
    iterations: int


class UR5Kinematics:
    """Pinocchio model of the UR5 with an added ``plate`` frame.

    Args:
        plate_in_tool0: pose of the plate frame in the flange (``tool0``) frame.
        base_pose: pose of ``base_link`` in the world frame.
    """

    def __init__(self, plate_in_tool0: Pose, base_pose: Pose | None = None):
        self.model = pin.buildModelFromUrdf(str(ur5_urdf_path()))
        self.data = self.model.createData()
        self.base_pose = base_pose or Pose(np.zeros(3), [1, 0, 0, 0])
        wrist3 = self.model.getJointId("wrist_3_joint")
        placement = T_WRIST3_TOOL0 @ plate_in_tool0
        self.plate_frame = self.model.addFrame(
            pin.Frame(
                "plate", wrist3, 0, pin.SE3(placement.rotation, placement.position), pin.FrameType.OP_FRAME
            )
        )
        self.data = self.model.createData()
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        if tuple(names) != JOINT_NAMES:
            raise RuntimeError(f"unexpected UR5 joints {names}")
        self._base = pin.SE3(self.base_pose.rotation, self.base_pose.position)

    def fk(self, q: np.ndarray) -> Pose:
        """World pose of the plate frame for joint angles ``q`` (6,)."""
        q = np.asarray(q, dtype=float).reshape(6)
        pin.framesForwardKinematics(self.model, self.data, q)
        M = self._base * self.data.oMf[self.plate_frame]
        return Pose(M.translation.copy(), pin.Quaternion(M.rotation).coeffs()[[3, 0, 1, 2]])

    def ik(
        self,
        target: Pose,
        q0: np.ndarray,
        max_iterations: int = 60,
        damping: float = 1e-4,
        tol_position: float = 1e-5,
        tol_rotation: float = 1e-4,
    ) -> IKResult:
        """Damped least-squares IK of the plate frame to ``target`` (world frame), from ``q0``.

        Joint angles are wrapped into [-pi, pi] around ``q0`` and clipped to the joint limits.
        """
        goal = self._base.inverse() * pin.SE3(target.rotation, target.position)
        q = np.asarray(q0, dtype=float).copy()
        err = np.zeros(6)
        for it in range(1, max_iterations + 1):
            pin.framesForwardKinematics(self.model, self.data, q)
            current = self.data.oMf[self.plate_frame]
            # Error in the frame's local coordinates.
            err = pin.log6(current.actInv(goal)).vector
            if np.linalg.norm(err[:3]) < tol_position and np.linalg.norm(err[3:]) < tol_rotation:
                return IKResult(q, True, float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:])), it)
            J = pin.computeFrameJacobian(self.model, self.data, q, self.plate_frame, pin.LOCAL)
            J = -pin.Jlog6(current.actInv(goal).inverse()) @ J
            dq = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
            step = np.abs(dq).max()
            if step > MAX_IK_STEP_RAD:  # a full Newton step far from the goal overshoots into another branch
                dq *= MAX_IK_STEP_RAD / step
            q = q + dq
            q = q0 + (q - q0 + np.pi) % (2 * np.pi) - np.pi
            q = np.clip(q, JOINT_LOWER, JOINT_UPPER)
        return IKResult(
            q, False, float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:])), max_iterations
        )
