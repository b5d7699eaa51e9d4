"""Generalisation conditions: each changes one thing of a seed's world and keeps the rest."""

import dataclasses

import numpy as np
import pytest

from lerobot_fold.geometry.action import ActionLimits
from lerobot_fold.sim.garments import GARMENT_COLOURS
from lerobot_fold.sim.variations import (
    HELD_OUT_COLOURS,
    PLACEMENT_SCALE,
    TABLE_HEIGHT_M,
    VIEWPOINT_TURN_DEG,
    apply_variation,
    variation_limits,
)
from lerobot_fold.sim.world import FoldWorld, WorldConfig, sample_randomization


@pytest.mark.parametrize("seed", [0, 1000, 1005])
def test_each_variation_changes_its_one_respect_of_the_seeds_world(seed):
    base = sample_randomization(seed)
    view, colours, placement = (apply_variation(base, v, seed) for v in ("viewpoint", "colours", "placement"))
    assert apply_variation(base, "none", seed) == base
    for r in (view, colours, placement):  # the protocol's board placement is the seed's in every condition
        assert r.board_offset == base.board_offset and r.board_yaw == base.board_yaw
    assert view.camera_jitter["demonstrator"] == base.camera_jitter["demonstrator"]
    assert np.linalg.norm(np.subtract(view.camera_jitter["workspace"], base.camera_jitter["workspace"])) > 0.2
    assert colours.colour in HELD_OUT_COLOURS and colours.colour not in GARMENT_COLOURS
    assert (colours.garment_offset, colours.camera_jitter) == (base.garment_offset, base.camera_jitter)
    np.testing.assert_allclose(placement.garment_offset, PLACEMENT_SCALE * np.asarray(base.garment_offset))
    assert placement.garment_yaw == pytest.approx(PLACEMENT_SCALE * base.garment_yaw)
    assert placement.colour == base.colour
    table = apply_variation(base, "table", seed)
    assert base.table_height == 0.0 and table == dataclasses.replace(base, table_height=table.table_height)


def test_the_table_variation_spans_its_range_and_lowers_the_safety_floor_with_it():
    heights = np.array(
        [apply_variation(sample_randomization(s), "table", s).table_height for s in range(400)]
    )
    assert TABLE_HEIGHT_M >= 0.03 and np.abs(heights).max() <= TABLE_HEIGHT_M
    assert heights.min() < -0.9 * TABLE_HEIGHT_M and heights.max() > 0.9 * TABLE_HEIGHT_M
    limits = ActionLimits()
    assert variation_limits(limits, "placement") is limits
    low = variation_limits(limits, "table").workspace_low
    assert low[:2] == limits.workspace_low[:2] and low[2] == pytest.approx(
        limits.workspace_low[2] - TABLE_HEIGHT_M
    )


def test_the_table_carries_the_board_and_garment_and_keeps_their_clearance():
    worlds = [FoldWorld(WorldConfig(seed=1004, variation=v)) for v in ("none", "table")]
    try:
        heights = [w.randomization.table_height for w in worlds]
        assert heights[0] == 0.0 and heights[1] < -0.02  # seed 1004's table stands 3 cm lower
        for w, h in zip(worlds, heights, strict=True):
            table = w.model.geom("table").id
            top = w.model.geom_pos[table][2] + w.model.geom_size[table][2]
            assert top == pytest.approx(h, abs=1e-9)
            # The panels clear the table by the same gap on every table (the plate slides in there).
            assert w.board_pose.position[2] - top == pytest.approx(w.board.base_height, abs=1e-9)
        # The board and the garment on it move down together; the robot's workspace (home) stays.
        assert np.allclose(worlds[1].board_pose.position - worlds[0].board_pose.position, [0, 0, heights[1]])
        drop = worlds[1].garment_vertices()[:, 2] - worlds[0].garment_vertices()[:, 2]
        assert np.allclose(drop, heights[1], atol=1e-6)
        assert np.allclose(worlds[1].home_pose.matrix(), worlds[0].home_pose.matrix())
    finally:
        for w in worlds:
            w.close()


def test_the_moved_camera_keeps_its_distance_to_the_board_and_turns_about_it():
    worlds = [FoldWorld(WorldConfig(seed=3, randomize=False, variation=v)) for v in ("none", "viewpoint")]
    try:
        target = worlds[0].nominal_board_pose.position
        eyes = [w.model.cam_pos[w.model.camera("workspace").id] - target for w in worlds]
        turn = np.degrees(np.arctan2(eyes[1][1], eyes[1][0]) - np.arctan2(eyes[0][1], eyes[0][0]))
        assert turn == pytest.approx(VIEWPOINT_TURN_DEG, abs=1.0)
        assert eyes[1][2] < eyes[0][2] - 0.05  # and lower
    finally:
        for w in worlds:
            w.close()


def test_an_unknown_variation_is_refused_where_a_user_names_it():
    from lerobot_env_fold.configuration_fold import FoldEnvConfig
    from lerobot_fold.sim.env import FoldEnvOptions

    assert FoldEnvConfig(variation="colours").gym_kwargs["variation"] == "colours"
    for make in (
        lambda: FoldEnvConfig(variation="fog"),
        lambda: FoldEnvOptions(variation="fog"),
        lambda: WorldConfig(variation="fog"),
    ):
        with pytest.raises(ValueError, match="viewpoint"):
            make()
