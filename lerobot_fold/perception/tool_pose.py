"""The plate pose from the ArUco cube (paper Sec. III-A-1): any visible face gives the end-effector vertex.

Every detected marker's four corners are expressed in the plate frame through the calibrated
marker-to-plate transforms (`ToolGeometry.marker_poses()`). RGB only: one PnP over all of them gives
T_cam_plate (both IPPE_SQUARE solutions of every marker as starts, Levenberg-Marquardt over every
corner). RGB-D: each marker's plane from its depth pixels and its corner rays cast onto that plane
give 3-D corners, and one rigid fit gives T_cam_plate, free of the planar flip ambiguity of a small
marker. Positions in metres; the returned pose is the plate frame in the world frame.
When no marker is visible the tracker says so: ``detected=False`` with the last pose and its age.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.geometry.camera import CameraIntrinsics, require_depth, require_extrinsics
from lerobot_fold.geometry.tool import ToolGeometry, marker_corners_in_plate
from lerobot_fold.geometry.transforms import Pose, kabsch, quat_from_matrix, rotation_angle
from lerobot_fold.perception.images import require_rgb, require_size
from lerobot_fold.utils.validation import (
    require_instance,
    require_integer,
    require_non_negative,
    require_positive,
)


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


# Candidate quads with a shorter perimeter cannot be decoded (a 4x4 marker with its border is 6 cells
# across: under 1 px a cell) and only cost time. OpenCV sets the limit as a rate of the searched
# image's larger side, so a small tracking window would otherwise admit every speck.
MIN_MARKER_PERIMETER_PX = 16
# Corner refinement window of the ArUco detector (pixels; OpenCV's parameter, its default is 5).
CORNER_REFINEMENT_WIN_PX = 3
# Small markers: bits read from this many samples per cell side, leaving out this share of each cell
# at its borders.
SMALL_MARKER_PIXELS_PER_CELL = 4
SMALL_MARKER_IGNORED_MARGIN = 0.3
# A tracking window narrower or lower than this (pixels) is not searched: the whole frame is.
MIN_SEARCH_WINDOW_PX = 16
# Depth pixels of a marker lie this far inside its outline (pixels), off the depth edge around it.
MARKER_DEPTH_INSET_PX = 1


@functools.cache
def _aruco_detector(
    refinement: int, image_side_px: int, small_markers: bool = False
) -> cv2.aruco.ArucoDetector:
    """A detector for images whose larger side is ``image_side_px``.

    ``small_markers``: markers of about 2 px a cell (the cube at 320 x 240): each cell's bit is read
    from 4 x 4 samples with 30% of the cell left out at its borders (OpenCV: 8 and 13%), where the
    blur of neighbouring cells would otherwise flip it.
    """
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = refinement
    params.cornerRefinementWinSize = CORNER_REFINEMENT_WIN_PX
    params.minMarkerPerimeterRate = max(
        MIN_MARKER_PERIMETER_PX / image_side_px, params.minMarkerPerimeterRate
    )
    if small_markers:
        params.perspectiveRemovePixelPerCell = SMALL_MARKER_PIXELS_PER_CELL
        params.perspectiveRemoveIgnoredMarginPerCell = SMALL_MARKER_IGNORED_MARGIN
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)


class ToolPoseTracker:
    """Plate pose per frame of one calibrated camera (``T_world_cam`` in the OpenCV camera frame).

    ``ambiguity_px``, ``window_fraction``, ``upsample_below_px``: see `update`. With depth (`_depth_pose`):
    a marker needs ``min_depth_pixels`` valid depth pixels and a plane fit within ``max_plane_rms_m``
    (RMS, metres) to count, and the rigid fit of all corners must be within ``max_fit_rms_m``.
    """

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Pose,
        tool: ToolGeometry | None = None,
        ambiguity_px: float = 0.5,
        window_fraction: float = 0.2,
        upsample_below_px: int = 480,
        min_depth_pixels: int = 12,
        max_plane_rms_m: float = 0.003,
        max_fit_rms_m: float = 0.005,
    ):
        owner = "ToolPoseTracker"
        require_instance(f"{owner} intrinsics", intrinsics, CameraIntrinsics)
        require_instance(f"{owner} T_world_cam", T_world_cam, Pose)
        if tool is not None:
            require_instance(f"{owner} tool", tool, ToolGeometry)
        require_non_negative(
            owner,
            ambiguity_px=ambiguity_px,
            window_fraction=window_fraction,
            upsample_below_px=upsample_below_px,
        )
        require_integer(owner, 3, min_depth_pixels=min_depth_pixels)  # a plane needs three points
        require_positive(owner, max_plane_rms_m=max_plane_rms_m, max_fit_rms_m=max_fit_rms_m)
        self.K, self.T_world_cam = intrinsics.matrix, require_extrinsics(T_world_cam)
        self.tool = tool or ToolGeometry()
        self.corners = marker_corners_in_plate(self.tool)
        # Sub-pixel corners keep the marker's scale unbiased, which RGB-only PnP needs for its depth;
        # with depth the scale comes from the depth image and contour line fits give finer directions.
        self.refinement = cv2.aruco.CORNER_REFINE_SUBPIX
        self.depth_refinement = cv2.aruco.CORNER_REFINE_CONTOUR
        self.intrinsics = intrinsics
        self.window_fraction = window_fraction
        self.ambiguity_px = ambiguity_px
        # In frames narrower than this the cube's markers are 10-15 px wide (about 2 px a cell): they
        # are read with finer bit sampling, and where none is found the search is repeated on the
        # image upsampled 2x.
        self.small_markers = intrinsics.width < upsample_below_px
        self.min_depth_pixels, self.max_plane_rms_m, self.max_fit_rms_m = (
            min_depth_pixels,
            max_plane_rms_m,
            max_fit_rms_m,
        )
        self.last: Pose | None = None
        self.age = 0

    def reset(self) -> None:
        self.last, self.age = None, 0

    def update(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> ToolPoseEstimate:
        """Estimate from one uint8 RGB frame (and, when given, its metric depth, H x W metres).

        A frame without a tool marker gives ``detected=False``. Each detected marker's two planar
        solutions (IPPE) start a Levenberg-Marquardt fit over every detected corner; the candidate with
        the least reprojection error wins, ties (within ``ambiguity_px``, the planar flip of a small
        marker) going to the one nearest the last pose. With depth, each marker's plane from its depth
        pixels fixes that ambiguity: the corners cast onto it give the pose by one rigid fit (`_depth_pose`).
        After a detection the next frame is searched in a window around the cube first
        (``window_fraction`` of the image width on each side), the whole frame when that fails; in
        frames narrower than ``upsample_below_px`` each failed search is repeated at twice the size.
        """
        rgb = require_size(require_rgb(rgb, "rgb"), self.intrinsics.width, self.intrinsics.height)
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if depth is not None:
            depth = require_depth(depth, self.intrinsics)
        refinement = self.refinement if depth is None else self.depth_refinement
        window = self._search_window() if self.last is not None and self.age == 0 else None
        used = self._search(refinement, grey, window) if window is not None else []
        if not used:  # no tracking window, or the tool left it: the whole frame
            used = self._search(refinement, grey, None)
        if not used:
            self.age += 1
            return ToolPoseEstimate(False, self.last, self.age if self.last is not None else 0)
        obj = np.concatenate([self.corners[i] for i, _ in used])
        img = np.concatenate([c for _, c in used])
        solved = self._depth_pose(used, depth) if depth is not None else None
        if solved is None:
            solved = self._pnp_pose(obj, img, used)
        if solved is None:
            self.age += 1
            return ToolPoseEstimate(False, self.last, self.age if self.last is not None else 0)
        rvec, tvec = solved
        proj, _ = cv2.projectPoints(obj, rvec, tvec, self.K, None)
        rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
        R, _ = cv2.Rodrigues(rvec)
        pose = self.T_world_cam @ Pose(tvec.ravel(), quat_from_matrix(R))
        self.last, self.age = pose, 0
        return ToolPoseEstimate(True, pose, 0, tuple(i for i, _ in used), rms)

    def _search_window(self) -> tuple[int, int, int, int] | None:
        """(u0, v0, u1, v1): a window around the cube where the last frame saw it."""
        T_cam_plate = self.T_world_cam.inverse() @ self.last
        centre = T_cam_plate.transform(self.tool.cube_pose().position)
        if centre[2] <= 0:
            return None
        u, v = (
            self.K[0, 0] * centre[0] / centre[2] + self.K[0, 2],
            self.K[1, 1] * centre[1] / centre[2] + self.K[1, 2],
        )
        half = self.window_fraction * self.intrinsics.width
        u0, v0 = int(max(u - half, 0)), int(max(v - half, 0))
        u1, v1 = int(min(u + half, self.intrinsics.width)), int(min(v + half, self.intrinsics.height))
        big_enough = u1 - u0 > MIN_SEARCH_WINDOW_PX and v1 - v0 > MIN_SEARCH_WINDOW_PX
        return (u0, v0, u1, v1) if big_enough else None

    def _search(self, refinement: int, grey: np.ndarray, window) -> list[tuple[int, np.ndarray]]:
        """Tool markers (id, 4 x 2 corners in full-frame pixels) in ``window`` (or the whole frame);
        in small frames a failed search is repeated at twice the size."""
        if window is not None:
            u0, v0, u1, v1 = window
            grey, offset = np.ascontiguousarray(grey[v0:v1, u0:u1]), np.array([u0, v0], float)
        else:
            offset = np.zeros(2)
        used = self._detect(refinement, grey)
        if not used and self.small_markers:
            big = cv2.resize(grey, None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC)
            # pixel centres: (x + 0.5) * 2 - 0.5 in the upsampled image
            used = [(i, (c + 0.5) / 2 - 0.5) for i, c in self._detect(refinement, big)]
        return [(i, c + offset) for i, c in used]

    def _detect(self, refinement: int, grey: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Tool markers (id, 4 x 2 corners in ``grey``'s pixels)."""
        try:
            found, ids, _ = _aruco_detector(refinement, max(grey.shape), self.small_markers).detectMarkers(
                grey
            )
        except cv2.error:
            # OpenCV's contour refinement asserts on a marker whose border yields too few contour
            # points (a sliver of a marker at a grazing angle): sub-pixel corners then.
            if refinement == cv2.aruco.CORNER_REFINE_SUBPIX:
                raise
            found, ids, _ = _aruco_detector(
                cv2.aruco.CORNER_REFINE_SUBPIX, max(grey.shape), self.small_markers
            ).detectMarkers(grey)
        if ids is None:
            return []
        return [
            (int(i), c.reshape(4, 2).astype(np.float64))
            for i, c in zip(ids.ravel(), found, strict=True)
            if int(i) in self.corners
        ]

    def _pnp_pose(self, obj: np.ndarray, img: np.ndarray, used) -> tuple[np.ndarray, np.ndarray] | None:
        """RGB-only T_cam_plate: each IPPE solution refined over every corner; ties go to the last pose."""
        candidates = []
        for rvec, tvec in self._planar_solutions(used):
            rvec, tvec = cv2.solvePnPRefineLM(obj, img, self.K, None, rvec, tvec)
            proj, _ = cv2.projectPoints(obj, rvec, tvec, self.K, None)
            rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
            if np.isfinite(rms) and tvec[2, 0] > 0:
                candidates.append((rms, rvec, tvec))
        if not candidates:
            return None
        best = min(c[0] for c in candidates)
        close = [c for c in candidates if c[0] <= best + self.ambiguity_px]
        _, rvec, tvec = min(close, key=lambda c: (self._rotation_from_last(c[1]), c[0]))
        return rvec, tvec

    def _planar_solutions(self, used) -> list[tuple[np.ndarray, np.ndarray]]:
        """T_cam_plate (rvec, tvec) from both IPPE_SQUARE solutions of every detected marker."""
        s = self.tool.marker_size / 2
        square = np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
        out = []
        for mid, corners in used:
            n, rvecs, tvecs, _ = cv2.solvePnPGeneric(
                square, corners, self.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
            )
            for rv, tv in zip(rvecs[:n], tvecs[:n], strict=True):
                R_cam_marker, _ = cv2.Rodrigues(rv)
                T_cam_plate = (
                    Pose(tv.ravel(), quat_from_matrix(R_cam_marker)) @ self.tool.marker_poses()[mid].inverse()
                )
                r, _ = cv2.Rodrigues(T_cam_plate.rotation)
                out.append((r, T_cam_plate.position.reshape(3, 1).astype(np.float64)))
        return out

    def _depth_pose(self, used, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """T_cam_plate from RGB-D: each marker's plane fitted to its depth pixels, its corner rays cast onto
        that plane, and one rigid fit (Kabsch) of all corners; None where depth does not support it."""
        d = depth
        model, measured = [], []
        Kinv = np.linalg.inv(self.K)
        h, w = d.shape
        for mid, corners in used:
            # the marker's pixels, MARKER_DEPTH_INSET_PX in from its outline, within its bounding box
            u0, v0 = np.maximum(np.floor(corners.min(0)).astype(int) - 1, 0)
            u1, v1 = np.minimum(np.ceil(corners.max(0)).astype(int) + 2, [w, h])
            mask = np.zeros((v1 - v0, u1 - u0), np.uint8)
            cv2.fillConvexPoly(mask, np.round(corners - [u0, v0]).astype(np.int32), 1)
            inset = 2 * MARKER_DEPTH_INSET_PX + 1
            mask = cv2.erode(mask, np.ones((inset, inset), np.uint8))
            box = d[v0:v1, u0:u1]
            v, u = np.nonzero((mask > 0) & np.isfinite(box) & (box > 0))
            v, u = v + v0, u + u0
            if len(u) < self.min_depth_pixels:
                continue
            rays = np.stack([u, v, np.ones_like(u)], -1) @ Kinv.T
            pts = rays * d[v, u][:, None]
            centre = pts.mean(0)
            _, sing, Vt = np.linalg.svd(pts - centre, full_matrices=False)
            normal = Vt[2]
            if sing[2] / np.sqrt(len(pts)) > self.max_plane_rms_m:  # not one flat face (occluded, an edge)
                continue
            corner_rays = np.column_stack([corners, np.ones(4)]) @ Kinv.T
            scale = (centre @ normal) / (corner_rays @ normal)
            model.append(self.corners[mid])
            measured.append(corner_rays * scale[:, None])
        if not model:
            return None
        A, B = np.concatenate(model), np.concatenate(measured)
        R, t = kabsch(A, B)
        if np.sqrt(np.mean(np.sum((A @ R.T + t - B) ** 2, axis=1))) > self.max_fit_rms_m:
            return None
        rvec, _ = cv2.Rodrigues(R)
        return rvec, t.reshape(3, 1)

    def _rotation_from_last(self, rvec) -> float:
        """Angle (rad) between a candidate's plate rotation and the last estimate's (0 before the first)."""
        if self.last is None:
            return 0.0
        R, _ = cv2.Rodrigues(rvec)
        return rotation_angle(self.T_world_cam.rotation @ R, self.last.rotation)
