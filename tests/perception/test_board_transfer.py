"""Board frame transferred from the demonstrator's view to the robot's by descriptor votes + Harris corners.

The geometry is checked with a descriptor whose answer is known: each pixel's board-frame position
(from the rendered depth), so every match is exact. The robot's structure prior is set wrong on purpose
(prior_yaw = π): the outline alone then puts the board back to front, and the votes must turn it round.
The shipped descriptor then does it for real on one pair of workspaces.
"""

import numpy as np
import pytest

from lerobot_fold.geometry.camera import backproject
from lerobot_fold.perception.board_transfer import View, transfer_board_pose
from lerobot_fold.perception.board_vertices import BoardTrackerConfig, BoardVertexTracker, outline_key_points
from lerobot_fold.sim.world import FoldWorld, WorldConfig


class BoardFrameDescriptor:
    """Per pixel: the board-frame (x, y) in decimetres of the surface it shows, for frames it has seen."""

    def __init__(self):
        self.known = {}

    def add(self, world: FoldWorld, camera: str):
        rgb, depth = world.render(camera)
        pts = backproject(depth, world.intrinsics(), world.extrinsics(camera))
        board_xy = world.board_pose.inverse().transform(pts.reshape(-1, 3))[:, :2].reshape(*depth.shape, 2)
        self.known[rgb.tobytes()] = (10 * board_xy).astype(np.float32)
        return rgb, depth

    def compute(self, rgb: np.ndarray) -> np.ndarray:
        return self.known[rgb.tobytes()]


class BlankDescriptor(BoardFrameDescriptor):
    def compute(self, rgb: np.ndarray) -> np.ndarray:
        return np.zeros((*rgb.shape[:2], 2), np.float32)


@pytest.fixture(scope="module")
def views():
    demo = FoldWorld(WorldConfig(seed=50, embodiment="human"))
    robot = FoldWorld(WorldConfig(seed=1050, embodiment="robot"))
    demo.step(100)
    robot.step(100)
    yield demo, robot
    demo.close()
    robot.close()


def _setup(demo, robot, descriptor):
    demo_rgb, demo_depth = descriptor.add(demo, "demonstrator")
    rgb, depth = descriptor.add(robot, "workspace")
    demo_board = (
        BoardVertexTracker(demo.intrinsics(), demo.extrinsics("demonstrator"), demo.board)
        .initialize(demo_rgb, demo_depth)
        .board_pose
    )
    wrong_prior = BoardTrackerConfig(prior_yaw=np.pi)
    K, T = robot.intrinsics(), robot.extrinsics("workspace")
    reference = View(demo_rgb, demo.intrinsics(), demo.extrinsics("demonstrator"))
    return (
        reference,
        demo_board,
        View(rgb, K, T, depth),
        lambda: BoardVertexTracker(K, T, robot.board, wrong_prior),
    )


def test_votes_turn_a_back_to_front_outline_round(views):
    demo, robot = views
    descriptor = BoardFrameDescriptor()
    reference, demo_board, view, tracker = _setup(demo, robot, descriptor)
    key = outline_key_points(robot.board)
    truth = robot.board_pose.transform(key)

    prior_only = tracker().initialize(view.rgb, view.depth).board_pose
    assert np.median(np.linalg.norm(prior_only.transform(key) - truth, axis=1)) > 0.1  # back to front

    moved = transfer_board_pose(descriptor, reference, demo_board, view, tracker())
    error = np.linalg.norm(moved.vertices.board_pose.transform(key) - truth, axis=1)
    assert np.median(error) < 0.005 and error.max() < 0.012, error
    assert moved.votes[0] > 0.8 * moved.matches and moved.votes[1] < 0.1 * moved.matches, moved.votes


def test_uninformative_descriptor_is_a_clear_error(views):
    demo, robot = views
    descriptor = BlankDescriptor()
    reference, demo_board, view, tracker = _setup(demo, robot, descriptor)
    with pytest.raises(ValueError, match="two ends apart"):
        transfer_board_pose(descriptor, reference, demo_board, view, tracker())


def test_shipped_descriptor_carries_the_board_across_workspaces():
    """The real shipped weights: the demonstrator's board (seed 61) onto the UR5's (seed 1061), right end
    up."""
    from lerobot_fold.descriptor.evaluation import transfer_board_corners
    from lerobot_fold.perception.descriptor import DenseDescriptor

    demo = FoldWorld(WorldConfig(seed=61, embodiment="human"))
    robot = FoldWorld(WorldConfig(seed=1061, embodiment="robot"))
    try:
        demo.step(100)
        robot.step(100)
        result = transfer_board_corners(DenseDescriptor.from_pretrained(), demo, robot)
    finally:
        demo.close()
        robot.close()
    assert "transfer_error" not in result, result.get("transfer_error")
    assert np.median(result["transferred_m"]) < 0.01 and max(result["transferred_m"]) < 0.02, result[
        "transferred_m"
    ]
    assert np.median(result["descriptor_only_m"]) > 0.05  # single matches alone do not place corners
