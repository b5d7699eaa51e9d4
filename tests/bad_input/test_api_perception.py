"""The Python API of `lerobot_fold.perception` and `lerobot_fold.classify` refuses NaN and inf, wrong shapes,
empty inputs, out-of-range parameters and arguments of the wrong kind with a `ValueError` naming the
argument (docs/reliability.md).

`CASES` is a table by class, (name, what the message must name, the call), as in test_api_inputs.py;
the tests after it check that valid inputs still give what they gave before the checks."""

import functools
from pathlib import Path

import cv2
import numpy as np
import pytest

from lerobot_fold.classify.board_frame import (
    BoardFrameGrid,
    BoardView,
    board_plane_homography,
    board_region_features,
    mask_in_board_frame,
    state_features,
)
from lerobot_fold.classify.classifier import (
    ClothingStateClassifier,
    SVCConfig,
    feature_weights,
    make_model,
    weigh_columns,
)
from lerobot_fold.classify.dataset import FeatureSet, load_feature_sets, session_features, session_path
from lerobot_fold.classify.features import clothing_features, hu_moments
from lerobot_fold.geometry.board import HINGED, BoardGeometry
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import Pose, quat_from_matrix
from lerobot_fold.perception.board_pose import (
    coarse_board_pose,
    harris_corners,
    outline_extent,
    outline_key_points,
    refine_board_pose,
)
from lerobot_fold.perception.board_space import BoardSpace, BoardSpaceConfig
from lerobot_fold.perception.board_tracker_config import BoardTrackerConfig
from lerobot_fold.perception.board_transfer import BoardTransferConfig, View, transfer_board_pose
from lerobot_fold.perception.board_vertices import BoardVertexTracker
from lerobot_fold.perception.descriptor import DenseDescriptor
from lerobot_fold.perception.descriptor_network import DescriptorNetConfig
from lerobot_fold.perception.flow import compute_flow, flow_polar, flow_to_hsv_image, hsv_coded
from lerobot_fold.perception.garment_geometry import GarmentGeometryConfig, garment_geometry
from lerobot_fold.perception.garment_mask import GarmentMaskConfig, board_region, garment_mask
from lerobot_fold.perception.panel_angles import PanelAngleSearch, board_coloured
from lerobot_fold.perception.refined_flow import RefinedFlowConfig, edge_flags, motion_contours, refined_flow
from lerobot_fold.perception.saliency import spectral_residual_saliency
from lerobot_fold.perception.tool_pose import ToolPoseTracker

nan, inf = float("nan"), float("inf")
K = CameraIntrinsics.from_fovy(64, 48)
BIG_K = CameraIntrinsics.from_fovy(320, 240)
IDENTITY = Pose(np.zeros(3), np.array([1.0, 0, 0, 0]))
ABOVE = Pose([0.0, 0.16, 0.9], quat_from_matrix(np.diag([1.0, -1.0, -1.0])))  # looks down on the board
RGB = np.random.default_rng(0).integers(0, 255, (48, 64, 3), np.uint8)
WHITE = np.full((48, 64, 3), 200, np.uint8)  # board-coloured everywhere
GREY = RGB[..., 0]
DEPTH = np.full((48, 64), 0.9)
MASK = np.zeros((48, 64), bool)
MASK[10:30, 20:40] = True
ONES = np.ones((48, 64), bool)
FLOW = np.zeros((48, 64, 2), np.float32)
NAN_FLOW = np.full((48, 64, 2), nan, np.float32)
FLAT = dict.fromkeys(HINGED, 0.0)
GRID = BoardFrameGrid()
GRID_GREY = np.random.default_rng(0).integers(0, 255, GRID.shape)
TOP = np.zeros(GRID.shape, bool)
TOP[60:100, 60:120] = True
VIEW = BoardView(K, ABOVE.inverse() @ IDENTITY)
DESC = np.random.default_rng(1).normal(size=(48, 64, 8)).astype(np.float32)
KEYS = outline_key_points(BoardGeometry())
PX44 = np.ones((4, 4), np.float32)
CONFIG = BoardTrackerConfig()


def space(**changes):
    return BoardSpace(**(dict(intrinsics=K, T_world_cam=ABOVE, board_pose=IDENTITY, angles=FLAT) | changes))


def angle(**changes):
    args = dict(panel="left", board_pose=IDENTITY, depth=DEPTH, board_px=ONES, previous=0.0)
    return PanelAngleSearch(K, ABOVE, BoardGeometry(), BoardTrackerConfig()).angle(**(args | changes))


def coarse(**changes):
    args = dict(region=ONES, depth=DEPTH, K=K, T_world_cam=ABOVE, geom=BoardGeometry(), config=CONFIG)
    return coarse_board_pose(**(args | changes))


def refine(**changes):
    args = dict(
        pose=IDENTITY, harris=np.zeros((4, 2)), key_points=KEYS, K=K, T_world_cam=ABOVE, config=CONFIG
    )
    return refine_board_pose(**(args | changes))


def tracker():
    """A tracker initialised on a synthetic frame (board-coloured, flat depth) at a given board pose."""
    t = BoardVertexTracker(K, ABOVE)
    t.initialize(WHITE, DEPTH, coarse_pose=IDENTITY)
    return t


@functools.cache
def descriptor():
    return DenseDescriptor.from_pretrained()


def match(**changes):
    args = dict(desc_a=DESC, uv_a=np.array([[3, 4], [10, 20]]), desc_b=DESC, mask_b=None)
    return DenseDescriptor.match(**(args | changes))


def transfer(**changes):
    args = dict(
        descriptor=descriptor(),
        reference=View(WHITE, K, ABOVE),
        reference_board=IDENTITY,
        view=View(WHITE, K, ABOVE, DEPTH),
        tracker=BoardVertexTracker(K, ABOVE),
        config=BoardTransferConfig(),
    )
    return transfer_board_pose(**(args | changes))


def tool(**changes):
    return ToolPoseTracker(**(dict(intrinsics=K, T_world_cam=ABOVE) | changes))


def fit(**changes):
    rng = np.random.default_rng(3)
    args = dict(
        features=rng.normal(size=(8, 75)), folds=np.array(["left_fold"] * 8), labels=np.arange(8) % 2 == 0
    )
    return ClothingStateClassifier.fit(**(args | changes))


@functools.cache
def classifier():
    return fit()


def feature_set(**changes):
    meta = {k: np.zeros(3) for k in ("fold", "correct", "outcome", "garment", "colour", "seed", "view")}
    return FeatureSet(**(dict(features=np.zeros((3, 75)), **meta) | changes))


def session(**changes):
    """One stored session (`classify.dataset`) of the mask ``MASK`` seen by ``VIEW``."""
    z = dict(
        masks=np.packbits(MASK[None], axis=-1),
        mask_shape=np.array(MASK.shape),
        T_cam_board=VIEW.T_cam_board.matrix()[None],
        intrinsics=np.array([64, 48, K.fx, K.fy, K.cx, K.cy]),
    )
    return z | changes


def without(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


CASES = {
    "api: perception": [
        ("compute_flow config a string", "compute_flow config", lambda: compute_flow(RGB, RGB, "dis")),
        ("compute_flow prev 1-D", "prev must be", lambda: compute_flow(np.zeros(5, np.uint8), RGB)),
        ("compute_flow curr empty", "curr must be", lambda: compute_flow(RGB, RGB[:0])),
        (
            "flow_to_hsv_image flow (4, 5)",
            "flow has shape (4, 5)",
            lambda: flow_to_hsv_image(np.zeros((4, 5))),
        ),
        (
            "flow_to_hsv_image flow of 3 channels",
            "flow has shape (48, 64, 3)",
            lambda: flow_to_hsv_image(np.zeros((48, 64, 3))),
        ),
        ("flow_to_hsv_image NaN flow", "flow contains NaN", lambda: flow_to_hsv_image(NAN_FLOW)),
        (
            "flow_to_hsv_image empty flow",
            "flow has shape (0, 0, 2)",
            lambda: flow_to_hsv_image(np.zeros((0, 0, 2), np.float32)),
        ),
        ("flow_to_hsv_image max_magnitude -1", "max_magnitude=-1", lambda: flow_to_hsv_image(FLOW, -1)),
        ("flow_to_hsv_image max_magnitude NaN", "max_magnitude=nan", lambda: flow_to_hsv_image(FLOW, nan)),
        ("flow_to_hsv_image max_magnitude 0", "max_magnitude=0", lambda: flow_to_hsv_image(FLOW, 0)),
        ("flow_polar flow (4, 5)", "flow has shape (4, 5)", lambda: flow_polar(np.zeros((4, 5)))),
        ("flow_polar inf flow", "flow contains NaN or inf", lambda: flow_polar(np.full((48, 64, 2), inf))),
        ("hsv_coded max_magnitude 0", "max_magnitude=0", lambda: hsv_coded(PX44, PX44, 0)),
        (
            "hsv_coded degrees of another shape",
            "degrees has shape (4, 5)",
            lambda: hsv_coded(PX44, PX44[:, :1].repeat(5, 1), 1.0),
        ),
        ("hsv_coded min_magnitude NaN", "min_magnitude=nan", lambda: hsv_coded(PX44, PX44, 1.0, nan)),
        ("hsv_coded NaN magnitude", "magnitude contains NaN", lambda: hsv_coded(PX44 * nan, PX44, 1.0)),
        (
            "hsv_coded 3-D magnitude",
            "magnitude has shape (4, 4, 2)",
            lambda: hsv_coded(FLOW[:4, :4], FLOW[:4, :4], 1.0),
        ),
        ("RefinedFlowConfig lam NaN", "lam=nan", lambda: RefinedFlowConfig(lam=nan)),
        ("RefinedFlowConfig lam inf", "lam=inf", lambda: RefinedFlowConfig(lam=inf)),
        ("RefinedFlowConfig hsv_max_px 0", "hsv_max_px=0", lambda: RefinedFlowConfig(hsv_max_px=0)),
        ("RefinedFlowConfig min_flow_px NaN", "min_flow_px=nan", lambda: RefinedFlowConfig(min_flow_px=nan)),
        ("RefinedFlowConfig min_flow_px -1", "min_flow_px=-1", lambda: RefinedFlowConfig(min_flow_px=-1)),
        ("RefinedFlowConfig canny_low -1", "canny_low=-1", lambda: RefinedFlowConfig(canny_low=-1)),
        ("RefinedFlowConfig canny_high NaN", "canny_high=nan", lambda: RefinedFlowConfig(canny_high=nan)),
        ("RefinedFlowConfig close_px 2.5", "close_px=2.5", lambda: RefinedFlowConfig(close_px=2.5)),
        ("RefinedFlowConfig close_px -1", "close_px=-1", lambda: RefinedFlowConfig(close_px=-1)),
        ("RefinedFlowConfig min_area_px NaN", "min_area_px=nan", lambda: RefinedFlowConfig(min_area_px=nan)),
        ("RefinedFlowConfig flow a string", "RefinedFlowConfig.flow", lambda: RefinedFlowConfig(flow="dis")),
        (
            "motion_contours flow (4, 5)",
            "flow has shape (4, 5)",
            lambda: motion_contours(np.zeros((4, 5)), RefinedFlowConfig()),
        ),
        (
            "motion_contours NaN flow",
            "flow contains NaN",
            lambda: motion_contours(NAN_FLOW, RefinedFlowConfig()),
        ),
        ("motion_contours config None", "motion_contours config", lambda: motion_contours(FLOW, None)),
        (
            "refined_flow prev_rgb of another size",
            "prev_rgb has shape",
            lambda: refined_flow(RGB[:40], RGB, flow=FLOW),
        ),
        (
            "refined_flow prev_rgb float",
            "prev_rgb must be uint8",
            lambda: refined_flow(RGB.astype(float), RGB, flow=FLOW),
        ),
        ("refined_flow rgb float", "rgb must be uint8", lambda: refined_flow(RGB, RGB.astype(float))),
        ("refined_flow rgb 1-D", "rgb must be", lambda: refined_flow(RGB, np.zeros(5, np.uint8), flow=FLOW)),
        ("refined_flow config None", "refined_flow config", lambda: refined_flow(RGB, RGB, None, flow=FLOW)),
        (
            "edge_flags edge of 3 vertices",
            "edges [(0, 1, 2)]",
            lambda: edge_flags(MASK, np.zeros((3, 2)), [(0, 1, 2)]),
        ),
        (
            "edge_flags fractional vertex",
            "edges [(0.5, 1)]",
            lambda: edge_flags(MASK, np.zeros((3, 2)), [(0.5, 1)]),
        ),
        ("edge_flags NaN vertex", "edges [(nan, 1)]", lambda: edge_flags(MASK, np.zeros((3, 2)), [(nan, 1)])),
        ("edge_flags edges None", "edges must be", lambda: edge_flags(MASK, np.zeros((3, 2)), None)),
        ("GarmentMaskConfig open_px 1.5", "open_px=1.5", lambda: GarmentMaskConfig(open_px=1.5)),
        ("board_region config None", "board_region config", lambda: board_region(WHITE, None)),
        ("garment_mask config None", "garment_mask config", lambda: garment_mask(WHITE, None)),
        (
            "garment_mask board a dict",
            "garment_mask board",
            lambda: garment_mask(WHITE, board=FLAT, depth=DEPTH),
        ),
        (
            "garment_mask rgb of another size than the board's camera",
            "rgb has shape (48, 64, 3)",
            lambda: garment_mask(WHITE, depth=np.full((240, 320), 0.9), board=space(intrinsics=BIG_K)),
        ),
        (
            "GarmentGeometryConfig depth_window_px 1.5",
            "depth_window_px=1.5",
            lambda: GarmentGeometryConfig(depth_window_px=1.5),
        ),
        (
            "GarmentGeometryConfig max_plane_points 100.5",
            "max_plane_points=100.5",
            lambda: GarmentGeometryConfig(max_plane_points=100.5),
        ),
        (
            "GarmentGeometryConfig min_pixels 50.5",
            "min_pixels=50.5",
            lambda: GarmentGeometryConfig(min_pixels=50.5),
        ),
        (
            "garment_geometry grey image as mask",
            "mask is not a mask",
            lambda: garment_geometry(GREY, DEPTH, K, ABOVE),
        ),
        (
            "garment_geometry NaN mask",
            "mask is not a mask",
            lambda: garment_geometry(np.full((48, 64), nan), DEPTH, K, ABOVE),
        ),
        ("garment_geometry K None", "garment_geometry K", lambda: garment_geometry(MASK, DEPTH, None, ABOVE)),
        (
            "garment_geometry T_world_cam a matrix",
            "garment_geometry T_world_cam",
            lambda: garment_geometry(MASK, DEPTH, K, np.eye(4)),
        ),
        (
            "garment_geometry config None",
            "garment_geometry config",
            lambda: garment_geometry(MASK, DEPTH, K, ABOVE, None),
        ),
        ("board_coloured grey image", "rgb must be", lambda: board_coloured(GREY)),
        ("board_coloured float image", "rgb must be uint8", lambda: board_coloured(RGB.astype(float))),
        (
            "PanelAngleSearch config None",
            "PanelAngleSearch config",
            lambda: PanelAngleSearch(K, ABOVE, BoardGeometry(), None),
        ),
        (
            "PanelAngleSearch T_world_cam a matrix",
            "PanelAngleSearch T_world_cam",
            lambda: PanelAngleSearch(K, np.eye(4), BoardGeometry(), BoardTrackerConfig()),
        ),
        (
            "PanelAngleSearch intrinsics None",
            "PanelAngleSearch intrinsics",
            lambda: PanelAngleSearch(None, ABOVE, BoardGeometry(), BoardTrackerConfig()),
        ),
        (
            "PanelAngleSearch geometry None",
            "PanelAngleSearch geometry",
            lambda: PanelAngleSearch(K, ABOVE, None, BoardTrackerConfig()),
        ),
        ("PanelAngleSearch.angle panel bogus", "panel='bogus'", lambda: angle(panel="bogus")),
        ("PanelAngleSearch.angle panel middle", "panel='middle'", lambda: angle(panel="middle")),
        ("PanelAngleSearch.angle previous NaN", "previous=nan", lambda: angle(previous=nan)),
        ("PanelAngleSearch.angle previous inf", "previous=inf", lambda: angle(previous=inf)),
        (
            "PanelAngleSearch.angle depth of another size",
            "depth has shape (10, 10)",
            lambda: angle(depth=np.ones((10, 10))),
        ),
        (
            "PanelAngleSearch.angle board_px of another size",
            "board_px has shape",
            lambda: angle(board_px=ONES[:10, :10]),
        ),
        (
            "PanelAngleSearch.angle board_px grey image",
            "board_px is not a mask",
            lambda: angle(board_px=GREY),
        ),
        (
            "PanelAngleSearch.angle board_pose a matrix",
            "angle board_pose",
            lambda: angle(board_pose=np.eye(4)),
        ),
        (
            "harris_corners region of another size",
            "region has shape (10, 10)",
            lambda: harris_corners(RGB, ONES[:10, :10]),
        ),
        ("harris_corners region grey image", "region is not a mask", lambda: harris_corners(RGB, GREY)),
        ("harris_corners config None", "harris_corners config", lambda: harris_corners(RGB, None, None)),
        ("outline_key_points geometry None", "outline_key_points geom", lambda: outline_key_points(None)),
        ("outline_extent geometry None", "outline_extent geom", lambda: outline_extent(None)),
        (
            "coarse_board_pose region of another size",
            "region has shape (10, 10)",
            lambda: coarse(region=ONES[:10, :10]),
        ),
        ("coarse_board_pose region grey image", "region is not a mask", lambda: coarse(region=GREY)),
        (
            "coarse_board_pose depth of another size",
            "depth has shape (10, 10)",
            lambda: coarse(depth=np.ones((10, 10))),
        ),
        ("coarse_board_pose K None", "coarse_board_pose K", lambda: coarse(K=None)),
        ("coarse_board_pose config None", "coarse_board_pose config", lambda: coarse(config=None)),
        ("refine_board_pose harris of 3 columns", "harris must be", lambda: refine(harris=np.zeros((4, 3)))),
        ("refine_board_pose NaN harris", "harris contains NaN", lambda: refine(harris=np.full((4, 2), nan))),
        (
            "refine_board_pose key_points of 2 columns",
            "key_points must be",
            lambda: refine(key_points=np.zeros((5, 2))),
        ),
        (
            "refine_board_pose NaN key_points",
            "key_points contains NaN",
            lambda: refine(key_points=np.full((5, 3), nan)),
        ),
        ("refine_board_pose pose a matrix", "refine_board_pose pose", lambda: refine(pose=np.eye(4))),
        ("refine_board_pose config None", "refine_board_pose config", lambda: refine(config=None)),
        ("BoardSpaceConfig max_height_m inf", "max_height_m=inf", lambda: BoardSpaceConfig(max_height_m=inf)),
        ("BoardSpaceConfig margin_m NaN", "margin_m=nan", lambda: BoardSpaceConfig(margin_m=nan)),
        ("BoardSpaceConfig margin_m -0.01", "margin_m=-0.01", lambda: BoardSpaceConfig(margin_m=-0.01)),
        ("BoardSpaceConfig behind_m NaN", "behind_m=nan", lambda: BoardSpaceConfig(behind_m=nan)),
        ("BoardSpace NaN angle", "angles['left']=nan", lambda: space(angles=dict(FLAT, left=nan))),
        ("BoardSpace board_pose a matrix", "BoardSpace.board_pose", lambda: space(board_pose=np.eye(4))),
        ("BoardSpace intrinsics None", "BoardSpace.intrinsics", lambda: space(intrinsics=None)),
        ("BoardSpace config None", "BoardSpace.config", lambda: space(config=None)),
        ("BoardSpace geometry None", "BoardSpace.geometry", lambda: space(geometry=None)),
        (
            "BoardSpace.on_board_in_board_frame points of 2",
            "p has shape (4, 2)",
            lambda: space().on_board_in_board_frame(np.zeros((4, 2))),
        ),
        (
            "BoardSpace.on_board points of 2",
            "points_world has shape (4, 2)",
            lambda: space().on_board(np.zeros((4, 2))),
        ),
        (
            "BoardSpace.pixels_on_board pixel outside the image",
            "uv: 1 of 1 pixels lie outside",
            lambda: space().pixels_on_board(np.array([[1000, 5]]), DEPTH),
        ),
        (
            "BoardSpace.pixels_on_board NaN pixel",
            "uv must be integer",
            lambda: space().pixels_on_board(np.array([[nan, 5.0]]), DEPTH),
        ),
        (
            "BoardSpace.pixels_on_board fractional pixel",
            "uv must be integer",
            lambda: space().pixels_on_board(np.array([[1.5, 5.0]]), DEPTH),
        ),
        (
            "BoardSpace.pixels_on_board pixels of 3",
            "uv must be pixels",
            lambda: space().pixels_on_board(np.zeros((2, 3), int), DEPTH),
        ),
        (
            "BoardTrackerConfig harris_max_corners 1.5",
            "harris_max_corners=1.5",
            lambda: BoardTrackerConfig(harris_max_corners=1.5),
        ),
        (
            "BoardTrackerConfig refine_iterations 2.5",
            "refine_iterations=2.5",
            lambda: BoardTrackerConfig(refine_iterations=2.5),
        ),
        (
            "BoardTrackerConfig harris_block_size 2.5",
            "harris_block_size=2.5",
            lambda: BoardTrackerConfig(harris_block_size=2.5),
        ),
        (
            "BoardTrackerConfig min_samples 1.5",
            "min_samples=1.5",
            lambda: BoardTrackerConfig(min_samples=1.5),
        ),
        (
            "BoardTrackerConfig region None",
            "BoardTrackerConfig.region",
            lambda: BoardTrackerConfig(region=None),
        ),
        ("BoardTransferConfig grid_px 2.5", "grid_px=2.5", lambda: BoardTransferConfig(grid_px=2.5)),
        (
            "BoardTransferConfig max_queries 10.5",
            "max_queries=10.5",
            lambda: BoardTransferConfig(max_queries=10.5),
        ),
        ("BoardTransferConfig seed 1.5", "seed=1.5", lambda: BoardTransferConfig(seed=1.5)),
        ("BoardTransferConfig min_margin 2.5", "min_margin=2.5", lambda: BoardTransferConfig(min_margin=2.5)),
        ("View rgb float", "View.rgb must be uint8", lambda: View(RGB.astype(float), K, ABOVE)),
        ("View rgb of another size", "View.rgb has shape", lambda: View(RGB[:40], K, ABOVE)),
        ("View intrinsics None", "View.intrinsics", lambda: View(RGB, None, ABOVE)),
        ("View T_world_cam a matrix", "View.T_world_cam", lambda: View(RGB, K, np.eye(4))),
        (
            "View depth of another size",
            "View.depth has shape",
            lambda: View(RGB, K, ABOVE, np.ones((10, 10))),
        ),
        (
            "transfer_board_pose descriptor None",
            "transfer_board_pose descriptor",
            lambda: transfer(descriptor=None),
        ),
        (
            "transfer_board_pose view a tuple",
            "transfer_board_pose view",
            lambda: transfer(view=(WHITE, K, ABOVE)),
        ),
        (
            "transfer_board_pose reference_board a matrix",
            "transfer_board_pose reference_board",
            lambda: transfer(reference_board=np.eye(4)),
        ),
        ("transfer_board_pose tracker None", "transfer_board_pose tracker", lambda: transfer(tracker=None)),
        ("transfer_board_pose config None", "transfer_board_pose config", lambda: transfer(config=None)),
        (
            "BoardVertices.anchor_edge task bogus",
            "task='bogus'",
            lambda: tracker().state.anchor_edge("bogus"),
        ),
        (
            "BoardVertexTracker intrinsics None",
            "BoardVertexTracker intrinsics",
            lambda: BoardVertexTracker(None, ABOVE),
        ),
        (
            "BoardVertexTracker T_world_cam a matrix",
            "BoardVertexTracker T_world_cam",
            lambda: BoardVertexTracker(K, np.eye(4)),
        ),
        (
            "BoardVertexTracker config of another kind",
            "BoardVertexTracker config",
            lambda: BoardVertexTracker(K, ABOVE, config=GarmentMaskConfig()),
        ),
        (
            "BoardVertexTracker geometry of another kind",
            "BoardVertexTracker geometry",
            lambda: BoardVertexTracker(K, ABOVE, geometry=BoardTrackerConfig()),
        ),
        (
            "BoardVertexTracker.initialize coarse_pose a matrix",
            "initialize coarse_pose",
            lambda: BoardVertexTracker(K, ABOVE).initialize(WHITE, DEPTH, coarse_pose=np.eye(4)),
        ),
        (
            "BoardVertexTracker.coarse_pose region of another size",
            "region has shape (10, 10)",
            lambda: BoardVertexTracker(K, ABOVE).coarse_pose(ONES[:10, :10], DEPTH),
        ),
        (
            "BoardVertexTracker.coarse_pose depth of another size",
            "depth has shape (10, 10)",
            lambda: BoardVertexTracker(K, ABOVE).coarse_pose(ONES, np.ones((10, 10))),
        ),
        (
            "BoardVertexTracker.update NaN garment_normal",
            "garment_normal must be",
            lambda: tracker().update(WHITE, DEPTH, garment_normal=np.array([nan, 0, 1.0])),
        ),
        (
            "BoardVertexTracker.update garment_normal of 2",
            "garment_normal must be",
            lambda: tracker().update(WHITE, DEPTH, garment_normal=np.array([0, 1.0])),
        ),
        (
            "BoardVertexTracker.infer_upper_middle front_corners of 3",
            "front_corners has shape (3, 3)",
            lambda: tracker().infer_upper_middle(np.zeros((3, 3)), np.array([0, 0, 1.0])),
        ),
        (
            "BoardVertexTracker.infer_upper_middle garment_normal of 2",
            "garment_normal must be",
            lambda: tracker().infer_upper_middle(np.zeros((2, 3)), np.array([0, 1.0])),
        ),
        (
            "BoardVertexTracker.board_space config None",
            "BoardSpace.config",
            lambda: tracker().board_space(None),
        ),
        ("DenseDescriptor net None", "DenseDescriptor net", lambda: DenseDescriptor(None)),
        ("DenseDescriptor.match NaN desc_a", "desc_a contains NaN", lambda: match(desc_a=DESC * nan)),
        ("DenseDescriptor.match inf desc_b", "desc_b contains NaN or inf", lambda: match(desc_b=DESC * inf)),
        (
            "DenseDescriptor.match pixel outside image A",
            "uv_a: 1 of 1 pixels",
            lambda: match(uv_a=np.array([[100, 5]])),
        ),
        (
            "DenseDescriptor.match negative pixel",
            "uv_a: 1 of 1 pixels",
            lambda: match(uv_a=np.array([[-1, 5]])),
        ),
        ("DenseDescriptor.match NaN pixel", "uv_a contains NaN", lambda: match(uv_a=np.array([[nan, 5.0]]))),
        ("DenseDescriptor.match pixels of 3", "uv_a must be pixels", lambda: match(uv_a=np.zeros((2, 3)))),
        ("DenseDescriptor.match desc_b 2-D", "desc_b must be", lambda: match(desc_b=DESC[..., 0])),
        (
            "DenseDescriptor.match descriptors of different D",
            "desc_b has D = 4",
            lambda: match(desc_b=DESC[..., :4]),
        ),
        (
            "DenseDescriptor.match mask_b of another size",
            "mask_b has shape (10, 10)",
            lambda: match(mask_b=ONES[:10, :10]),
        ),
        ("DenseDescriptor.match mask_b grey image", "mask_b is not a mask", lambda: match(mask_b=GREY)),
        (
            "DescriptorNetConfig descriptor_dim 0",
            "descriptor_dim=0",
            lambda: DescriptorNetConfig(descriptor_dim=0),
        ),
        (
            "DescriptorNetConfig descriptor_dim 2.5",
            "descriptor_dim=2.5",
            lambda: DescriptorNetConfig(descriptor_dim=2.5),
        ),
        ("ToolPoseTracker ambiguity_px NaN", "ambiguity_px=nan", lambda: tool(ambiguity_px=nan)),
        ("ToolPoseTracker ambiguity_px -1", "ambiguity_px=-1", lambda: tool(ambiguity_px=-1)),
        ("ToolPoseTracker window_fraction NaN", "window_fraction=nan", lambda: tool(window_fraction=nan)),
        ("ToolPoseTracker window_fraction -0.2", "window_fraction=-0.2", lambda: tool(window_fraction=-0.2)),
        (
            "ToolPoseTracker upsample_below_px NaN",
            "upsample_below_px=nan",
            lambda: tool(upsample_below_px=nan),
        ),
        ("ToolPoseTracker min_depth_pixels 0", "min_depth_pixels=0", lambda: tool(min_depth_pixels=0)),
        (
            "ToolPoseTracker min_depth_pixels 12.5",
            "min_depth_pixels=12.5",
            lambda: tool(min_depth_pixels=12.5),
        ),
        ("ToolPoseTracker max_plane_rms_m NaN", "max_plane_rms_m=nan", lambda: tool(max_plane_rms_m=nan)),
        ("ToolPoseTracker max_fit_rms_m -1", "max_fit_rms_m=-1", lambda: tool(max_fit_rms_m=-1)),
        ("ToolPoseTracker intrinsics None", "ToolPoseTracker intrinsics", lambda: tool(intrinsics=None)),
        ("ToolPoseTracker tool of another kind", "ToolPoseTracker tool", lambda: tool(tool=BoardGeometry())),
        (
            "ToolPoseTracker T_world_cam a matrix",
            "ToolPoseTracker T_world_cam",
            lambda: tool(T_world_cam=np.eye(4)),
        ),
    ],
    "api: classify": [
        ("BoardFrameGrid resolution_m 0", "resolution_m=0", lambda: BoardFrameGrid(resolution_m=0)),
        ("BoardFrameGrid resolution_m NaN", "resolution_m=nan", lambda: BoardFrameGrid(resolution_m=nan)),
        ("BoardFrameGrid resolution_m 10", "resolution_m=10", lambda: BoardFrameGrid(resolution_m=10)),
        (
            "BoardFrameGrid x_range reversed",
            "x_range=(0.36, -0.36)",
            lambda: BoardFrameGrid(x_range=(0.36, -0.36)),
        ),
        ("BoardFrameGrid y_range NaN", "y_range=(nan, 0.4)", lambda: BoardFrameGrid(y_range=(nan, 0.4))),
        (
            "BoardFrameGrid x_range of 3",
            "x_range=(0.0, 0.1, 0.2)",
            lambda: BoardFrameGrid(x_range=(0.0, 0.1, 0.2)),
        ),
        ("BoardView intrinsics None", "BoardView.intrinsics", lambda: BoardView(None, IDENTITY)),
        ("BoardView T_cam_board a matrix", "BoardView.T_cam_board", lambda: BoardView(K, np.eye(4))),
        (
            "BoardView.of_camera T_world_cam a matrix",
            "of_camera T_world_cam",
            lambda: BoardView.of_camera(K, np.eye(4), IDENTITY),
        ),
        (
            "board_plane_homography view None",
            "board_plane_homography view",
            lambda: board_plane_homography(None),
        ),
        ("mask_in_board_frame grey image", "mask is not a mask", lambda: mask_in_board_frame(GREY, VIEW)),
        ("mask_in_board_frame NaN mask", "mask is not a mask", lambda: mask_in_board_frame(MASK * nan, VIEW)),
        (
            "mask_in_board_frame view None",
            "mask_in_board_frame view",
            lambda: mask_in_board_frame(MASK, None),
        ),
        (
            "mask_in_board_frame grid None",
            "mask_in_board_frame grid",
            lambda: mask_in_board_frame(MASK, VIEW, None),
        ),
        (
            "board_region_features grey image",
            "board_mask is not a mask",
            lambda: board_region_features(GRID_GREY),
        ),
        (
            "board_region_features NaN mask",
            "board_mask is not a mask",
            lambda: board_region_features(np.full(GRID.shape, nan)),
        ),
        (
            "board_region_features board None",
            "board_region_features board",
            lambda: board_region_features(TOP, GRID, None),
        ),
        ("state_features grid None", "state_features grid", lambda: state_features(TOP, None)),
        ("SVCConfig cv_folds 2.5", "cv_folds=2.5", lambda: SVCConfig(cv_folds=2.5)),
        ("SVCConfig search 'yes'", "search='yes'", lambda: SVCConfig(search="yes")),
        (
            "weigh_columns weights of 5 for 75 features",
            "weights has shape (5,)",
            lambda: weigh_columns(np.zeros((3, 75)), np.ones(5)),
        ),
        (
            "weigh_columns NaN weights",
            "weights contains NaN",
            lambda: weigh_columns(np.zeros((3, 75)), np.full(75, nan)),
        ),
        ("feature_weights board_weight NaN", "board_weight=nan", lambda: feature_weights(nan)),
        ("feature_weights board_weight -1", "board_weight=-1", lambda: feature_weights(-1)),
        ("make_model config None", "make_model config", lambda: make_model(None)),
        (
            "ClothingStateClassifier models a list",
            "models must be a dict",
            lambda: ClothingStateClassifier([1, 2]),
        ),
        (
            "ClothingStateClassifier models of a bogus fold",
            "folds ['bogus']",
            lambda: ClothingStateClassifier({"bogus": make_model(SVCConfig())}),
        ),
        (
            "ClothingStateClassifier config None",
            "ClothingStateClassifier config",
            lambda: ClothingStateClassifier({}, None),
        ),
        (
            "ClothingStateClassifier grid None",
            "ClothingStateClassifier grid",
            lambda: ClothingStateClassifier({}, grid=None),
        ),
        (
            "ClothingStateClassifier.fit bogus fold",
            "folds hold ['bogus']",
            lambda: fit(folds=np.array(["bogus"] * 8)),
        ),
        (
            "ClothingStateClassifier.fit no sample",
            "features hold no sample",
            lambda: fit(features=np.zeros((0, 75)), folds=np.array([]), labels=np.array([])),
        ),
        (
            "ClothingStateClassifier.fit groups of another length",
            "groups (3)",
            lambda: fit(groups=np.arange(3), config=SVCConfig(search=True, cv_folds=2)),
        ),
        ("ClothingStateClassifier.fit config None", "fit config", lambda: fit(config=None)),
        (
            "ClothingStateClassifier.predict folds of another length",
            "predict folds has shape (1,)",
            lambda: classifier().predict(np.zeros((3, 75)), np.array(["left_fold"])),
        ),
        (
            "ClothingStateClassifier.is_correct grey image on the grid",
            "mask is not a mask",
            lambda: classifier().is_correct(GRID_GREY, "left_fold"),
        ),
        (
            "ClothingStateClassifier.is_correct view a tuple",
            "view must be a BoardView",
            lambda: classifier().is_correct(MASK, "left_fold", (K, IDENTITY)),
        ),
        ("FeatureSet.concat no part", "parts=[]", lambda: FeatureSet.concat([])),
        ("FeatureSet fold of another length", "fold has 2", lambda: feature_set(fold=np.zeros(2))),
        (
            "FeatureSet.subset keep of another length",
            "subset keep",
            lambda: feature_set().subset(np.ones(2, bool)),
        ),
        ("session_path seed -1", "seed=-1", lambda: session_path(Path("/tmp"), "tshirt", -1, 4)),
        ("session_path n_views 1.5", "n_views=1.5", lambda: session_path(Path("/tmp"), "tshirt", 1, 1.5)),
        (
            "session_features board_pose_noise NaN",
            "board_pose_noise=(nan, 0.0)",
            lambda: session_features(session(), board_pose_noise=(nan, 0.0)),
        ),
        (
            "session_features board_pose_noise negative",
            "board_pose_noise[0]=-0.01",
            lambda: session_features(session(), board_pose_noise=(-0.01, 0.0)),
        ),
        (
            "session_features session without masks",
            "lacks ['masks']",
            lambda: session_features(without(session(), "masks")),
        ),
        ("session_features grid None", "session_features grid", lambda: session_features(session(), None)),
        (
            "load_feature_sets no garment",
            "garments=[]",
            lambda: load_feature_sets([], [1], 4, "/nonexistent"),
        ),
        (
            "load_feature_sets no seed",
            "seeds=[]",
            lambda: load_feature_sets(["tshirt"], [], 4, "/nonexistent"),
        ),
    ],
}


ROWS = [(cls, name, culprit, call) for cls, cases in CASES.items() for name, culprit, call in cases]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize(("cls", "name", "culprit", "call"), ROWS, ids=[f"{r[0]}: {r[1]}" for r in ROWS])
def test_a_bad_perception_input_raises_a_value_error_naming_it(cls, name, culprit, call):
    with pytest.raises(ValueError) as raised:
        call()
    assert culprit in str(raised.value), str(raised.value)


def blob_image() -> np.ndarray:
    """Vertical stripes with a bright disc at (110, 40): the saliency test's scene, smaller."""
    uu = np.mgrid[0:120, 0:160][1]
    img = np.repeat((127 + 60 * np.sin(uu / 3.0)).astype(np.uint8)[..., None], 3, axis=2)
    cv2.circle(img, (110, 40), 12, (255, 255, 255), -1)
    return img


def l_mask() -> np.ndarray:
    m = np.zeros((60, 80), bool)
    m[10:50, 10:30] = True
    m[35:50, 30:70] = True
    return m


def moving_pair() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two frames of a textured square moving by (3, 2) px over a blurred background, and that flow."""
    rng = np.random.default_rng(5)
    bg = cv2.GaussianBlur(rng.integers(40, 120, (96, 128, 3)).astype(np.uint8), (5, 5), 1.0)
    prev, curr = bg.copy(), bg.copy()
    fg = rng.integers(0, 255, (30, 30, 3)).astype(np.uint8)
    prev[30:60, 40:70] = fg
    curr[32:62, 43:73] = fg
    flow = np.zeros((96, 128, 2), np.float32)
    flow[32:62, 43:73] = (3.0, 2.0)
    return prev, curr, flow


def test_saliency_hu_moments_and_features_give_what_they_gave_before():
    s = spectral_residual_saliency(blob_image())
    assert float(s.sum()) == pytest.approx(396.3058166503906, rel=1e-6)
    assert float(s[40, 110]) == pytest.approx(0.036399759352207184, rel=1e-5)
    np.testing.assert_allclose(
        hu_moments(l_mask()),
        [11.476006655885385, 10.514257913220783, 10.122249398084936, 9.353017326660266]
        + [6.89473016221903, 8.313588462266406, 6.977669357665826],
        rtol=1e-9,
    )
    assert float(clothing_features(l_mask()).sum()) == pytest.approx(114.87948171758798, rel=1e-9)


def test_refined_flow_and_its_parts_give_what_they_gave_before():
    prev, curr, flow = moving_pair()
    out = refined_flow(prev, curr, RefinedFlowConfig(lam=2.0), flow=flow)
    assert float(out.refined.sum()) == pytest.approx(2289.017578125, rel=1e-6)
    assert float(out.score.sum()) == pytest.approx(863.8828125, rel=1e-6)
    assert int(out.mask.sum()) == 900 and int(out.contours.sum()) == 956
    assert int(motion_contours(flow, RefinedFlowConfig()).sum()) == 956
    assert int(flow_to_hsv_image(flow).astype(int).sum()) == 350100
    assert int(flow_to_hsv_image(flow, 2.0).astype(int).sum()) == 351900
    vertices = np.array([[50, 45], [5, 5], [100, 90]])
    assert edge_flags(out.mask, vertices, [(0, 1), (1, 2), (2, 0)]).tolist() == [True, False, True]
    assert edge_flags(out.mask, vertices, np.array([[0, 1]])).tolist() == [True]  # index pairs as an array
    assert edge_flags(out.mask, vertices, []).tolist() == []


def test_board_frame_board_space_and_matches_give_what_they_gave_before():
    top = mask_in_board_frame(MASK, VIEW)
    assert int(top.sum()) == 8722
    assert float(state_features(top).sum()) == pytest.approx(91.24995494334863, rel=1e-9)
    np.testing.assert_allclose(
        board_region_features(top),
        [0.29591836734693877, 0.09183673469387756, 0.0, 1.8170833333333332]
        + [-0.22999999999999998, 0.15000000000000002, 0.04999999999999999, 0.394],
        rtol=1e-9,
    )
    assert int(mask_in_board_frame(MASK.astype(np.uint8) * 255, VIEW).sum()) == 8722  # an OpenCV mask
    s = space()
    assert int(s.region(DEPTH).sum()) == 0  # the bare board top: not garment
    assert s.pixels_on_board(np.array([[30, 20], [0, 0], [63, 47]]), np.full((48, 64), 0.895)).sum() == 1
    assert len(s.pixels_on_board(np.zeros((0, 2), int), DEPTH)) == 0
    uv = np.array([[3.2, 4.0], [10, 20], [63, 47]])
    flipped = DESC[::-1].copy()
    assert DenseDescriptor.match(DESC, uv, flipped, MASK).tolist() == [[38, 18], [35, 23], [36, 14]]
    # descriptors of two dtypes are compared in the wider one (torch refused them before)
    assert DenseDescriptor.match(DESC.astype(np.float64), uv, flipped, MASK).tolist() == [
        [38, 18],
        [35, 23],
        [36, 14],
    ]
    fs = feature_set()
    assert len(fs.subset(np.array([0, 2]))) == 2 and len(fs.subset(np.ones(3, bool))) == 3
    assert len(FeatureSet.concat([fs, fs])) == 6
