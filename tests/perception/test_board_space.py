"""Which 3-D points stand on the tracked board (`BoardSpace`): flat panels, a lifted one, a folded one."""

import numpy as np
import pytest

from lerobot_fold.geometry.board import BoardGeometry, hinges, panel_corners
from lerobot_fold.geometry.camera import CameraIntrinsics, project
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.perception.board_space import BoardSpace, BoardSpaceConfig

GEOM = BoardGeometry()
FLAT = {"left": 0.0, "right": 0.0, "bottom": 0.0}
K = CameraIntrinsics.from_fovy(320, 240)


def pose(R: np.ndarray, t) -> Pose:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return Pose.from_matrix(T)


IDENTITY = pose(np.eye(3), [0.0, 0.0, 0.0])


def camera_above(board: Pose, height: float = 0.9) -> Pose:
    """A camera looking straight down at the board's middle from ``height``: x right, y towards the
    board's front."""
    R = np.diag([1.0, -1.0, -1.0])
    return board @ pose(R, [0.0, GEOM.middle_depth / 2, height])


def space(angles=FLAT, board: Pose = IDENTITY) -> BoardSpace:
    return BoardSpace(K, camera_above(board), board, angles, GEOM)


def test_flat_board_heights():
    s = space()
    middle = np.array([0.0, 0.16, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    pts = np.array(
        [
            middle + 0.008 * up,  # cloth on the middle
            middle,  # bare middle
            middle + 0.2 * up,  # the arm above it
            [0.0, 0.16, -0.03],  # the table seen through nothing (below the top)
            [-0.25, 0.16, 0.008],  # cloth on the left panel
            [-0.12 - 0.18 - 0.03, 0.16, 0.008],  # beyond the left panel's free edge + margin
            [0.0, -0.1, 0.008],  # on the bottom panel
            [0.0, GEOM.middle_depth + 0.01, 0.008],
        ]
    )  # hanging over the back edge (margin)
    np.testing.assert_array_equal(s.on_board(pts), [True, False, False, False, True, False, True, True])


def test_a_folded_panel_carries_its_space_and_hides_what_is_under_it():
    h = hinges(GEOM)["left"]
    folded = dict(FLAT, left=np.pi - 0.1)
    s = space(folded)
    on_panel = h.point + h.rotation(folded["left"]) @ (0.09 * h.outward + np.array([0, 0, 0.008]))
    back = h.point + h.rotation(folded["left"]) @ (
        0.09 * h.outward + np.array([0, 0, -0.02])
    )  # the tool on its back
    flat_spot = np.array(
        [-0.25, 0.16, 0.008]
    )  # where the flat left panel's cloth was: now the bare table side
    right_of_fold = np.array([0.11, 0.16, 0.008])  # cloth on the middle beyond the folded panel's reach
    got = s.on_board(np.array([on_panel, back, flat_spot, right_of_fold]))
    np.testing.assert_array_equal(got, [True, False, False, True])
    # With the panel flat: its cloth is there again; the folded panel's cloth point (its top faces
    # down, so 8 mm "above" it is 1 mm over the middle) is bare middle, and the point on its back
    # (2.9 cm over the middle) could be folded cloth.
    flat = space().on_board(np.array([on_panel, back, flat_spot, right_of_fold]))
    np.testing.assert_array_equal(flat, [False, True, True, True])


def inside(boxes: np.ndarray) -> np.ndarray:
    """Each box's corners moved 5% towards its centre (N x 3)."""
    return (boxes + 0.05 * (boxes.mean(-2, keepdims=True) - boxes)).reshape(-1, 3)


def test_panel_boxes_bound_what_is_on_the_board():
    cfg = BoardSpaceConfig()
    flat = space(FLAT)
    boxes = flat.panel_boxes()
    assert boxes.shape == (4, 8, 3)
    assert flat.on_board(inside(boxes)).all()
    assert not flat.on_board(boxes[:, 1::2].reshape(-1, 3) + [0.0, 0.0, 0.01]).any()  # 1 cm above the space
    # A lifted panel's box turns with it (the middle's margin beside its hinge is now behind it) and
    # stands on its top surface: its low corners min_height_m off the panel's plane, its high ones
    # max_height_m.
    lifted = space(dict(FLAT, right=1.2))
    right = lifted.panel_boxes()[2]
    assert lifted.on_board(inside(right)).all()
    assert not flat.on_board(inside(right)[[2, 3, 6, 7]]).any()  # its free edge: high over the table side
    corners = panel_corners(GEOM, "right", 1.2)
    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    heights = np.abs((right - corners[0]) @ (normal / np.linalg.norm(normal)))
    np.testing.assert_allclose(np.sort(heights), [cfg.min_height_m] * 4 + [cfg.max_height_m] * 4, atol=1e-12)


def test_pixels_on_board_follow_the_depth_image_and_the_board_pose():
    c, s_ = np.cos(0.3), np.sin(0.3)
    board = pose(np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1.0]]), [0.1, -0.05, 0.02])
    s = space(board=board)
    cloth = board.transform(np.array([[0.05, 0.2, 0.008], [-0.25, 0.1, 0.008]]))
    bare = board.transform(np.array([[0.0, 0.1, 0.0]]))
    arm = board.transform(np.array([[0.0, 0.1, 0.3]]))
    pts = np.concatenate([cloth, bare, arm])
    T = camera_above(board)
    uv = np.round(project(pts, K, T)).astype(int)
    depth = np.full((K.height, K.width), np.nan)
    for (u, v), p in zip(uv, pts, strict=True):
        depth[v, u] = T.inverse().transform(p)[2]
    # the rounded pixel moves the point by < 2 mm at this range: well inside the height band
    np.testing.assert_array_equal(s.pixels_on_board(uv, depth), [True, True, False, False])
    region = s.region(depth)
    assert region.sum() == 2 and region[uv[0, 1], uv[0, 0]] and region[uv[1, 1], uv[1, 0]]
    assert s.footprint()[uv[0, 1], uv[0, 0]] == 255


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="hinged panels"):
        BoardSpace(K, camera_above(IDENTITY), IDENTITY, {"left": 0.0})
    with pytest.raises(ValueError, match="min_height_m"):
        BoardSpaceConfig(min_height_m=0.1, max_height_m=0.05)
    with pytest.raises(ValueError, match="depth is missing"):
        space().pixels_on_board(np.array([[10, 10]]), None)
