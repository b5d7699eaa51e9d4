"""Garment contour vertices and average normal: a synthetic tilted plane with known answers, then the
simulator."""

import numpy as np
import pytest

from lerobot_fold.geometry.camera import CameraIntrinsics, backproject_pixels, intersect_plane
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
from lerobot_fold.perception.garment_geometry import garment_geometry
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def tilted_plane_scene(tilt_deg: float):
    """A camera 1 m above a plane tilted about x, looking straight down; depth by ray casting."""
    K = CameraIntrinsics.from_fovy(320, 240)
    T = Pose([0, 0, 1.0], quat_from_matrix(np.diag([1.0, -1.0, -1.0])))  # camera z points down
    normal = axis_angle_matrix([1, 0, 0], np.deg2rad(tilt_deg)) @ np.array([0, 0, 1.0])
    v, u = np.mgrid[0:240, 0:320]
    pts = intersect_plane(np.stack([u.ravel(), v.ravel()], -1), K, T, np.zeros(3), normal)
    depth = T.inverse().transform(pts)[:, 2].reshape(240, 320)
    return K, T, normal, depth


def test_normal_and_vertices_of_a_tilted_rectangle():
    K, T, normal, depth = tilted_plane_scene(20.0)
    mask = np.zeros((240, 320), bool)
    mask[60:180, 80:240] = True
    g = garment_geometry(mask, depth, K, T)
    assert g.detected
    assert np.degrees(np.arccos(min(1.0, g.normal_world @ normal))) < 0.05  # and it faces the camera
    assert len(g.vertices_px) == 4
    corners_px = np.array([[80, 60], [80, 179], [239, 179], [239, 60]], float)
    for c in corners_px:
        i = np.argmin(np.linalg.norm(g.vertices_px - c, axis=1))
        assert np.linalg.norm(g.vertices_px[i] - c) <= 1.0
        truth = backproject_pixels(
            g.vertices_px[i], depth[int(g.vertices_px[i][1]), int(g.vertices_px[i][0])], K, T
        )
        assert np.linalg.norm(g.vertices_world[i] - truth[0]) < 0.01
    assert g.planarity_rms_m < 1e-6


def test_small_or_missing_input():
    K, T, _, depth = tilted_plane_scene(0.0)
    assert not garment_geometry(np.zeros((240, 320), bool), depth, K, T).detected
    with pytest.raises(ValueError, match="missing"):
        garment_geometry(np.ones((240, 320), bool), None, K, T)
    with pytest.raises(ValueError, match="mask has shape"):
        garment_geometry(np.ones((10, 10), bool), depth, K, T)


@pytest.mark.parametrize("embodiment,camera", [("robot", "workspace"), ("human", "demonstrator")])
def test_simulated_garment_normal_and_outline(embodiment, camera):
    world = FoldWorld(WorldConfig(seed=47, embodiment=embodiment))
    world.step(100)
    rgb, depth = world.render(camera)
    g = garment_geometry(garment_mask(rgb), depth, world.intrinsics(), world.extrinsics(camera))
    V = world.garment_vertices()
    n = np.linalg.svd(V - V.mean(0))[2][2]
    assert np.degrees(np.arccos(abs(g.normal_world @ n))) < 2.0
    # Every contour vertex lies on the garment's edge: within 1.5 cm of its cloth surface (points on every
    # mesh triangle), about 4 pixels of 320 x 240 at the cameras' 0.8-1 m.
    s = np.linspace(0.0, 1.0, 9)
    bary = np.array([(a, b, 1 - a - b) for a in s for b in s if a + b <= 1 + 1e-9])
    surface = np.einsum("kb,tbd->tkd", bary, V[world.garment_mesh.triangles]).reshape(-1, 3)
    d = np.min(np.linalg.norm(g.vertices_world[:, None] - surface[None], axis=-1), axis=1)
    assert len(g.vertices_world) >= 6 and np.all(d < 0.015), d
    world.close()
