"""The folding world: it compiles, renders what it declares, and its cameras are metric."""

import cv2
import numpy as np
import pytest

from lerobot_fold.geometry.board import BoardGeometry, hinges, panel_corners
from lerobot_fold.geometry.camera import CameraIntrinsics, backproject, project
from lerobot_fold.geometry.tasks import GARMENTS
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.sim.garments import mesh_garment
from lerobot_fold.sim.world import FoldWorld, WorldConfig


@pytest.mark.parametrize("garment", GARMENTS)
@pytest.mark.parametrize("embodiment", ["robot", "human"])
def test_scene_compiles(garment, embodiment):
    w = FoldWorld(WorldConfig(garment=garment, embodiment=embodiment, seed=3))
    assert w.model.nflex == 1
    assert w.model.flex_vertnum[w.garment_flex] == len(w.garment_mesh.vertices)
    assert {"workspace", "demonstrator"} <= set(w.camera_names)
    assert w.model.nu == (6 if embodiment == "robot" else 0) + 3  # arm + idle hinge motors
    assert np.isfinite(w.garment_vertices()).all()


def test_garment_meshes_cover_their_outlines():
    from matplotlib.path import Path

    for name in GARMENTS:
        m = mesh_garment(name, spacing=0.03)
        x, y = m.outline[:, 0], m.outline[:, 1]
        outline_area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        a, b, c = (m.vertices[m.triangles[:, i], :2] for i in range(3))
        u, v = b - a, c - a
        mesh_area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
        assert mesh_area == pytest.approx(outline_area, rel=0.12)
        assert Path(m.outline).contains_points(m.vertices[:, :2], radius=1e-6).all()


def test_hinges_flip_panels_over_the_middle():
    g = BoardGeometry()
    for name, h in hinges(g).items():
        flat = panel_corners(g, name, 0.0)
        flipped = panel_corners(g, name, np.pi)
        # A flipped panel lies in the board plane, mirrored across its hinge line.
        assert np.allclose(flipped[:, 2], 0.0, atol=1e-9)
        assert np.allclose(flipped, h.mirror(flat), atol=1e-9)
        assert (panel_corners(g, name, 0.3)[2:, 2] > 0.0).all()  # a positive angle lifts the free edge


def test_rendered_shapes_and_dtypes(robot_world):
    for cam in robot_world.camera_names:
        rgb, depth = robot_world.render(cam)
        assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
        assert depth.shape == (240, 320) and depth.dtype == np.float32
        assert rgb.std() > 10 and 0.3 < np.median(depth) < 2.0
    rgb, depth = robot_world.render("workspace", width=640, height=480)
    assert rgb.shape == (480, 640, 3) and depth.shape == (480, 640)


def test_depth_backprojection_agrees_with_body_positions(human_world):
    w = human_world
    K = w.intrinsics()
    # Free-edge corners of the hinged panels (the garment never covers them), 2.5 cm inside
    # (several pixels from any depth edge at these distances).
    points = []
    for panel in ("left", "right", "bottom"):
        c = w.panel_corners_world(panel)  # at the panel's simulated hinge angle
        inward = (c[1] - c[2]) / np.linalg.norm(c[1] - c[2])  # from the free edge to the hinge
        along = (c[3] - c[2]) / np.linalg.norm(c[3] - c[2])
        points += [c[2] + 0.025 * (inward + along), c[3] + 0.025 * (inward - along)]
    points = np.array(points)
    for cam in ("workspace", "demonstrator"):
        T = w.extrinsics(cam)
        _, depth = w.render(cam)
        uv = project(points, K, T)
        inside = (uv[:, 0] >= 1) & (uv[:, 0] < K.width - 1) & (uv[:, 1] >= 1) & (uv[:, 1] < K.height - 1)
        assert inside.sum() >= 4
        for (u, v), p in zip(uv[inside], points[inside], strict=True):
            # Depth bilinearly sampled at the projected sub-pixel, back-projected along that ray.
            z = cv2.remap(depth, np.float32([[u]]), np.float32([[v]]), cv2.INTER_LINEAR)[0, 0]
            ray = np.array([(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0])
            assert np.linalg.norm(T.transform(ray * z) - p) < 3e-3


def test_backproject_inverts_project():
    from lerobot_fold.geometry.transforms import Pose

    K = CameraIntrinsics.from_fovy(320, 240)
    T = Pose([0.1, -0.2, 0.9], [0.9, 0.3, -0.2, 0.1])
    depth = np.full((240, 320), 0.8, np.float32)
    cloud = backproject(depth, K, T)
    uv = project(cloud.reshape(-1, 3), K, T).reshape(240, 320, 2)
    v, u = np.mgrid[0:240, 0:320]
    assert np.allclose(uv[..., 0], u, atol=1e-6) and np.allclose(uv[..., 1], v, atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        backproject(np.zeros((10, 10)), K)
    with pytest.raises(ValueError, match="NaN"):
        CameraIntrinsics(320, 240, float("nan"), 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="missing"):
        backproject(None, K)
    with pytest.raises(ValueError, match="no valid"):
        backproject(np.full((240, 320), np.nan), K)


@pytest.mark.parametrize("embodiment", ["robot", "human"])
def test_aruco_markers_on_the_tool_are_detected(embodiment):
    from lerobot_fold.geometry.transforms import Pose

    w = FoldWorld(WorldConfig(seed=1, embodiment=embodiment))
    w.set_plate_target(w.board_pose @ Pose([0.0, 0.0, 0.25], [1, 0, 0, 0]))  # in both cameras' view
    w.step(200)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    for cam in ("workspace", "demonstrator"):
        rgb, _ = w.render(cam, depth=False, width=640, height=480)
        _, ids, _ = detector.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        # Mirrored textures are never detected: this fails if a face's texture is flipped.
        assert ids is not None and set(ids.ravel()) <= set(ToolGeometry().marker_ids)


def test_marker_calibration_is_rigid_and_on_the_cube():
    tool = ToolGeometry()
    cube = tool.cube_pose()
    poses = tool.marker_poses()
    assert set(poses) == set(tool.marker_ids)
    for pose in poses.values():
        R = pose.rotation
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
        assert np.linalg.norm(pose.position - cube.position) == pytest.approx(tool.cube_size / 2, abs=1e-9)
        # The marker's z axis points out of the cube.
        assert (pose.position - cube.position) @ R[:, 2] > 0


def test_same_seed_gives_identical_images_and_vertices():
    from lerobot_fold.sim.env import FoldEnv

    outs = []
    for _ in range(2):
        env = FoldEnv(task="left_fold", seed=11)
        obs, _ = env.reset(seed=11)
        for _ in range(5):
            obs, *_ = env.step(np.array([0.0, 0.0, -0.02, 0, 0, 0, 0], np.float32))
        outs.append((obs["pixels"]["workspace"], env.world.garment_vertices()))
        env.close()
    assert np.array_equal(outs[0][0], outs[1][0])
    assert np.array_equal(outs[0][1], outs[1][1])


def test_different_seeds_randomise_the_world():
    a = FoldWorld(WorldConfig(seed=1))
    b = FoldWorld(WorldConfig(seed=2))
    assert not np.allclose(a.board_pose.position, b.board_pose.position)
    assert not np.array_equal(a.render("workspace", depth=False)[0], b.render("workspace", depth=False)[0])
    nominal = FoldWorld(WorldConfig(seed=1, randomize=False))
    assert np.allclose(nominal.board_pose.position[:2], 0.0)


def test_bad_world_config_is_refused():
    with pytest.raises(ValueError, match="garment"):
        WorldConfig(garment="sock")
    with pytest.raises(ValueError, match="embodiment"):
        WorldConfig(embodiment="octopus")
    with pytest.raises(ValueError, match="timestep"):
        WorldConfig(timestep=0.01)
