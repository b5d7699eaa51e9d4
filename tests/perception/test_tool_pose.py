"""The plate pose from the ArUco cube against the simulator's ground truth."""

import numpy as np
import pytest

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import Pose, rotation_angle
from lerobot_fold.perception.tool_pose import ToolPoseTracker
from lerobot_fold.sim.world import FoldWorld, WorldConfig


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_plate_pose_from_the_workspace_rgbd_camera_at_640x480(seed):
    """The robot's RGB-D camera stands 0.9-1 m from the tool, far enough to keep a moved board in view:
    one marker's RGB-only pose is then 5-30 mm off (docs/benchmarks.md), its depth brings it to ~1 mm."""
    w = FoldWorld(WorldConfig(seed=seed, embodiment="robot"))
    w.set_plate_target(w.board_pose @ Pose([0.05 * seed - 0.1, 0.0, 0.25], [1, 0, 0, 0]))  # cube in view
    w.step(200)
    truth = w.plate_pose()
    rgb, depth = w.render("workspace", width=640, height=480)
    tracker = ToolPoseTracker(w.intrinsics(640, 480), w.extrinsics("workspace"))
    est = tracker.update(rgb, depth)
    assert est.detected and est.age_frames == 0 and est.marker_ids
    assert np.linalg.norm(est.pose_world.position - truth.position) < 0.005
    assert np.rad2deg(rotation_angle(est.pose_world.rotation, truth.rotation)) < 1.0
    # Occluded (a black frame): explicitly not detected, the last pose kept with its age.
    for age in (1, 2):
        miss = tracker.update(np.zeros_like(rgb))
        assert not miss.detected and miss.age_frames == age
        assert miss.pose_world is est.pose_world
    w.close()


def test_no_detection_before_any_pose_and_bad_camera_input():
    K = CameraIntrinsics.from_fovy(320, 240)
    tracker = ToolPoseTracker(K, Pose(np.zeros(3), [1, 0, 0, 0]))
    est = tracker.update(np.full((240, 320, 3), 128, np.uint8))
    assert not est.detected and est.pose_world is None
    with pytest.raises(ValueError, match="uint8"):
        tracker.update(np.zeros((240, 320, 3), np.float32))
    with pytest.raises(ValueError, match="intrinsics"):
        CameraIntrinsics(fx=float("nan"), fy=K.fy, cx=K.cx, cy=K.cy, width=320, height=240)
    with pytest.raises(ValueError, match="must be finite"):  # a NaN extrinsic pose is refused as it is made
        ToolPoseTracker(K, Pose(np.array([np.nan, 0, 0]), [1, 0, 0, 0]))
    with pytest.raises(ValueError, match="intrinsics describe 240 x 320"):  # the colour path checks the size
        tracker.update(np.zeros((480, 640, 3), np.uint8))


@pytest.mark.slow
def test_rgbd_plate_pose_through_a_demonstration_from_the_oblique_view():
    """The demonstrator's camera sees small, oblique markers: depth resolves their planar ambiguity."""
    from lerobot_fold.sim.expert_steps import expert_fold_steps
    from lerobot_fold.sim.ground_truth import visible_marker_faces

    w = FoldWorld(WorldConfig(seed=61, embodiment="human"))
    w.step(100)
    tracker = ToolPoseTracker(w.intrinsics(640, 480), w.extrinsics("demonstrator"))
    errors, angles, detected, visible_frames = [], [], 0, 0
    for k, _ in expert_fold_steps(w, "left_fold"):
        if k % 3:
            continue
        rgb, depth = w.render("demonstrator", width=640, height=480)
        if not visible_marker_faces(w, "demonstrator", 640, 480, depth=depth):
            continue
        visible_frames += 1
        est = tracker.update(rgb, depth)
        if est.detected:
            detected += 1
            truth = w.plate_pose()
            errors.append(np.linalg.norm(est.pose_world.position - truth.position))
            angles.append(np.rad2deg(rotation_angle(est.pose_world.rotation, truth.rotation)))
    assert visible_frames >= 15
    assert detected / visible_frames >= 0.95
    assert np.median(errors) <= 0.005 and np.median(angles) <= 2.0, (np.median(errors), np.median(angles))
    with pytest.raises(ValueError, match="depth has shape"):
        tracker.update(rgb, depth[:10])
    with pytest.raises(ValueError, match="missing|no valid"):
        tracker.update(rgb, np.zeros_like(depth))
    w.close()


def test_an_opencv_contour_refinement_failure_falls_back_to_subpixel_corners(monkeypatch):
    """OpenCV's contour refinement asserts on some grazing markers (`nContours.size() >= 2`): the RGB-D
    search then reads the frame with sub-pixel corners instead of failing the whole encode."""
    import cv2

    import lerobot_fold.perception.tool_pose as tool_pose

    w = FoldWorld(WorldConfig(seed=1, embodiment="robot"))
    w.set_plate_target(w.board_pose @ Pose([-0.05, 0.0, 0.25], [1, 0, 0, 0]))
    w.step(200)
    rgb, depth = w.render("workspace", width=640, height=480)
    real, asked = tool_pose._aruco_detector, []

    class Asserting:
        def detectMarkers(self, grey):  # noqa: N802 (OpenCV's name)
            raise cv2.error("nContours.size() >= 2 in function '_interpolate2Dline'")

    def detector(refinement, *args):
        asked.append(refinement)
        return Asserting() if refinement == cv2.aruco.CORNER_REFINE_CONTOUR else real(refinement, *args)

    monkeypatch.setattr(tool_pose, "_aruco_detector", detector)
    est = ToolPoseTracker(w.intrinsics(640, 480), w.extrinsics("workspace")).update(rgb, depth)
    assert est.detected and np.linalg.norm(est.pose_world.position - w.plate_pose().position) < 0.005
    assert cv2.aruco.CORNER_REFINE_CONTOUR in asked and cv2.aruco.CORNER_REFINE_SUBPIX in asked
    w.close()
