"""Laying a panel open after a fold keeps the fold; photographs draw panels flat without moving cloth."""

import numpy as np
import pytest

from lerobot_fold.geometry.tasks import TASK_PANEL
from lerobot_fold.renders.descriptor_scenes import hide_garment
from lerobot_fold.sim.expert_steps import run_expert_fold
from lerobot_fold.sim.judge import panels_drawn_flat
from lerobot_fold.sim.mid_fold_start import garment_on_board, lay_open
from lerobot_fold.sim.phases import garment_folded
from lerobot_fold.sim.world import FoldWorld, WorldConfig


def _fold_passes(world, before, task) -> tuple[bool, float]:
    passed, metrics = garment_folded(before, world.garment_vertices_board(), world.board, TASK_PANEL[task])
    return passed, metrics.fraction_folded


@pytest.mark.slow
def test_left_fold_survives_laying_the_panel_open():
    # Seed 100 (demonstrator): a reopening used before dragged a fold from 87.5% down to 5%; this one
    # keeps what the fold laid over (within 5 points).
    world = FoldWorld(WorldConfig(seed=100, embodiment="human", image_width=160, image_height=120))
    try:
        world.reset()
        before = world.garment_vertices_board().copy()
        run_expert_fold(world, "left_fold")
        folded, folded_fraction = _fold_passes(world, before, "left_fold")
        assert folded and folded_fraction >= 0.85, folded_fraction
        assert lay_open(world)  # the garment stays on the board
        assert abs(world.panel_angle("left")) < np.deg2rad(3)
        passed, fraction = _fold_passes(world, before, "left_fold")
        assert passed and fraction >= folded_fraction - 0.05, (folded_fraction, fraction)
        assert garment_on_board(world)
    finally:
        world.close()


def test_panels_drawn_flat_leave_the_cloth_and_come_back():
    world = FoldWorld(WorldConfig(seed=0, image_width=160, image_height=120))
    try:
        world.data.qpos[world.hinge_qpos["right"]] = 2.5
        cloth = world.garment_vertices().copy()
        with panels_drawn_flat(world):
            assert world.panel_angle("right") == 0.0
            np.testing.assert_array_equal(world.garment_vertices(), cloth)
            flat_corners = world.panel_corners_world("right")
        assert world.panel_angle("right") == 2.5
        assert np.ptp(flat_corners[:, 2]) < 1e-6  # drawn flat: its corners level
        assert np.ptp(world.panel_corners_world("right")[:, 2]) > 0.1
    finally:
        world.close()


def test_garment_off_the_board_is_noticed():
    world = FoldWorld(WorldConfig(seed=0, image_width=160, image_height=120))
    try:
        assert garment_on_board(world)
        hide_garment(world)  # the cloth half a metre down, under the table
        assert not garment_on_board(world)
    finally:
        world.close()
