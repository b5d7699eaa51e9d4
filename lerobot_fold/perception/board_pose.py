"""The board's frame in a first RGB-D frame with its panels flat (paper Sec. III-A-2): Harris corners, the
board's known outline, and a planar rigid fit between them.

The board's pixels (`garment_mask.board_region`) are back-projected with depth; their top plane and
minimum-area rectangle give a first board frame (`coarse_board_pose`), which the board's known outline
(`BoardGeometry`) turns into predicted key points (outer corners, hinge-line ends). Harris corners near
each prediction, cast onto the board plane, refine the frame by a planar rigid fit (Kabsch,
`refine_board_pose`).

All points are in metres, in the world frame unless a name says ``board``; angles in radians.
"""

from __future__ import annotations

import cv2
import numpy as np

from lerobot_fold.geometry.board import HINGED, PANELS, BoardGeometry, panel_corners
from lerobot_fold.geometry.camera import CameraIntrinsics, intersect_plane, project, require_depth
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, kabsch
from lerobot_fold.perception.board_tracker_config import BoardTrackerConfig
from lerobot_fold.perception.images import require_mask, require_rgb
from lerobot_fold.utils.validation import require_instance, require_points

# Harris corners are searched in the board region dilated by a square kernel of this side (pixels),
# so that corners on the region's outline count.
HARRIS_REGION_DILATION_PX = 7
# `cv2.cornerSubPix`: half-size of the search window (pixels), and its stop after this many
# iterations or a move below this many pixels.
SUBPIX_HALF_WINDOW_PX = 3
SUBPIX_MAX_ITERATIONS = 30
SUBPIX_EPS_PX = 0.01
# The coarse pose needs at least this many board pixels with valid depth.
MIN_BOARD_DEPTH_PIXELS = 50
# The board top's height: this percentile of the band's heights (the cloth lies on top of it).
BOARD_TOP_PERCENTILE = 20
# A planar rigid fit needs at least this many key points.
MIN_FIT_POINTS = 3
DEFAULT_CONFIG = BoardTrackerConfig()


def harris_corners(
    rgb: np.ndarray, region: np.ndarray | None = None, config: BoardTrackerConfig = DEFAULT_CONFIG
) -> np.ndarray:
    """Harris corners (N x 2, sub-pixel u v) of an RGB frame, inside ``region`` (dilated) if given.

    The paper's Sec. III-A-2 extracts the board's corners with the Harris detector.
    """
    require_instance("harris_corners config", config, BoardTrackerConfig)
    c = config
    rgb = require_rgb(rgb, "rgb")
    if region is not None:
        region = require_mask(region, "region")
        if region.shape != rgb.shape[:2]:
            raise ValueError(
                f"harris_corners: region has shape {region.shape}, must be the frame's {rgb.shape[:2]}"
            )
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    kernel = np.ones((HARRIS_REGION_DILATION_PX, HARRIS_REGION_DILATION_PX), np.uint8)
    mask = None if region is None else cv2.dilate(region.astype(np.uint8), kernel)
    pts = cv2.goodFeaturesToTrack(
        grey,
        c.harris_max_corners,
        c.harris_quality,
        c.harris_min_distance_px,
        mask=mask,
        blockSize=c.harris_block_size,
        useHarrisDetector=True,
        k=c.harris_k,
    )
    if pts is None:
        return np.zeros((0, 2))
    pts = cv2.cornerSubPix(
        grey,
        pts.astype(np.float32),
        (SUBPIX_HALF_WINDOW_PX, SUBPIX_HALF_WINDOW_PX),
        (-1, -1),
        (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, SUBPIX_MAX_ITERATIONS, SUBPIX_EPS_PX),
    )
    return pts.reshape(-1, 2).astype(np.float64)


def outline_key_points(geom: BoardGeometry) -> np.ndarray:
    """Board-frame key points on the top plane that Harris can see: outer corners and hinge-line ends
    (N x 3)."""
    require_instance("outline_key_points geom", geom, BoardGeometry)
    pts = [panel_corners(geom, p)[i] for p in HINGED for i in range(4)]
    pts += list(panel_corners(geom, "middle"))
    return np.array(pts)


def outline_extent(geom: BoardGeometry) -> tuple[float, float, float]:
    """Width (x), depth (y) of the flat board's outline and the y of its centre, board frame (m)."""
    require_instance("outline_extent geom", geom, BoardGeometry)
    c = np.concatenate([panel_corners(geom, p) for p in PANELS])
    return float(np.ptp(c[:, 0])), float(np.ptp(c[:, 1])), float((c[:, 1].max() + c[:, 1].min()) / 2)


def coarse_board_pose(
    region: np.ndarray,
    depth: np.ndarray,
    K: CameraIntrinsics,
    T_world_cam: Pose,
    geom: BoardGeometry,
    config: BoardTrackerConfig,
) -> Pose:
    """A first board frame from the board region's depth: top plane, outline rectangle, ``prior_yaw``."""
    _require_camera("coarse_board_pose", K, T_world_cam, config)
    require_instance("coarse_board_pose geom", geom, BoardGeometry)
    depth = require_depth(depth, K)
    region = require_mask(region, "region")
    if region.shape != depth.shape:
        raise ValueError(
            f"coarse_board_pose: region has shape {region.shape}, must be the depth image's {depth.shape}"
        )
    v, u = np.nonzero(region & np.isfinite(depth) & (depth > 0))
    if len(u) < MIN_BOARD_DEPTH_PIXELS:
        raise ValueError("the board region has no valid depth: check the depth stream and the camera's view")
    z = depth[v, u]
    pts = T_world_cam.transform(np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], -1))
    top = np.median(pts[:, 2])
    band = pts[np.abs(pts[:, 2] - top) < config.plane_band_m]
    # The board's top sits under the cloth; its height is the lower edge of the band's bulk.
    height = float(np.percentile(band[:, 2], BOARD_TOP_PERCENTILE))
    (cx, cy), (w, h), ang = cv2.minAreaRect(band[:, :2].astype(np.float32))
    width, depth_y, centre_y = outline_extent(geom)
    yaw = np.deg2rad(ang) if w >= h else np.deg2rad(ang) + np.pi / 2
    if w < h:
        w, h = h, w
    if abs(w - width) > config.size_tolerance * width or abs(h - depth_y) > config.size_tolerance * depth_y:
        raise ValueError(
            f"the board region measures {w:.3f} x {h:.3f} m, the board is {width:.3f} x {depth_y:.3f} m:"
            " the board is partly out of view or occluded; move the camera or clear the view"
        )
    # The rectangle's yaw is known up to π: the structure prior picks the branch nearest prior_yaw,
    # or the one whose +y axis points towards the camera.
    prior = config.prior_yaw
    if prior is None:
        to_camera = T_world_cam.position[:2] - np.array([cx, cy])
        prior = float(np.arctan2(to_camera[1], to_camera[0])) - np.pi / 2
    yaw = prior + _wrap(yaw - prior, np.pi)
    R = axis_angle_matrix([0, 0, 1], yaw)
    origin = np.array([cx, cy, height]) - R @ np.array([0.0, centre_y, 0.0])
    return Pose.from_matrix(_homogeneous(R, origin))


def refine_board_pose(
    pose: Pose,
    harris: np.ndarray,
    key_points: np.ndarray,
    K: CameraIntrinsics,
    T_world_cam: Pose,
    config: BoardTrackerConfig,
) -> tuple[Pose, int]:
    """Snap the predicted ``key_points`` (board frame) to Harris corners, cast them on the board plane, fit
    a planar rigid motion; the refined pose and how many key points the fit used."""
    _require_camera("refine_board_pose", K, T_world_cam, config)
    require_instance("refine_board_pose pose", pose, Pose)
    harris = require_points("refine_board_pose harris", harris, 2, allow_empty=True)
    key_points = require_points("refine_board_pose key_points", key_points, 3)
    if len(harris) == 0:
        return pose, 0
    model_world = pose.transform(key_points)
    uv = project(model_world, K, T_world_cam)
    d = np.linalg.norm(uv[:, None, :] - harris[None, :, :], axis=-1)
    nearest = np.argmin(d, axis=1)
    ok = d[np.arange(len(uv)), nearest] <= config.snap_radius_px
    if ok.sum() < MIN_FIT_POINTS:
        return pose, int(ok.sum())
    up = pose.rotation[:, 2]
    measured = intersect_plane(harris[nearest[ok]], K, T_world_cam, pose.position, up)
    model_board = key_points[ok]
    measured_board = pose.inverse().transform(measured)
    near = np.linalg.norm(measured_board - model_board, axis=1) < config.snap_plane_tolerance_m
    keep = np.all(np.isfinite(measured_board), axis=1) & near
    if keep.sum() < MIN_FIT_POINTS:
        return pose, int(keep.sum())
    R2, t2 = kabsch(model_board[keep, :2], measured_board[keep, :2])
    correction = _homogeneous(
        np.block([[R2, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]]), np.array([t2[0], t2[1], 0.0])
    )
    return Pose.from_matrix(pose.matrix() @ correction), int(keep.sum())


def _require_camera(owner: str, K: CameraIntrinsics, T_world_cam: Pose, config: BoardTrackerConfig) -> None:
    require_instance(f"{owner} K", K, CameraIntrinsics)
    require_instance(f"{owner} T_world_cam", T_world_cam, Pose)
    require_instance(f"{owner} config", config, BoardTrackerConfig)


def _wrap(angle: float, period: float) -> float:
    """``angle`` wrapped into [-period / 2, period / 2)."""
    return (angle + period / 2) % period - period / 2


def _homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T
