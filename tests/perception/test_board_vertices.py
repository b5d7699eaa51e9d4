"""Board vertices from RGB-D against the simulator's panel corners (held-out seeds, both cameras)."""

import numpy as np
import pytest

from lerobot_fold.perception.board_vertices import PANELS, BoardVertexTracker, _rotation_between
from lerobot_fold.sim.expert_steps import expert_fold_steps
from lerobot_fold.sim.world import FoldWorld, WorldConfig

VIEWS = [("robot", "workspace"), ("human", "demonstrator")]


def true_corners(world: FoldWorld) -> np.ndarray:
    return np.concatenate([world.panel_corners_world(p) for p in PANELS])


def tracker_for(world: FoldWorld, camera: str) -> BoardVertexTracker:
    return BoardVertexTracker(world.intrinsics(), world.extrinsics(camera), world.board)


@pytest.mark.parametrize("seed", [41, 42, 43])
@pytest.mark.parametrize("embodiment,camera", VIEWS)
def test_initial_vertices_within_5mm(seed, embodiment, camera):
    world = FoldWorld(WorldConfig(seed=seed, embodiment=embodiment))
    world.step(100)
    rgb, depth = world.render(camera)
    state = tracker_for(world, camera).initialize(rgb, depth)
    err = np.linalg.norm(state.all_corners() - true_corners(world), axis=1)
    assert np.median(err) <= 0.005, err
    assert err.max() <= 0.01, err
    assert state.harris_matches >= 4  # the Harris corners took part, not only the region's rectangle
    edge = state.anchor_edge("left_fold")
    assert np.allclose(edge, state.corners["left"][2:4])
    world.close()


@pytest.mark.slow
@pytest.mark.parametrize("embodiment,camera", VIEWS)
def test_vertices_tracked_through_a_fold_within_10mm(embodiment, camera):
    world = FoldWorld(WorldConfig(seed=44, embodiment=embodiment))
    world.step(100)
    rgb, depth = world.render(camera)
    tracker = tracker_for(world, camera)
    tracker.initialize(rgb, depth)
    errors, angles = [], []
    for k, _ in expert_fold_steps(world, "right_fold"):
        if k % 5:
            continue
        rgb, depth = world.render(camera)
        state = tracker.update(rgb, depth)
        errors.append(np.linalg.norm(state.all_corners() - true_corners(world), axis=1))
        angles.append(world.panel_angle("right"))
    errors = np.array(errors)
    assert max(angles) > 2.5  # the panel really turned over
    assert np.median(errors) <= 0.010, np.median(errors, axis=1)
    # The folded panel's free edge (the anchor edge) is followed through the whole sweep.
    right_free = errors[:, 4 * PANELS.index("right") + 2 : 4 * PANELS.index("right") + 4]
    assert np.median(right_free) <= 0.010 and np.percentile(right_free, 90) <= 0.03
    world.close()


def test_hidden_upper_middle_corners_follow_the_garment_normal():
    world = FoldWorld(WorldConfig(seed=45, embodiment="human"))
    world.step(100)
    rgb, depth = world.render("demonstrator")
    tracker = tracker_for(world, "demonstrator")
    state = tracker.initialize(rgb, depth)
    front, up = state.corners["middle"][:2], state.board_pose.rotation[:, 2]
    # A garment lying flat on the middle section (normal = the board's) gives the initial upper corners.
    assert np.allclose(tracker.infer_upper_middle(front, up), state.corners["middle"][[3, 2]], atol=1e-9)
    # A section tilted by 10° about the front edge: the upper corners turn with the garment's normal.
    axis = (front[1] - front[0]) / np.linalg.norm(front[1] - front[0])
    from lerobot_fold.geometry.transforms import axis_angle_matrix

    R = axis_angle_matrix(axis, np.deg2rad(10))
    upper = tracker.infer_upper_middle(front, R @ up)
    rise = (upper - front) @ up
    depth_m = world.board.middle_depth
    assert np.allclose(np.abs(rise), depth_m * np.sin(np.deg2rad(10)), atol=1e-6)
    assert np.allclose(_rotation_between(up, R @ up) @ up, R @ up)
    with pytest.raises(ValueError, match="finite"):
        tracker.infer_upper_middle(front, np.array([np.nan, 0, 1]))
    world.close()


def test_bad_input_is_a_clear_error():
    world = FoldWorld(WorldConfig(seed=46, embodiment="human"))
    rgb, depth = world.render("demonstrator")
    tracker = tracker_for(world, "demonstrator")
    with pytest.raises(RuntimeError, match="initialize"):
        tracker.update(rgb, depth)
    with pytest.raises(ValueError, match="depth is missing"):
        tracker.initialize(rgb, None)
    with pytest.raises(ValueError, match="board"):
        tracker.initialize(np.zeros_like(rgb), depth)
    with pytest.raises(ValueError, match="uint8"):
        tracker.initialize(rgb.astype(np.float32), depth)
    with pytest.raises(ValueError, match="no valid"):
        tracker.initialize(rgb, np.full_like(depth, np.nan))
    world.close()
