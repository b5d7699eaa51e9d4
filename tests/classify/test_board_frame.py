"""Garment masks in the board's frame: known geometry, view invariance, board-region features, bad input."""

import cv2
import numpy as np
import pytest

from lerobot_fold.classify.board_frame import (
    BOARD_FEATURES,
    BoardFrameGrid,
    BoardView,
    board_region_features,
    mask_in_board_frame,
    state_features,
)
from lerobot_fold.classify.features import clothing_features
from lerobot_fold.geometry.board import BoardGeometry
from lerobot_fold.geometry.camera import CameraIntrinsics, project
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, matrix_from_quat, quat_from_matrix
from lerobot_fold.sim.cameras import camera_extrinsics, look_at_quat

K = CameraIntrinsics.from_fovy(320, 240)
GRID = BoardFrameGrid()
# An L-shaped "garment" in the board frame (metres): the middle panel's back half plus a sleeve
# reaching over the left panel; nothing about it is symmetric.
GARMENT = np.array([[-0.25, 0.30], [0.10, 0.30], [0.10, 0.05], [-0.05, 0.05], [-0.05, 0.20], [-0.25, 0.20]])


def oblique_view(azimuth_deg: float, distance: float = 0.8, elevation_deg: float = 55.0) -> BoardView:
    """A camera on a circle round the board's centre, looking at it; the board stands turned in the world."""
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    target = np.array([0.0, 0.1, 0.0])
    eye = target + distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    T_world_board = Pose([0.4, -0.2, 0.75], quat_from_matrix(axis_angle_matrix([0, 0, 1], 0.6)))
    e, t = T_world_board.transform(eye), T_world_board.transform(target)
    T_world_cam = camera_extrinsics(e, matrix_from_quat(look_at_quat(e, t)))
    return BoardView.of_camera(K, T_world_cam, T_world_board)


def camera_mask(polygon_xy: np.ndarray, view: BoardView) -> np.ndarray:
    """The polygon on the board plane as the camera sees it (filled in the image)."""
    pts = np.column_stack([polygon_xy, np.zeros(len(polygon_xy))])
    uv = project(pts, K, view.T_cam_board.inverse())  # board points in a camera at T_board_cam
    m = np.zeros((K.height, K.width), np.uint8)
    cv2.fillPoly(m, [np.round(uv * 16).astype(np.int32)], 1, shift=4)
    return m.astype(bool)


def grid_mask(polygon_xy: np.ndarray) -> np.ndarray:
    """The polygon drawn straight onto the board-frame grid."""
    uv = np.linalg.solve(
        GRID.board_from_pixel(), np.column_stack([polygon_xy, np.ones(len(polygon_xy))]).T
    ).T[:, :2]
    m = np.zeros(GRID.shape, np.uint8)
    cv2.fillPoly(m, [np.round(uv * 16).astype(np.int32)], 1, shift=4)
    return m.astype(bool)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_a_camera_mask_lands_where_the_polygon_lies_on_the_board():
    truth = grid_mask(GARMENT)
    for azimuth in (-90, 30, 135):
        top = mask_in_board_frame(camera_mask(GARMENT, oblique_view(azimuth)), oblique_view(azimuth), GRID)
        assert top.shape == GRID.shape
        assert iou(top, truth) > 0.9, azimuth


def test_the_top_down_mask_does_not_depend_on_the_viewpoint_the_image_mask_does():
    front, back = oblique_view(-90), oblique_view(90)  # opposite sides of the board
    img_front, img_back = camera_mask(GARMENT, front), camera_mask(GARMENT, back)
    top_front, top_back = mask_in_board_frame(img_front, front), mask_in_board_frame(img_back, back)
    assert iou(top_front, top_back) > 0.9
    raw = np.abs(clothing_features(img_front)[:60] - clothing_features(img_back)[:60]).max()
    rectified = np.abs(clothing_features(top_front)[:60:5] - clothing_features(top_back)[:60:5]).max()
    assert (
        raw > 0.05 and rectified < raw / 3
    )  # per-bin area shares: seen from behind, the image mask turns over


def test_board_region_features_measure_the_panels():
    b = BoardGeometry()
    left = np.array([[-0.30, 0.02], [-0.13, 0.02], [-0.13, 0.30], [-0.30, 0.30]])  # inside the left panel
    f = dict(zip(BOARD_FEATURES, board_region_features(grid_mask(left), GRID, b), strict=True))
    assert f["share_left"] > 0.97 and f["share_right"] == 0 and f["share_bottom"] == 0
    assert f["area"] == pytest.approx(0.17 * 0.28 / (b.middle_width * b.middle_depth), rel=0.05)
    assert f["x_low"] == pytest.approx(-0.30, abs=0.01) and f["x_high"] == pytest.approx(-0.13, abs=0.01)
    middle = np.array([[-0.1, 0.02], [0.1, 0.02], [0.1, 0.3], [-0.1, 0.3]])
    g = dict(zip(BOARD_FEATURES, board_region_features(grid_mask(middle), GRID, b), strict=True))
    assert g["share_left"] == g["share_right"] == g["share_bottom"] == 0
    assert state_features(grid_mask(middle)).shape == (67 + len(BOARD_FEATURES),)


def test_bad_input_is_named():
    view = oblique_view(0)
    with pytest.raises(ValueError, match="intrinsics are for 240 x 320"):
        mask_in_board_frame(np.zeros((120, 160), bool), view)
    with pytest.raises(ValueError, match="board-frame grid"):
        board_region_features(np.ones((240, 320), bool))
    with pytest.raises(ValueError, match="empty"):
        board_region_features(np.zeros(GRID.shape, bool))
    in_the_plane = BoardView(
        K, Pose(np.zeros(3), np.array([1.0, 0, 0, 0]))
    )  # camera centre on the board plane
    with pytest.raises(ValueError, match="degenerate"):
        mask_in_board_frame(np.ones((240, 320), bool), in_the_plane)
