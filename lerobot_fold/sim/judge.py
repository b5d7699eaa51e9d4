"""Table I's verdict on a run: the four sub-processes in order, then the clothing-state classifier.

The paper counts a fold as a success when approaching, lifting, rotating and pushing were solved in
order (`lerobot_fold.sim.phases`) and the garment is in the correct state after the fold, as the
clothing-state classifier (Sec. III-A-3) sees it. `ClassifierJudge` photographs the garment from
the embodiment's camera with the panels drawn flat over the cloth as it lies (`panels_drawn_flat`,
as the classifier's training masks were taken), masks it (`garment_mask`) and asks the shipped
classifier. The board's pose for the warp into the board frame comes from the simulator: the judge
scores a run, it is never the learner's input.
"""

from __future__ import annotations

from contextlib import contextmanager
from functools import lru_cache

import numpy as np

from lerobot_fold.sim.world import FoldWorld

# The size the shipped classifier's masks were rendered at (`lerobot_fold.renders.clothing_states`).
JUDGE_WIDTH, JUDGE_HEIGHT = 320, 240


@contextmanager
def panels_drawn_flat(world: FoldWorld):
    """Draw every hinged panel flat, the cloth as it lies: a panel lifted off a fold without disturbing it.

    Kinematics only (no physics step), undone on exit. The simulated reopening (`lay_open`) often
    drags or springs the folded cloth, so photographs of a fold's outcome are taken this way.
    """
    d, qpos = world.data, [world.hinge_qpos[p] for p in world.hinge_motor]
    angles = d.qpos[qpos].copy()
    d.qpos[qpos] = 0.0
    world.forward()
    try:
        yield
    finally:
        d.qpos[qpos] = angles
        world.forward()


@lru_cache(maxsize=4)
def _classifier(path: str | None):
    from lerobot_fold.classify.classifier import ClothingStateClassifier

    return ClothingStateClassifier.load(path)


class ClassifierJudge:
    """Whether the garment is in the correct state after a fold, as the classifier sees it from ``camera``.

    ``model``: a saved `ClothingStateClassifier` (None: the shipped one). Loaded once per process.
    """

    def __init__(self, camera: str, model: str | None = None):
        self.camera = camera
        self.classifier = _classifier(model)

    def accepts(self, world: FoldWorld, task: str) -> bool:
        from lerobot_fold.classify.board_frame import BoardView, mask_in_board_frame
        from lerobot_fold.perception.garment_mask import garment_mask

        with panels_drawn_flat(world):
            rgb, _ = world.render(self.camera, depth=False, width=JUDGE_WIDTH, height=JUDGE_HEIGHT)
            T_world_cam = world.extrinsics(self.camera)
        try:
            mask = garment_mask(rgb)
        except ValueError:  # the board is out of this view: nothing to accept
            return False
        view = BoardView.of_camera(world.intrinsics(JUDGE_WIDTH, JUDGE_HEIGHT), T_world_cam, world.board_pose)
        top = mask_in_board_frame(mask, view, self.classifier.grid)
        if not np.any(top):  # no garment on the board: nothing to accept
            return False
        return self.classifier.is_correct(top, task)
