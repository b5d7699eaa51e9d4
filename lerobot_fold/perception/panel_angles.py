"""A hinged panel's angle from a depth image (paper Sec. III-A-2, later frames): the panel turns about its
known hinge, and its angle is the one whose rigid panel model best explains the depth image (a coarse
search near the previous frame's angle, or over [0, π] when the panel is lost there; then least squares
on the agreeing samples).

Angles in radians (0 flat, π folded over); depths in metres.
"""

from __future__ import annotations

import cv2
import numpy as np

from lerobot_fold.geometry.board import HINGED, BoardGeometry, hinges
from lerobot_fold.geometry.camera import CameraIntrinsics, require_depth, require_extrinsics
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.board_tracker_config import BoardTrackerConfig
from lerobot_fold.perception.images import require_mask, require_rgb
from lerobot_fold.utils.validation import require_choice, require_finite, require_instance

# Depth samples of a hinged panel: along the hinge within ± this share of its length from the
# centre, and outward over this share of the panel's width (clear of its edges).
PANEL_SAMPLES_ALONG = 0.42
PANEL_SAMPLES_OUT = (0.2, 0.92)
# A sample whose measured depth lies beyond the panel model by this many depth tolerances sees
# through where the panel would be (evidence against that angle).
SEE_THROUGH_TOLERANCES = 3
# Board surface pixels, lit or shaded (OpenCV HSV, 0..255): saturation at most, value at least.
BOARD_SURFACE_MAX_SATURATION = 60
BOARD_SURFACE_MIN_VALUE = 60


def board_coloured(rgb: np.ndarray) -> np.ndarray:
    """Pixels that may show the board's surface (lit or shaded): low saturation, not black."""
    hsv = cv2.cvtColor(require_rgb(rgb, "rgb"), cv2.COLOR_RGB2HSV)
    return cv2.inRange(hsv, (0, 0, BOARD_SURFACE_MIN_VALUE), (180, BOARD_SURFACE_MAX_SATURATION, 255)) > 0


class PanelAngleSearch:
    """The hinged panels' angles seen by one calibrated camera, each against its rigid panel model."""

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Pose,
        geometry: BoardGeometry,
        config: BoardTrackerConfig,
    ):
        owner = "PanelAngleSearch"
        require_instance(f"{owner} intrinsics", intrinsics, CameraIntrinsics)
        require_instance(f"{owner} T_world_cam", T_world_cam, Pose)
        require_instance(f"{owner} geometry", geometry, BoardGeometry)
        require_instance(f"{owner} config", config, BoardTrackerConfig)
        self.K, self.T_world_cam = intrinsics, require_extrinsics(T_world_cam)
        self.geom, self.config = geometry, config
        self.hinges = hinges(geometry)
        self.samples = {p: self._panel_samples(p) for p in HINGED}
        self._camera_board_of: Pose | None = None  # the board pose `_camera_board` was computed for

    def angle(
        self, panel: str, board_pose: Pose, depth: np.ndarray, board_px: np.ndarray, previous: float
    ) -> float | None:
        """``panel``'s angle in this frame (None: too few samples agree with any angle), searched near
        ``previous``; ``board_px``: the pixels that may show the board (`board_coloured`)."""
        owner = "PanelAngleSearch.angle"
        require_choice(f"{owner} panel", panel, self.hinges)
        require_instance(f"{owner} board_pose", board_pose, Pose)
        depth = require_depth(depth, self.K)
        board_px = require_mask(board_px, "board_px")
        if board_px.shape != depth.shape:
            raise ValueError(
                f"{owner}: board_px has shape {board_px.shape}, must be the depth image's {depth.shape}"
            )
        require_finite(owner, previous=previous)
        c = self.config
        step = c.angle_coarse_deg
        near = np.deg2rad(np.arange(-c.angle_track_deg, c.angle_track_deg + 1e-9, step)) + previous
        coarse = np.clip(near, 0.0, np.pi)
        score, _, agree = self._agreement(panel, board_pose, coarse, depth, board_px)
        if agree.sum(1).max() < c.min_samples:  # lost near the previous angle: search the whole sweep
            coarse = np.deg2rad(np.arange(0.0, 180.0 + 1e-9, step))
            score, _, _ = self._agreement(panel, board_pose, coarse, depth, board_px)
        # Ties (e.g. a panel hidden under the tool) go to the angle nearest the previous frame's.
        best = coarse[np.lexsort((np.abs(coarse - previous), -score))[0]]
        fine = best + np.deg2rad(np.arange(-c.angle_window_deg, c.angle_window_deg + 1e-9, c.angle_fine_deg))
        fine = np.clip(fine, 0.0, np.pi)
        score, residual, agree = self._agreement(panel, board_pose, fine, depth, board_px)
        if agree.sum(1).max() < c.min_samples:
            return None
        # Least squares on the samples that agree at the coarse optimum.
        core = agree[np.argmax(score)]
        sse = np.nansum(np.where(core[None, :], residual, np.nan) ** 2, axis=1)
        return float(fine[np.argmin(sse)])

    def _panel_samples(self, panel: str, n_along: int = 7, n_out: int = 5) -> tuple[np.ndarray, np.ndarray]:
        """Sample points on a hinged panel's top surface in hinge-local offsets (axis, outward) (N x 2)."""
        h = self.hinges[panel]
        a = np.linspace(-PANEL_SAMPLES_ALONG, PANEL_SAMPLES_ALONG, n_along) * h.length
        w = np.linspace(*PANEL_SAMPLES_OUT, n_out) * h.width
        A, W = np.meshgrid(a, w)
        return np.stack([A.ravel(), W.ravel()], -1), np.array([h.length, h.width])

    def _panel_points(self, panel: str, board_pose: Pose, angles: np.ndarray) -> np.ndarray:
        """Camera-frame points (len(angles) x N x 3) of the panel's camera-facing surface at each angle."""
        h = self.hinges[panel]
        offsets, _ = self.samples[panel]
        local = offsets[:, :1] * h.axis + offsets[:, 1:] * h.outward  # N x 3, board frame, flat
        k = h.axis
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        sin, cos = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
        R = np.eye(3) + sin * kx + (1 - cos) * (kx @ kx)  # A x 3 x 3, Rodrigues
        top = h.point + local @ R.transpose(0, 2, 1)
        normal = R[:, :, 2]
        T_cam_board, cam_board = self._camera_from_board(board_pose)
        facing_top = np.sum((cam_board - top.mean(1)) * normal, axis=1) > 0
        surface = top - (~facing_top)[:, None, None] * self.geom.panel_thickness * normal[:, None, :]
        return surface @ T_cam_board.rotation.T + T_cam_board.position

    def _camera_from_board(self, board_pose: Pose) -> tuple[Pose, np.ndarray]:
        """T_cam_board and the camera's position in the board frame (kept while the board pose is)."""
        if self._camera_board_of is not board_pose:
            T_cam_board = self.T_world_cam.inverse() @ board_pose
            self._camera_board, self._camera_board_of = (
                (T_cam_board, T_cam_board.inverse().position),
                board_pose,
            )
        return self._camera_board

    def _agreement(
        self, panel: str, board_pose: Pose, angles: np.ndarray, depth: np.ndarray, board_px: np.ndarray
    ):
        """Per angle: score (agreeing - see-through samples), per-sample depth residual, agreeing mask."""
        p = self._panel_points(panel, board_pose, angles)
        K = self.K
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.round(K.fx * p[..., 0] / z + K.cx)
            v = np.round(K.fy * p[..., 1] / z + K.cy)
        inside = (z > 0) & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
        u = np.where(inside, u, 0).astype(np.intp)
        v = np.where(inside, v, 0).astype(np.intp)
        measured = depth[v, u]
        residual = measured - z
        valid = inside & np.isfinite(measured) & (measured > 0)
        agree = valid & (np.abs(residual) < self.config.depth_tolerance_m) & board_px[v, u]
        see_through = valid & (residual > SEE_THROUGH_TOLERANCES * self.config.depth_tolerance_m)
        return agree.sum(1) - see_through.sum(1), np.where(valid, residual, np.nan), agree
