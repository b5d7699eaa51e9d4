"""The pinhole camera model: intrinsics, extrinsics, projection, depth back-projection, ray casting.

Frames: the camera frame follows OpenCV (x right, y down, z along the optical axis); extrinsics are
``T_world_cam`` (`lerobot_fold.geometry.transforms.Pose`) mapping camera-frame points to the world. Pixels are
(u right, v down) with (0, 0) the centre of the top-left pixel. Depth is metric (metres) along z.
The board frame (`lerobot_fold.geometry.board`), in which graphs are compared, is estimated from pixels
by `lerobot_fold.perception.board_vertices`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.transforms import Pose

# Rendered image sizes (pixels) the simulated cameras accept, and the robot and env configs check.
IMAGE_WIDTH_RANGE = (16, 1920)
IMAGE_HEIGHT_RANGE = (16, 1080)
# Millimetres per metre: a robot's depth reaches LeRobot as uint16 millimetres (its depth convention;
# LeRobot's own MM_PER_METRE sits in lerobot.datasets, which the floor does not import).
MM_PER_M = 1000.0

L515_NATIVE_SIZE = (640, 480)  # (width, height) pixels
L515_FOVY_DEG = 55.0


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels for an image of ``width`` x ``height`` (no distortion)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        values = np.array([self.fx, self.fy, self.cx, self.cy], dtype=float)
        if not np.all(np.isfinite(values)):
            raise ValueError(
                f"camera intrinsics contain NaN or inf: {self}; recalibrate or pass the "
                "values from the camera's metadata (observation.state camera entries)"
            )
        if self.fx <= 0 or self.fy <= 0 or self.width < 1 or self.height < 1:
            raise ValueError(f"camera intrinsics need positive focal lengths and image size, got {self}")

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float = L515_FOVY_DEG) -> "CameraIntrinsics":
        if not (np.isfinite(fovy_deg) and 0 < fovy_deg < 180):
            raise ValueError(f"fovy_deg={fovy_deg} must be in (0, 180) degrees (a pinhole camera)")
        f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
        return cls(width, height, f, f, (width - 1) / 2, (height - 1) / 2)

    @classmethod
    def from_dict(cls, d: dict) -> "CameraIntrinsics":
        return cls(
            int(d["width"]), int(d["height"]), float(d["fx"]), float(d["fy"]), float(d["cx"]), float(d["cy"])
        )

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def scaled(self, width: int, height: int) -> "CameraIntrinsics":
        """The same camera at another image size (pixel centres kept aligned)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5
        )

    def to_dict(self) -> dict:
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
        }


def require_extrinsics(T_world_cam: Pose) -> Pose:
    """``T_world_cam`` itself; ``ValueError`` if it holds NaN or inf."""
    if not (np.all(np.isfinite(T_world_cam.position)) and np.all(np.isfinite(T_world_cam.quat))):
        raise ValueError("camera extrinsics T_world_cam contain NaN or inf; recalibrate the camera")
    return T_world_cam


def require_depth(depth: np.ndarray | None, K: CameraIntrinsics, name: str = "depth") -> np.ndarray:
    """``depth`` as float64 H x W metres matching ``K``; ``ValueError`` if missing, misshaped or all
    invalid."""
    if depth is None:
        raise ValueError(
            f"{name} is missing: this step needs the RGB-D camera's depth image "
            "(FoldEnv(depth=True), or the dataset's observation.depth.<camera>)"
        )
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim == 3 and d.shape[-1] == 1:
        d = d[..., 0]
    if d.shape != (K.height, K.width):
        raise ValueError(f"{name} has shape {d.shape}, the camera intrinsics expect {(K.height, K.width)}")
    if not np.any(np.isfinite(d) & (d > 0)):
        raise ValueError(f"{name} holds no valid (finite, positive) value: is the depth stream running?")
    return d


def backproject(depth: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose | None = None) -> np.ndarray:
    """Metric depth (H x W, metres) to 3-D points (H x W x 3), in the camera or world frame."""
    depth = require_depth(depth, K)
    v, u = np.mgrid[0 : K.height, 0 : K.width]
    pts = np.stack([(u - K.cx) / K.fx * depth, (v - K.cy) / K.fy * depth, depth], axis=-1)
    return pts if T_world_cam is None else T_world_cam.transform(pts)


def backproject_pixels(
    uv: np.ndarray, depth: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose | None = None
) -> np.ndarray:
    """Pixels (N x 2, u v) with their depths (N,) to 3-D points (N x 3), camera or world frame."""
    uv, z = np.asarray(uv, float).reshape(-1, 2), np.asarray(depth, float).reshape(-1)
    pts = np.stack([(uv[:, 0] - K.cx) / K.fx * z, (uv[:, 1] - K.cy) / K.fy * z, z], axis=-1)
    return pts if T_world_cam is None else T_world_cam.transform(pts)


def project(points_world: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose) -> np.ndarray:
    """World points (..., 3) to pixel coordinates (..., 2) (u right, v down)."""
    points_world = np.asarray(points_world, float)
    if points_world.shape[-1:] != (3,) or not np.all(np.isfinite(points_world)):
        raise ValueError(
            f"project needs finite world points [..., 3], got shape {points_world.shape}"
            f"{'' if points_world.shape[-1:] != (3,) else ' with NaN or inf'}"
        )
    p = T_world_cam.inverse().transform(points_world)
    return np.stack([K.fx * p[..., 0] / p[..., 2] + K.cx, K.fy * p[..., 1] / p[..., 2] + K.cy], -1)


def camera_depth(points_world: np.ndarray, T_world_cam: Pose) -> np.ndarray:
    """Depth (..., metres along the optical axis) of world points."""
    return T_world_cam.inverse().transform(points_world)[..., 2]


def pixel_rays(uv: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The camera centre (3,) and unit ray directions (N x 3) through pixels (N x 2), world frame."""
    uv = np.asarray(uv, float).reshape(-1, 2)
    d_cam = np.stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))], -1)
    d = d_cam @ T_world_cam.rotation.T
    return T_world_cam.position, d / np.linalg.norm(d, axis=1, keepdims=True)


def intersect_plane(
    uv: np.ndarray, K: CameraIntrinsics, T_world_cam: Pose, point: np.ndarray, normal: np.ndarray
) -> np.ndarray:
    """World points (N x 3) where pixel rays meet the plane through ``point`` with ``normal`` (NaN if
    parallel)."""
    origin, d = pixel_rays(uv, K, T_world_cam)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    denom = d @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        s = ((np.asarray(point, float) - origin) @ n) / denom
    s = np.where(np.abs(denom) > 1e-9, s, np.nan)
    return origin + s[:, None] * d
