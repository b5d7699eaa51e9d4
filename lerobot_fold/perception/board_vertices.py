"""The folding board's vertices from RGB-D (paper Sec. III-A-2): Harris corners plus the board's structure.

Initial frame: the board's pixels (the largest bright, unsaturated region) are back-projected with
depth; their top plane and minimum-area rectangle give a first board frame, which the board's known
outline (`BoardGeometry`) turns into predicted key points (outer corners, hinge-line ends). Harris
corners near each prediction, cast onto the board plane, refine the frame by a planar rigid fit
(Kabsch). Every panel corner then follows from the geometry.

Later frames: the middle panel is fixed, so its corners keep the initial transform; each hinged panel
turns about its known hinge, and its angle is the one whose rigid panel model best explains the
depth image (a coarse search over [0, π], then least squares on the agreeing samples). The upper
corners of the middle section, hidden under folded cloth, are inferred from the garment's average
surface normal and the offsets recorded in the initial frame.

All points are in metres, in the world frame unless a name says ``board``; angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from lerobot_fold.geometry.board import HINGED, PANELS, BoardGeometry, hinges, panel_corners
from lerobot_fold.geometry.camera import (
    CameraIntrinsics,
    camera_depth,
    intersect_plane,
    project,
    require_depth,
    require_extrinsics,
)
from lerobot_fold.geometry.tasks import TASK_PANEL
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, kabsch
from lerobot_fold.perception.board_space import BoardSpace, BoardSpaceConfig
from lerobot_fold.perception.garment_mask import GarmentMaskConfig, board_region
from lerobot_fold.perception.images import require_rgb, require_size
from lerobot_fold.utils.validation import (
    require_at_least,
    require_finite,
    require_in_range,
    require_non_negative,
    require_positive,
)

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


@dataclass(frozen=True)
class BoardTrackerConfig:
    """Args:
    prior_yaw: the board's expected yaw in the calibration frame (radians): the structure prior that
        resolves the outline rectangle's 180° ambiguity. None (the default): the camera looks on from
        behind the board, across it from the robot (the bottom panel faces the robot), so the board's
        +y axis points towards the camera; this holds in any calibration frame (the robot's base,
        the world).
    harris_*: `cv2.goodFeaturesToTrack` with the Harris detector (free parameter ``harris_k``) inside
        the board region (``harris_max_corners`` 0: no limit).
    snap_radius_px: a Harris corner within this distance of a predicted key point refines it.
    snap_plane_tolerance_m: a snapped corner, cast onto the board plane, is kept for the fit when it lies
        this close to its key point (board frame).
    refine_iterations: predict -> snap -> planar Kabsch rounds.
    plane_band_m: back-projected pixels within this distance of the median height are the board top.
    angle_coarse_deg, angle_track_deg: the coarse panel-angle grid step and its reach around the previous
        frame's angle (the whole sweep [0, π] when the panel is lost there).
    angle_fine_deg, angle_window_deg: the fine grid step and its reach around the coarse optimum.
    depth_tolerance_m: a sample agrees with the panel model when its measured depth is this close.
    min_samples: fewer agreeing samples keep the panel's previous angle (reported as not observed).
    size_tolerance: the fitted outline may differ from the known one by this fraction.
    """

    prior_yaw: float | None = None
    harris_max_corners: int = 300
    harris_quality: float = 0.005
    harris_min_distance_px: int = 4
    harris_block_size: int = 3
    harris_k: float = 0.04
    snap_radius_px: float = 6.0
    snap_plane_tolerance_m: float = 0.03
    refine_iterations: int = 3
    plane_band_m: float = 0.012
    angle_coarse_deg: float = 3.0
    angle_track_deg: float = 36.0
    angle_fine_deg: float = 0.2
    angle_window_deg: float = 3.0
    depth_tolerance_m: float = 0.012
    min_samples: int = 12
    size_tolerance: float = 0.1
    region: GarmentMaskConfig = field(default_factory=GarmentMaskConfig)

    def __post_init__(self):
        owner = "BoardTrackerConfig"
        if self.prior_yaw is not None:
            require_finite(owner, prior_yaw=self.prior_yaw)
        require_non_negative(owner, harris_max_corners=self.harris_max_corners,
                             harris_min_distance_px=self.harris_min_distance_px,
                             refine_iterations=self.refine_iterations, angle_track_deg=self.angle_track_deg,
                             angle_window_deg=self.angle_window_deg, size_tolerance=self.size_tolerance)
        require_positive(owner, harris_quality=self.harris_quality, harris_k=self.harris_k,
                         snap_radius_px=self.snap_radius_px,
                         snap_plane_tolerance_m=self.snap_plane_tolerance_m,
                         plane_band_m=self.plane_band_m, angle_coarse_deg=self.angle_coarse_deg,
                         angle_fine_deg=self.angle_fine_deg, depth_tolerance_m=self.depth_tolerance_m)
        require_in_range(owner, "harris_quality", self.harris_quality, 0.0, 1.0)
        require_at_least(owner, 1, harris_block_size=self.harris_block_size, min_samples=self.min_samples)


@dataclass
class BoardVertices:
    """One frame's board estimate.

    board_pose: T_world_board; angles: hinge angle per hinged panel (0 flat, π folded over);
    corners: panel -> 4 x 3 world corners (`geometry.board.panel_corners` order: the two hinge-side
    corners, then the two free-edge corners; the middle: front-left, front-right, back-right,
    back-left); observed: panel -> whether this frame's pixels measured it (False: carried over);
    hidden_upper_middle: the middle's upper corners came from the garment normal, not from view.
    """

    board_pose: Pose
    angles: dict[str, float]
    corners: dict[str, np.ndarray]
    observed: dict[str, bool]
    harris_matches: int = 0
    hidden_upper_middle: bool = False

    def anchor_edge(self, task: str) -> np.ndarray:
        """The edge that moves next in ``task``: the folded panel's free edge (2 x 3, world)."""
        return self.corners[TASK_PANEL[task]][2:4]

    def all_corners(self) -> np.ndarray:
        """All 16 corners stacked in `PANELS` order (16 x 3, world)."""
        return np.concatenate([self.corners[p] for p in PANELS])


def harris_corners(rgb: np.ndarray, region: np.ndarray | None = None,
                   config: BoardTrackerConfig = BoardTrackerConfig()) -> np.ndarray:
    """Harris corners (N x 2, sub-pixel u v) of an RGB frame, inside ``region`` (dilated) if given.

    The paper's Sec. III-A-2 extracts the board's corners with the Harris detector.
    """
    c = config
    grey = cv2.cvtColor(require_rgb(rgb, "rgb"), cv2.COLOR_RGB2GRAY)
    kernel = np.ones((HARRIS_REGION_DILATION_PX, HARRIS_REGION_DILATION_PX), np.uint8)
    mask = None if region is None else cv2.dilate(region.astype(np.uint8), kernel)
    pts = cv2.goodFeaturesToTrack(grey, c.harris_max_corners, c.harris_quality, c.harris_min_distance_px,
                                  mask=mask, blockSize=c.harris_block_size, useHarrisDetector=True,
                                  k=c.harris_k)
    if pts is None:
        return np.zeros((0, 2))
    pts = cv2.cornerSubPix(grey, pts.astype(np.float32), (SUBPIX_HALF_WINDOW_PX, SUBPIX_HALF_WINDOW_PX),
                           (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER,
                                      SUBPIX_MAX_ITERATIONS, SUBPIX_EPS_PX))
    return pts.reshape(-1, 2).astype(np.float64)


def outline_key_points(geom: BoardGeometry) -> np.ndarray:
    """Board-frame key points on the top plane that Harris can see: outer corners and hinge-line ends (N x 3)."""
    pts = [panel_corners(geom, p)[i] for p in HINGED for i in range(4)]
    pts += list(panel_corners(geom, "middle"))
    return np.array(pts)


def outline_extent(geom: BoardGeometry) -> tuple[float, float, float]:
    """Width (x), depth (y) of the flat board's outline and the y of its centre, board frame (m)."""
    c = np.concatenate([panel_corners(geom, p) for p in PANELS])
    return float(np.ptp(c[:, 0])), float(np.ptp(c[:, 1])), float((c[:, 1].max() + c[:, 1].min()) / 2)


class BoardVertexTracker:
    """Board vertices per RGB-D frame from one calibrated camera; `initialize` first, then `update`."""

    def __init__(self, intrinsics: CameraIntrinsics, T_world_cam: Pose, geometry: BoardGeometry | None = None,
                 config: BoardTrackerConfig | None = None):
        self.K, self.T_world_cam = intrinsics, require_extrinsics(T_world_cam)
        self.geom = geometry or BoardGeometry()
        self.config = config or BoardTrackerConfig()
        self.hinges = hinges(self.geom)
        self.key_points = outline_key_points(self.geom)
        self.samples = {p: self._panel_samples(p) for p in HINGED}
        self.state: BoardVertices | None = None
        self._camera_board_of: Pose | None = None  # the board pose `_camera_board` was computed for
        self._upper_offsets: np.ndarray | None = None
        self._initial_normal: np.ndarray | None = None

    # ------------------------------------------------------------------ initial frame
    def initialize(self, rgb: np.ndarray, depth: np.ndarray, coarse_pose: Pose | None = None) -> BoardVertices:
        """Board frame and all corners from the first frame (panels flat); ``ValueError`` if no board is in view.

        ``coarse_pose``: a first board frame found otherwise (`board_transfer.transfer_board_pose`, by
        descriptor matches from another view); without it the outline rectangle and ``prior_yaw`` give it.
        """
        rgb = require_size(require_rgb(rgb, "rgb"), self.K.width, self.K.height)
        depth = require_depth(depth, self.K)
        region = board_region(rgb, self.config.region)
        pose = self.coarse_pose(region, depth) if coarse_pose is None else coarse_pose
        corners = harris_corners(rgb, region, self.config)
        matches = 0
        for _ in range(self.config.refine_iterations):
            pose, matches = self._refine(pose, corners)
        angles = dict.fromkeys(HINGED, 0.0)
        state = self._vertices(pose, angles, dict.fromkeys(PANELS, True), matches)
        up = pose.rotation[:, 2]
        front = state.corners["middle"][:2]
        self._upper_offsets = state.corners["middle"][[3, 2]] - front  # back-left - front-left, back-right - front-right
        self._initial_normal = up
        self.state = state
        return state

    def coarse_pose(self, region: np.ndarray, depth: np.ndarray) -> Pose:
        """A first board frame from the board region's depth: top plane, outline rectangle, ``prior_yaw``."""
        v, u = np.nonzero(region & np.isfinite(depth) & (depth > 0))
        if len(u) < MIN_BOARD_DEPTH_PIXELS:
            raise ValueError("the board region has no valid depth: check the depth stream and the camera's view")
        z = depth[v, u]
        pts = self.T_world_cam.transform(np.stack([(u - self.K.cx) / self.K.fx * z,
                                                   (v - self.K.cy) / self.K.fy * z, z], -1))
        top = np.median(pts[:, 2])
        band = pts[np.abs(pts[:, 2] - top) < self.config.plane_band_m]
        # The board's top sits under the cloth; its height is the lower edge of the band's bulk.
        height = float(np.percentile(band[:, 2], BOARD_TOP_PERCENTILE))
        (cx, cy), (w, h), ang = cv2.minAreaRect(band[:, :2].astype(np.float32))
        width, depth_y, centre_y = outline_extent(self.geom)
        yaw = np.deg2rad(ang) if w >= h else np.deg2rad(ang) + np.pi / 2
        if w < h:
            w, h = h, w
        if abs(w - width) > self.config.size_tolerance * width or abs(h - depth_y) > self.config.size_tolerance * depth_y:
            raise ValueError(f"the board region measures {w:.3f} x {h:.3f} m, the board is {width:.3f} x {depth_y:.3f} m:"
                             " the board is partly out of view or occluded; move the camera or clear the view")
        # The rectangle's yaw is known up to π: the structure prior picks the branch nearest prior_yaw,
        # or the one whose +y axis points towards the camera.
        prior = self.config.prior_yaw
        if prior is None:
            to_camera = self.T_world_cam.position[:2] - np.array([cx, cy])
            prior = float(np.arctan2(to_camera[1], to_camera[0])) - np.pi / 2
        yaw = prior + _wrap(yaw - prior, np.pi)
        R = axis_angle_matrix([0, 0, 1], yaw)
        origin = np.array([cx, cy, height]) - R @ np.array([0.0, centre_y, 0.0])
        return Pose.from_matrix(_homogeneous(R, origin))

    def _refine(self, pose: Pose, harris: np.ndarray) -> tuple[Pose, int]:
        """Snap predicted key points to Harris corners, cast them on the board plane, fit a planar rigid motion."""
        if len(harris) == 0:
            return pose, 0
        model_world = pose.transform(self.key_points)
        uv = project(model_world, self.K, self.T_world_cam)
        d = np.linalg.norm(uv[:, None, :] - harris[None, :, :], axis=-1)
        nearest = np.argmin(d, axis=1)
        ok = d[np.arange(len(uv)), nearest] <= self.config.snap_radius_px
        if ok.sum() < MIN_FIT_POINTS:
            return pose, int(ok.sum())
        up = pose.rotation[:, 2]
        measured = intersect_plane(harris[nearest[ok]], self.K, self.T_world_cam, pose.position, up)
        model_board = self.key_points[ok]
        measured_board = pose.inverse().transform(measured)
        near = np.linalg.norm(measured_board - model_board, axis=1) < self.config.snap_plane_tolerance_m
        keep = np.all(np.isfinite(measured_board), axis=1) & near
        if keep.sum() < MIN_FIT_POINTS:
            return pose, int(keep.sum())
        R2, t2 = kabsch(model_board[keep, :2], measured_board[keep, :2])
        correction = _homogeneous(np.block([[R2, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]]),
                                  np.array([t2[0], t2[1], 0.0]))
        return Pose.from_matrix(pose.matrix() @ correction), int(keep.sum())

    # ------------------------------------------------------------------ later frames
    def update(self, rgb: np.ndarray, depth: np.ndarray, garment_normal: np.ndarray | None = None) -> BoardVertices:
        """Track the hinged panels' angles through a fold; the middle keeps the initial transform.

        ``garment_normal``: the garment's average surface normal (world, unit) from
        `garment_geometry`; when given and the middle's upper corners are hidden, they are inferred from it.
        """
        if self.state is None:
            raise RuntimeError("call initialize() on a frame with the board flat before update()")
        rgb = require_size(require_rgb(rgb, "rgb"), self.K.width, self.K.height)
        depth = require_depth(depth, self.K)
        board_px = _board_coloured(rgb)
        angles, observed = {}, {"middle": True}
        for panel in HINGED:
            angle = self._panel_angle(panel, depth, board_px, self.state.angles[panel])
            observed[panel] = angle is not None
            angles[panel] = self.state.angles[panel] if angle is None else angle
        state = self._vertices(self.state.board_pose, angles, observed, 0)
        if garment_normal is not None and self._upper_hidden(state, depth):
            state.corners["middle"][[3, 2]] = self.infer_upper_middle(state.corners["middle"][:2], garment_normal)
            state.hidden_upper_middle = True
        self.state = state
        return state

    def board_space(self, config: BoardSpaceConfig = BoardSpaceConfig()) -> BoardSpace:
        """The board as last tracked, for this camera: which pixels stand on a panel (`garment_mask`'s depth test)."""
        if self.state is None:
            raise RuntimeError("call initialize() on a frame with the board flat before board_space()")
        return BoardSpace(self.K, self.T_world_cam, self.state.board_pose, self.state.angles, self.geom, config)

    def infer_upper_middle(self, front_corners: np.ndarray, garment_normal: np.ndarray) -> np.ndarray:
        """The middle's hidden upper corners (2 x 3: back-left, back-right): the front (hinge-line) corners
        plus the initial offsets, turned so the initial board normal becomes the garment's normal (the paper's
        Sec. III-A-2: the average normal of the clothing surface and a fixed initial transformation)."""
        n = np.asarray(garment_normal, float)
        if not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise ValueError(f"garment_normal must be a finite non-zero vector, got {garment_normal}")
        R = _rotation_between(self._initial_normal, n / np.linalg.norm(n))
        return front_corners + self._upper_offsets @ R.T

    def _upper_hidden(self, state: BoardVertices, depth: np.ndarray) -> bool:
        """The middle's upper corners are hidden when something stands over them in the depth image."""
        upper = state.corners["middle"][[3, 2]]
        uv = np.round(project(upper, self.K, self.T_world_cam)).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < self.K.width) & (uv[:, 1] >= 0) & (uv[:, 1] < self.K.height)
        if not inside.all():
            return True
        measured = depth[uv[:, 1], uv[:, 0]]
        return bool(np.any(measured < camera_depth(upper, self.T_world_cam) - self.config.depth_tolerance_m))

    def _panel_samples(self, panel: str, n_along: int = 7, n_out: int = 5) -> tuple[np.ndarray, np.ndarray]:
        """Sample points on a hinged panel's top surface in hinge-local offsets (axis, outward) (N x 2)."""
        h = self.hinges[panel]
        a = np.linspace(-PANEL_SAMPLES_ALONG, PANEL_SAMPLES_ALONG, n_along) * h.length
        w = np.linspace(*PANEL_SAMPLES_OUT, n_out) * h.width
        A, W = np.meshgrid(a, w)
        return np.stack([A.ravel(), W.ravel()], -1), np.array([h.length, h.width])

    def _panel_points(self, panel: str, angles: np.ndarray) -> np.ndarray:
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
        T_cam_board, cam_board = self._camera_from_board()
        facing_top = np.sum((cam_board - top.mean(1)) * normal, axis=1) > 0
        surface = top - (~facing_top)[:, None, None] * self.geom.panel_thickness * normal[:, None, :]
        return surface @ T_cam_board.rotation.T + T_cam_board.position

    def _camera_from_board(self) -> tuple[Pose, np.ndarray]:
        """T_cam_board and the camera's position in the board frame (kept while the board pose is)."""
        pose = self.state.board_pose
        if self._camera_board_of is not pose:
            T_cam_board = self.T_world_cam.inverse() @ pose
            self._camera_board, self._camera_board_of = (T_cam_board, T_cam_board.inverse().position), pose
        return self._camera_board

    def _panel_angle(self, panel: str, depth: np.ndarray, board_px: np.ndarray, previous: float) -> float | None:
        c = self.config
        step = c.angle_coarse_deg
        near = np.deg2rad(np.arange(-c.angle_track_deg, c.angle_track_deg + 1e-9, step)) + previous
        coarse = np.clip(near, 0.0, np.pi)
        score, _, agree = self._agreement(panel, coarse, depth, board_px)
        if agree.sum(1).max() < c.min_samples:  # lost near the previous angle: search the whole sweep
            coarse = np.deg2rad(np.arange(0.0, 180.0 + 1e-9, step))
            score, _, _ = self._agreement(panel, coarse, depth, board_px)
        # Ties (e.g. a panel hidden under the tool) go to the angle nearest the previous frame's.
        best = coarse[np.lexsort((np.abs(coarse - previous), -score))[0]]
        fine = best + np.deg2rad(np.arange(-c.angle_window_deg, c.angle_window_deg + 1e-9, c.angle_fine_deg))
        fine = np.clip(fine, 0.0, np.pi)
        score, residual, agree = self._agreement(panel, fine, depth, board_px)
        if agree.sum(1).max() < c.min_samples:
            return None
        # Least squares on the samples that agree at the coarse optimum.
        core = agree[np.argmax(score)]
        sse = np.nansum(np.where(core[None, :], residual, np.nan) ** 2, axis=1)
        return float(fine[np.argmin(sse)])

    def _agreement(self, panel: str, angles: np.ndarray, depth: np.ndarray, board_px: np.ndarray):
        """Per angle: score (agreeing - see-through samples), per-sample depth residual, agreeing mask."""
        p = self._panel_points(panel, angles)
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

    # ------------------------------------------------------------------ helpers
    def _vertices(self, pose: Pose, angles: dict[str, float], observed: dict[str, bool], matches: int) -> BoardVertices:
        corners = {"middle": pose.transform(panel_corners(self.geom, "middle"))}
        corners.update({p: pose.transform(panel_corners(self.geom, p, angles[p])) for p in HINGED})
        return BoardVertices(pose, dict(angles), corners, dict(observed), matches)


def _board_coloured(rgb: np.ndarray) -> np.ndarray:
    """Pixels that may show the board's surface (lit or shaded): low saturation, not black."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return cv2.inRange(hsv, (0, 0, BOARD_SURFACE_MIN_VALUE), (180, BOARD_SURFACE_MAX_SATURATION, 255)) > 0


def _wrap(angle: float, period: float) -> float:
    """``angle`` wrapped into [-period / 2, period / 2)."""
    return (angle + period / 2) % period - period / 2


def _homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b`` (3 x 3)."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.clip(a @ b, -1.0, 1.0))
    if s < 1e-12:
        return np.eye(3) if c > 0 else axis_angle_matrix(np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0]), np.pi)
    return axis_angle_matrix(axis / s, np.arctan2(s, c))
