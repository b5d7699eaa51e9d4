"""RGB-D cameras modelled on the Intel RealSense L515 (depth 640x480, 70 x 55 degree field of view).

Camera frame (OpenCV convention): x right, y down, z along the optical axis. MuJoCo cameras look
down their -z with y up, so ``R_world_cv = R_world_mujoco @ diag(1, -1, -1)``. Depth from the
renderer is metric (metres) along the optical axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.transforms import Pose, quat_from_matrix

L515_NATIVE_SIZE = (640, 480)  # (width, height) pixels
L515_FOVY_DEG = 55.0
CV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels for an image of ``width`` x ``height``."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float = L515_FOVY_DEG) -> "CameraIntrinsics":
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        return cls(width, height, f, f, (width - 1) / 2, (height - 1) / 2)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def to_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy}


@dataclass(frozen=True)
class CameraPlacement:
    """Where a camera sits: ``eye`` and ``target`` in the board frame (metres)."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]


# Both look down on the board from behind it (the UR5 stands in front), from opposite corners:
# the demonstrator's and the robot's views differ, as in the paper.
ROBOT_CAMERA = CameraPlacement("workspace", (-0.40, 0.52, 0.66), (0.0, 0.02, 0.10))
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
    """``T_world_cam`` (OpenCV camera frame) from MuJoCo's camera position and 3x3 orientation."""
    return Pose(cam_pos, quat_from_matrix(np.asarray(cam_xmat).reshape(3, 3) @ CV_FROM_MUJOCO))


def backproject(depth: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose | None = None) -> np.ndarray:
    """Metric depth (H x W, metres) to 3-D points (H x W x 3), in the camera or world frame."""
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim == 3 and depth.shape[-1] == 1:
        depth = depth[..., 0]
    if depth.shape != (K.height, K.width):
        raise ValueError(f"depth has shape {depth.shape}, intrinsics expect {(K.height, K.width)}")
    if not np.all(np.isfinite(K.matrix)):
        raise ValueError("camera intrinsics contain NaN or inf")
    v, u = np.mgrid[0:K.height, 0:K.width]
    pts = np.stack([(u - K.cx) / K.fx * depth, (v - K.cy) / K.fy * depth, depth], axis=-1)
    return pts if T_world_cam is None else T_world_cam.transform(pts)


def project(points_world: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose) -> np.ndarray:
    """World points (..., 3) to pixel coordinates (..., 2) (u right, v down)."""
    p = T_world_cam.inverse().transform(points_world)
    return np.stack([K.fx * p[..., 0] / p[..., 2] + K.cx, K.fy * p[..., 1] / p[..., 2] + K.cy], -1)
