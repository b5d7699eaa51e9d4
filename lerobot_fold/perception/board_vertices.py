"""The folding board's vertices from RGB-D (paper Sec. III-A-2): Harris corners plus the board's structure,
tracked frame by frame by `BoardVertexTracker`.

Initial frame: the board's frame from its pixels' depth, its known outline and the Harris corners on it
(`lerobot_fold.perception.board_pose`); every panel corner then follows from the geometry.

Later frames: the middle panel is fixed, so its corners keep the initial transform; each hinged panel
turns about its known hinge, at the angle whose rigid panel model best explains the depth image
(`lerobot_fold.perception.panel_angles`). The upper corners of the middle section, hidden under folded
cloth, are inferred from the garment's average surface normal and the offsets recorded in the initial
frame.

All points are in metres, in the world frame unless a name says ``board``; angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.board import HINGED, PANELS, BoardGeometry, panel_corners
from lerobot_fold.geometry.camera import (
    CameraIntrinsics,
    camera_depth,
    project,
    require_depth,
    require_extrinsics,
)
from lerobot_fold.geometry.tasks import TASK_PANEL
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix
from lerobot_fold.perception.board_pose import (
    coarse_board_pose,
    harris_corners,
    outline_extent,
    outline_key_points,
    refine_board_pose,
)
from lerobot_fold.perception.board_space import BoardSpace, BoardSpaceConfig
from lerobot_fold.perception.board_tracker_config import BoardTrackerConfig
from lerobot_fold.perception.garment_mask import board_region
from lerobot_fold.perception.images import require_rgb, require_size
from lerobot_fold.perception.panel_angles import PanelAngleSearch, board_coloured
from lerobot_fold.utils.validation import require_choice, require_instance, require_points

# The tracker's public names, its configuration and the first frame's Harris corners and outline among them.
__all__ = [
    "PANELS",
    "BoardTrackerConfig",
    "BoardVertexTracker",
    "BoardVertices",
    "harris_corners",
    "outline_extent",
    "outline_key_points",
]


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
        require_choice("BoardVertices.anchor_edge task", task, TASK_PANEL)
        return self.corners[TASK_PANEL[task]][2:4]

    def all_corners(self) -> np.ndarray:
        """All 16 corners stacked in `PANELS` order (16 x 3, world)."""
        return np.concatenate([self.corners[p] for p in PANELS])


class BoardVertexTracker:
    """Board vertices per RGB-D frame from one calibrated camera; `initialize` first, then `update`."""

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        T_world_cam: Pose,
        geometry: BoardGeometry | None = None,
        config: BoardTrackerConfig | None = None,
    ):
        owner = "BoardVertexTracker"
        require_instance(f"{owner} intrinsics", intrinsics, CameraIntrinsics)
        require_instance(f"{owner} T_world_cam", T_world_cam, Pose)
        if geometry is not None:
            require_instance(f"{owner} geometry", geometry, BoardGeometry)
        if config is not None:
            require_instance(f"{owner} config", config, BoardTrackerConfig)
        self.K, self.T_world_cam = intrinsics, require_extrinsics(T_world_cam)
        self.geom = geometry or BoardGeometry()
        self.config = config or BoardTrackerConfig()
        self.key_points = outline_key_points(self.geom)
        self.panels = PanelAngleSearch(self.K, self.T_world_cam, self.geom, self.config)
        self.state: BoardVertices | None = None
        self._upper_offsets: np.ndarray | None = None
        self._initial_normal: np.ndarray | None = None

    # ------------------------------------------------------------------ initial frame
    def initialize(
        self, rgb: np.ndarray, depth: np.ndarray, coarse_pose: Pose | None = None
    ) -> BoardVertices:
        """Board frame and all corners from the first frame (panels flat); ``ValueError`` if no board is
        in view.

        ``coarse_pose``: a first board frame found otherwise (`board_transfer.transfer_board_pose`, by
        descriptor matches from another view); without it the outline rectangle and ``prior_yaw`` give it.
        """
        if coarse_pose is not None:
            require_instance("BoardVertexTracker.initialize coarse_pose", coarse_pose, Pose)
        rgb = require_size(require_rgb(rgb, "rgb"), self.K.width, self.K.height)
        depth = require_depth(depth, self.K)
        region = board_region(rgb, self.config.region)
        pose = self.coarse_pose(region, depth) if coarse_pose is None else coarse_pose
        corners = harris_corners(rgb, region, self.config)
        matches = 0
        for _ in range(self.config.refine_iterations):
            pose, matches = refine_board_pose(
                pose, corners, self.key_points, self.K, self.T_world_cam, self.config
            )
        angles = dict.fromkeys(HINGED, 0.0)
        state = self._vertices(pose, angles, dict.fromkeys(PANELS, True), matches)
        up = pose.rotation[:, 2]
        front = state.corners["middle"][:2]
        self._upper_offsets = (
            state.corners["middle"][[3, 2]] - front
        )  # back-left - front-left, back-right - front-right
        self._initial_normal = up
        self.state = state
        return state

    def coarse_pose(self, region: np.ndarray, depth: np.ndarray) -> Pose:
        """A first board frame from the board region's depth: top plane, outline rectangle, ``prior_yaw``."""
        return coarse_board_pose(region, depth, self.K, self.T_world_cam, self.geom, self.config)

    # ------------------------------------------------------------------ later frames
    def update(
        self, rgb: np.ndarray, depth: np.ndarray, garment_normal: np.ndarray | None = None
    ) -> BoardVertices:
        """Track the hinged panels' angles through a fold; the middle keeps the initial transform.

        ``garment_normal``: the garment's average surface normal (world, unit) from
        `garment_geometry`; when given and the middle's upper corners are hidden, they are inferred from it.
        """
        if self.state is None:
            raise RuntimeError("call initialize() on a frame with the board flat before update()")
        rgb = require_size(require_rgb(rgb, "rgb"), self.K.width, self.K.height)
        depth = require_depth(depth, self.K)
        if garment_normal is not None:
            _require_normal(garment_normal)
        board_px = board_coloured(rgb)
        angles, observed = {}, {"middle": True}
        for panel in HINGED:
            angle = self.panels.angle(panel, self.state.board_pose, depth, board_px, self.state.angles[panel])
            observed[panel] = angle is not None
            angles[panel] = self.state.angles[panel] if angle is None else angle
        state = self._vertices(self.state.board_pose, angles, observed, 0)
        if garment_normal is not None and self._upper_hidden(state, depth):
            state.corners["middle"][[3, 2]] = self.infer_upper_middle(
                state.corners["middle"][:2], garment_normal
            )
            state.hidden_upper_middle = True
        self.state = state
        return state

    def board_space(self, config: BoardSpaceConfig = BoardSpaceConfig()) -> BoardSpace:
        """The board as last tracked, for this camera: which pixels stand on a panel (`garment_mask`'s
        depth test)."""
        if self.state is None:
            raise RuntimeError("call initialize() on a frame with the board flat before board_space()")
        return BoardSpace(
            self.K, self.T_world_cam, self.state.board_pose, self.state.angles, self.geom, config
        )

    def infer_upper_middle(self, front_corners: np.ndarray, garment_normal: np.ndarray) -> np.ndarray:
        """The middle's hidden upper corners (2 x 3: back-left, back-right): the front (hinge-line) corners
        plus the initial offsets, turned so the initial board normal becomes the garment's normal (the paper's
        Sec. III-A-2: the average normal of the clothing surface and a fixed initial transformation)."""
        if self.state is None:
            raise RuntimeError("call initialize() on a frame with the board flat before infer_upper_middle()")
        front_corners = require_points(
            "BoardVertexTracker.infer_upper_middle front_corners", front_corners, 3
        )
        if front_corners.shape != (2, 3):
            raise ValueError(
                f"front_corners has shape {front_corners.shape}, must be 2 x 3 (the hinge-line corners)"
            )
        n = _require_normal(garment_normal)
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

    # ------------------------------------------------------------------ helpers
    def _vertices(
        self, pose: Pose, angles: dict[str, float], observed: dict[str, bool], matches: int
    ) -> BoardVertices:
        corners = {"middle": pose.transform(panel_corners(self.geom, "middle"))}
        corners.update({p: pose.transform(panel_corners(self.geom, p, angles[p])) for p in HINGED})
        return BoardVertices(pose, dict(angles), corners, dict(observed), matches)


def _require_normal(garment_normal) -> np.ndarray:
    """``garment_normal`` as a finite non-zero 3-vector; ``ValueError`` otherwise."""
    try:
        n = np.asarray(garment_normal, float)
    except (TypeError, ValueError):
        n = np.full(0, np.nan)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
        raise ValueError(f"garment_normal must be a finite non-zero vector (x, y, z), got {garment_normal!r}")
    return n


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b`` (3 x 3)."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.clip(a @ b, -1.0, 1.0))
    if s < 1e-12:
        return (
            np.eye(3)
            if c > 0
            else axis_angle_matrix(
                np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0]), np.pi
            )
        )
    return axis_angle_matrix(axis / s, np.arctan2(s, c))
