"""The plate pose from the ArUco cube (paper Sec. III-A-1): any visible face gives the end-effector vertex.

Every detected marker's four corners (refined to sub-pixel) are expressed in the plate frame through
the calibrated marker-to-plate transforms (`ToolGeometry.marker_poses()`), and one PnP over all of
them gives T_cam_plate (IPPE_SQUARE on the best single marker as the start, then Levenberg-Marquardt
over every corner). Positions in metres; the returned pose is the plate frame in the world frame.
When no marker is visible the tracker says so: ``detected=False`` with the last pose and its age.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.perception.images import require_rgb
from lerobot_fold.perception.camera import CameraIntrinsics, require_extrinsics
from lerobot_fold.sim.tool import ToolGeometry
from lerobot_fold.transforms import Pose, quat_from_matrix


@dataclass
class ToolPoseEstimate:
    """detected: a marker was seen in this frame; pose_world: the plate pose (this frame's, or the last
    one when not detected; None before the first detection); age_frames: frames since that pose;
    marker_ids: markers used; reprojection_error_px: RMS over their corners."""

    detected: bool
    pose_world: Pose | None
    age_frames: int
    marker_ids: tuple[int, ...] = ()
    reprojection_error_px: float = float("nan")


def marker_corners_in_plate(tool: ToolGeometry) -> dict[int, np.ndarray]:
    """Each marker's 4 corners (OpenCV order: top-left, top-right, bottom-right, bottom-left) in the plate frame."""
    s = tool.marker_size / 2
    local = np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
    return {mid: pose.transform(local) for mid, pose in tool.marker_poses().items()}


def _aruco_detector() -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)


class ToolPoseTracker:
    """Plate pose per frame of one calibrated camera (``T_world_cam`` in the OpenCV camera frame)."""

    def __init__(self, intrinsics: CameraIntrinsics, T_world_cam: Pose, tool: ToolGeometry | None = None):
        self.K, self.T_world_cam = intrinsics.matrix, require_extrinsics(T_world_cam)
        self.tool = tool or ToolGeometry()
        self.corners = marker_corners_in_plate(self.tool)
        self.detector = _aruco_detector()
        self.last: Pose | None = None
        self.age = 0

    def reset(self) -> None:
        self.last, self.age = None, 0

    def update(self, rgb: np.ndarray) -> ToolPoseEstimate:
        """Estimate from one uint8 RGB frame; a frame without a tool marker gives ``detected=False``."""
        grey = cv2.cvtColor(require_rgb(rgb, "rgb"), cv2.COLOR_RGB2GRAY)
        found, ids, _ = self.detector.detectMarkers(grey)
        used = [] if ids is None else [(int(i), c.reshape(4, 2)) for i, c in zip(ids.ravel(), found)
                                        if int(i) in self.corners]
        if not used:
            self.age += 1
            return ToolPoseEstimate(False, self.last, self.age if self.last is not None else 0)
        obj = np.concatenate([self.corners[i] for i, _ in used])
        img = np.concatenate([c for _, c in used]).astype(np.float64)
        rvec, tvec = self._initial_guess(used)
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, self.K, None, rvec, tvec)
        proj, _ = cv2.projectPoints(obj, rvec, tvec, self.K, None)
        rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
        R, _ = cv2.Rodrigues(rvec)
        pose = self.T_world_cam @ Pose(tvec.ravel(), quat_from_matrix(R))
        self.last, self.age = pose, 0
        return ToolPoseEstimate(True, pose, 0, tuple(i for i, _ in used), rms)

    def _initial_guess(self, used) -> tuple[np.ndarray, np.ndarray]:
        """T_cam_plate from the marker with the largest image area (IPPE_SQUARE)."""
        s = self.tool.marker_size / 2
        square = np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
        mid, corners = max(used, key=lambda u: cv2.contourArea(u[1].astype(np.float32)))
        ok, rvec, tvec = cv2.solvePnP(square, corners.astype(np.float64), self.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            raise RuntimeError(f"solvePnP failed on marker {mid}")
        R_cam_marker, _ = cv2.Rodrigues(rvec)
        T_cam_marker = Pose(tvec.ravel(), quat_from_matrix(R_cam_marker))
        T_cam_plate = T_cam_marker @ self.tool.marker_poses()[mid].inverse()
        rv, _ = cv2.Rodrigues(T_cam_plate.rotation)
        return rv, T_cam_plate.position.reshape(3, 1).astype(np.float64)
