"""The garment mask from colour against the simulator's projected garment mesh."""

import cv2
import numpy as np
import pytest

from lerobot_fold.geometry.camera import project
from lerobot_fold.perception.board_vertices import BoardVertexTracker
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.sim.expert_steps import expert_fold_steps
from lerobot_fold.sim.ground_truth import OBJ_FLEX, render_segmentation
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def true_garment_mask(world: FoldWorld, camera: str, w: int, h: int) -> np.ndarray:
    """Pixels covered by the garment mesh's triangles (no occluders in these scenes)."""
    uv = project(world.garment_vertices(), world.intrinsics(w, h), world.extrinsics(camera))
    m = np.zeros((h, w), np.uint8)
    for tri in world.garment_mesh.triangles:
        cv2.fillConvexPoly(m, np.round(uv[tri]).astype(np.int32), 1)
    return m.astype(bool)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.mark.parametrize("seed", [0, 3, 5])
@pytest.mark.parametrize("camera", ["workspace", "demonstrator"])
def test_garment_mask_matches_the_projected_mesh(seed, camera):
    world = FoldWorld(WorldConfig(seed=seed, embodiment="robot" if camera == "workspace" else "human"))
    world.step(100)  # let the cloth settle
    rgb, _ = world.render(camera, depth=False)
    truth = true_garment_mask(world, camera, rgb.shape[1], rgb.shape[0])
    mask = garment_mask(rgb)
    assert iou(mask, truth) > 0.85, (world.randomization.colour, iou(mask, truth))
    world.close()


def test_no_board_in_view_is_a_clear_error():
    with pytest.raises(ValueError, match="board"):
        garment_mask(np.zeros((240, 320, 3), np.uint8))


@pytest.mark.slow
def test_colour_and_depth_keep_the_garment_while_the_arm_folds():
    """Through a UR5 left fold the arm and tool stand over the board: colour alone loses the garment
    (the arm joins the board's colour region, the plate is taken for cloth); colour and depth against
    the tracked board keep it (IoU against the simulator's segmentation)."""
    world = FoldWorld(WorldConfig(seed=0, embodiment="robot"))
    world.step(100)
    K, T = world.intrinsics(), world.extrinsics("workspace")
    board = BoardVertexTracker(K, T, world.board)
    board.initialize(*world.render("workspace"))
    colour, depth_aware = [], []
    for k, _ in expert_fold_steps(world, "left_fold"):
        if k % 6:
            continue
        rgb, depth = world.render("workspace")
        truth = render_segmentation(world, "workspace", rgb.shape[1], rgb.shape[0])[1] == OBJ_FLEX
        mask = garment_mask(rgb, depth=depth, board=board.board_space())
        board.update(rgb, depth)
        try:
            colour.append(iou(garment_mask(rgb), truth))
        except ValueError:  # no board-coloured region left
            colour.append(0.0)
        depth_aware.append(iou(mask, truth))
    world.close()
    assert min(colour) < 0.5, f"the arm no longer hides the board from the colour mask: {colour}"
    assert min(depth_aware) > 0.9, depth_aware
    assert np.median(depth_aware) > 0.98, depth_aware


def test_depth_without_the_board_is_a_clear_error():
    rgb = np.full((240, 320, 3), 230, np.uint8)
    with pytest.raises(ValueError, match="board_space"):
        garment_mask(rgb, depth=np.ones((240, 320)))
