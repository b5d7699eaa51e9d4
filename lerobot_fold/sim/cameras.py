"""RGB-D cameras modelled on the Intel RealSense L515 (depth 640x480, 70 x 55 degree field of view).

Camera frame (OpenCV convention): x right, y down, z along the optical axis. MuJoCo cameras look
down their -z with y up, so ``R_world_cv = R_world_mujoco @ diag(1, -1, -1)``. Depth from the
renderer is metric (metres) along the optical axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.transforms import Pose, quat_from_matrix

CV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraPlacement:
    """Where a camera sits: ``eye`` and ``target`` in the board frame (metres)."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]


# Both look down on the board from behind it (the UR5 stands in front), from opposite corners:
# the demonstrator's and the robot's views differ, as in the paper. They stand in their workspaces
# (placed round the board's nominal place); the robot's camera is far enough back that the whole
# board stays in view wherever a seed puts it (±5 cm, ±10°: at least 4 px to spare at 320 x 240 on
# the 12 most displaced boards of 3000 seeds).
ROBOT_CAMERA = CameraPlacement("workspace", (-0.46, 0.59, 0.74), (0.0, 0.0, 0.05))
DEMONSTRATOR_CAMERA = CameraPlacement("demonstrator", (0.50, 0.40, 0.64), (0.0, 0.02, 0.10))


def look_at_quat(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """MuJoCo camera orientation (w, x, y, z) looking from ``eye`` at ``target``."""
    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-6:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, forward)
    return quat_from_matrix(np.column_stack([right, cam_up, -forward]))


def camera_extrinsics(cam_pos: np.ndarray, cam_xmat: np.ndarray) -> Pose:
    """``T_world_cam`` (OpenCV camera frame) from MuJoCo's camera position and 3x3 orientation.

    The position is copied: ``mjData.cam_xpos`` rows change with the next ``mj_forward``.
    """
    return Pose(
        np.array(cam_pos, float), quat_from_matrix(np.asarray(cam_xmat).reshape(3, 3) @ CV_FROM_MUJOCO)
    )
