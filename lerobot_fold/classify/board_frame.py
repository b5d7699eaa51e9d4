"""Garment masks seen in the board's own frame, and the board-region features the classifier adds to
the paper's.

A camera's garment mask depends on where the camera stands: the same fold seen from the far side of
the board is a mirror-like, foreshortened silhouette. The board's frame (`lerobot_fold.geometry.board`: x to
the right, y to the back, z up, origin on the middle panel's front edge) removes that: the mask is
warped onto the board's top plane (z = 0) through the plane's homography, giving a top-down image on a
fixed metric grid (`BoardFrameGrid`). The camera-to-board transform comes from board tracking
(`perception.board_vertices`) at run time and from the simulator when training data is rendered.

On that top-down mask, `board_region_features` measures where the garment lies on the board: its
share over each hinged panel, its area and its extent. These are not in the paper (see
docs/deviations.md); they say directly whether a panel's cloth went over the middle.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from lerobot_fold.classify.features import clothing_features
from lerobot_fold.geometry.board import BoardGeometry
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.images import require_mask
from lerobot_fold.utils.validation import require_instance, require_positive, require_range


@dataclass(frozen=True)
class BoardFrameGrid:
    """A top-down metric grid on the board plane: pixel (u, v) -> board (x, y), u along +x, v along -y.

    resolution_m: metres per pixel; x_range, y_range: the board-frame extent covered (metres), the
    whole board (0.60 x 0.50 m) with a margin for cloth hanging over its edges.
    """

    resolution_m: float = 0.004
    x_range: tuple[float, float] = (-0.36, 0.36)
    y_range: tuple[float, float] = (-0.26, 0.40)

    def __post_init__(self):
        owner = "BoardFrameGrid"
        require_positive(owner, resolution_m=self.resolution_m)
        require_range(owner, "x_range", self.x_range)
        require_range(owner, "y_range", self.y_range)
        if min(self.shape) < 1:
            raise ValueError(
                f"{owner}.resolution_m={self.resolution_m!r} leaves a {self.shape[0]} x {self.shape[1]} grid "
                f"over x_range={self.x_range}, y_range={self.y_range}: it must be finer than the ranges"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of the top-down mask."""
        return (
            int(round((self.y_range[1] - self.y_range[0]) / self.resolution_m)),
            int(round((self.x_range[1] - self.x_range[0]) / self.resolution_m)),
        )

    def board_from_pixel(self) -> np.ndarray:
        """3x3 map from homogeneous grid pixels (u, v, 1) to board-plane points (x, y, 1), metres."""
        r = self.resolution_m
        return np.array(
            [[r, 0.0, self.x_range[0] + r / 2], [0.0, -r, self.y_range[1] - r / 2], [0.0, 0.0, 1.0]]
        )

    def pixel_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Board-frame x and y (metres) of every grid pixel, each of ``shape``."""
        rows, cols = self.shape
        r = self.resolution_m
        x = self.x_range[0] + r / 2 + r * np.arange(cols)
        y = self.y_range[1] - r / 2 - r * np.arange(rows)
        return np.meshgrid(x, y)


@dataclass(frozen=True)
class BoardView:
    """How a camera sees the board: its intrinsics and ``T_cam_board`` (board frame -> OpenCV camera
    frame)."""

    intrinsics: CameraIntrinsics
    T_cam_board: Pose

    def __post_init__(self):
        require_instance("BoardView.intrinsics", self.intrinsics, CameraIntrinsics)
        require_instance("BoardView.T_cam_board", self.T_cam_board, Pose)

    @classmethod
    def of_camera(cls, intrinsics: CameraIntrinsics, T_world_cam: Pose, T_world_board: Pose) -> "BoardView":
        """From a calibrated camera and the board pose (e.g. `BoardVertices.board_pose` from board
        tracking)."""
        require_instance("BoardView.of_camera T_world_cam", T_world_cam, Pose)
        require_instance("BoardView.of_camera T_world_board", T_world_board, Pose)
        return cls(intrinsics, T_world_cam.inverse() @ T_world_board)


def board_plane_homography(view: BoardView) -> np.ndarray:
    """3x3 homography from board-plane points (x, y, 1) in metres to image pixels (u, v, 1)."""
    require_instance("board_plane_homography view", view, BoardView)
    T = view.T_cam_board.matrix()
    H = view.intrinsics.matrix @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]])
    if not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-12:
        raise ValueError(
            f"the board plane is degenerate in this camera (T_cam_board={view.T_cam_board}): the camera"
            " must see the board's top from above; check the board pose from board tracking"
        )
    return H


def mask_in_board_frame(
    mask: np.ndarray, view: BoardView, grid: BoardFrameGrid = BoardFrameGrid()
) -> np.ndarray:
    """The garment ``mask`` (H x W bool, the camera's image) warped onto the board plane: bool ``grid.shape``.

    Each grid pixel takes the mask value where its board-plane point projects (nearest pixel); points
    behind the camera or outside the image are False.
    """
    require_instance("mask_in_board_frame view", view, BoardView)
    require_instance("mask_in_board_frame grid", grid, BoardFrameGrid)
    m = require_mask(mask, "mask")
    K = view.intrinsics
    if m.shape != (K.height, K.width):
        raise ValueError(
            f"mask has shape {m.shape}, the camera's intrinsics are for {K.height} x {K.width} images;"
            " pass the mask of the image these intrinsics describe (or CameraIntrinsics.scaled)"
        )
    H = board_plane_homography(view) @ grid.board_from_pixel()
    rows, cols = grid.shape
    top = cv2.warpPerspective(
        m.astype(np.uint8), H, (cols, rows), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    )
    x, y = grid.pixel_centres()
    depth = view.T_cam_board.matrix()[2, :] @ np.stack(
        [x.ravel(), y.ravel(), 0 * x.ravel(), 1 + 0 * x.ravel()]
    )
    return (top > 0) & (depth.reshape(rows, cols) > 0)


BOARD_FEATURES = ("share_left", "share_right", "share_bottom", "area", "x_low", "x_high", "y_low", "y_high")


def board_region_features(
    board_mask: np.ndarray, grid: BoardFrameGrid = BoardFrameGrid(), board: BoardGeometry = BoardGeometry()
) -> np.ndarray:
    """Where the garment lies on the board, from its top-down mask (``grid.shape`` bool); 8 floats.

    The shares of its area over the left, right and bottom (front) hinged panels, its area in units of
    the middle panel's, and the 2nd / 98th percentiles of its x and y in metres (its extent, robust
    to stray pixels). ``ValueError`` for an empty mask or one not on ``grid``.
    """
    require_instance("board_region_features grid", grid, BoardFrameGrid)
    require_instance("board_region_features board", board, BoardGeometry)
    m = require_mask(board_mask, "board_mask")
    if m.shape != grid.shape:
        raise ValueError(
            f"board mask has shape {m.shape}, the board-frame grid is {grid.shape}: warp the camera's "
            "mask with mask_in_board_frame first"
        )
    x_all, y_all = grid.pixel_centres()
    x, y = x_all[m], y_all[m]
    if len(x) == 0:
        raise ValueError("board mask is empty: no garment on the board in this view")
    side = board.middle_width / 2 + board.hinge_gap / 2
    area = len(x) * grid.resolution_m**2 / (board.middle_width * board.middle_depth)
    x_low, x_high = np.percentile(x, [2, 98])
    y_low, y_high = np.percentile(y, [2, 98])
    return np.array(
        [np.mean(x < -side), np.mean(x > side), np.mean(y < 0.0), area, x_low, x_high, y_low, y_high]
    )


N_STATE_FEATURES = 67 + len(BOARD_FEATURES)


def state_features(board_mask: np.ndarray, grid: BoardFrameGrid = BoardFrameGrid()) -> np.ndarray:
    """The classifier's input for one top-down mask: the paper's `clothing_features` then
    `board_region_features`."""
    require_instance("state_features grid", grid, BoardFrameGrid)
    return np.concatenate([clothing_features(board_mask), board_region_features(board_mask, grid)])
