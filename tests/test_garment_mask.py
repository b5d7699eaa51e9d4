"""The garment mask from colour against the simulator's projected garment mesh."""

import cv2
import numpy as np
import pytest

from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.sim.cameras import project
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def true_garment_mask(world: FoldWorld, camera: str, w: int, h: int) -> np.ndarray:
    """Pixels covered by the garment mesh's triangles (no occluders in these scenes)."""
    uv = project(world.garment_vertices(), world.intrinsics(w, h), world.extrinsics(camera))
    m = np.zeros((h, w), np.uint8)
    for tri in world.garment_mesh.triangles:
        cv2.fillConvexPoly(m, np.round(uv[tri]).astype(np.int32), 1)
    return m.astype(bool)


@pytest.mark.parametrize("seed", [0, 3, 5])
@pytest.mark.parametrize("camera", ["workspace", "demonstrator"])
def test_garment_mask_matches_the_projected_mesh(seed, camera):
    world = FoldWorld(WorldConfig(seed=seed, embodiment="robot" if camera == "workspace" else "human"))
    world.step(100)  # let the cloth settle
    rgb, _ = world.render(camera, depth=False)
    truth = true_garment_mask(world, camera, rgb.shape[1], rgb.shape[0])
    mask = garment_mask(rgb)
    iou = (mask & truth).sum() / (mask | truth).sum()
    assert iou > 0.85, (world.randomization.colour, iou)
    world.close()


def test_no_board_in_view_is_a_clear_error():
    with pytest.raises(ValueError, match="board"):
        garment_mask(np.zeros((240, 320, 3), np.uint8))
