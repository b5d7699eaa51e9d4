"""Graph sources: the shared rules (flags, ages, cloth resampling), the oracle on the simulator, and
the perception source against it on a simulated demonstration."""

import numpy as np
import pytest

from lerobot_fold.geometry.board import panel_corners
from lerobot_fold.stg.sources import (
    BOARD_IDS,
    GraphSourceConfig,
    OracleGraphSource,
    PerceptionGraphSource,
    _Ages,
    _Flags,
    anchor_mask,
    resample_polyline,
)


def test_the_anchor_edge_is_the_folded_panels_free_edge():
    assert [BOARD_IDS[i] for i in np.flatnonzero(anchor_mask("left_fold"))] == ["left.2", "left.3"]
    assert [BOARD_IDS[i] for i in np.flatnonzero(anchor_mask("mid_fold"))] == ["bottom.2", "bottom.3"]


def test_a_square_outline_is_resampled_evenly_by_arc_length():
    square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    points = resample_polyline(square, 8)
    np.testing.assert_allclose(points[:4], [[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [1, 0.5, 0]])
    steps = np.linalg.norm(np.diff(np.concatenate([points, points[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.5)


def test_flags_keep_the_anchor_edge_until_something_moves_then_follow_motion_for_a_window():
    flags = _Flags(GraphSourceConfig(task="right_fold", flag_window=2))
    still = np.zeros(16, bool)
    np.testing.assert_array_equal(flags.update(still)[0], anchor_mask("right_fold"))
    moving = still.copy()
    moving[[0, 9]] = True
    assert np.flatnonzero(flags.update(moving)[0]).tolist() == [0, 9]
    assert np.flatnonzero(flags.update(still)[0]).tolist() == [0, 9]  # still within the window of 2
    assert not flags.update(still)[0].any()  # no anchor fallback once the board has moved


def test_ages_count_frames_since_a_vertex_was_measured():
    ages = _Ages(3)
    ages.update(np.array([True, False, True]))
    np.testing.assert_array_equal(ages.update(np.array([True, False, False])), [0, 2, 1])


@pytest.fixture(scope="module")
def demonstration():
    """The demonstrator's left fold (seed 3), its camera's RGB-D frames and the world after each step."""
    from lerobot_fold.sim.expert_steps import expert_fold_steps
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    world = FoldWorld(WorldConfig(seed=3, embodiment="human"))
    world.reset()
    world.step(100)
    camera = "demonstrator"
    oracle, frames = OracleGraphSource(GraphSourceConfig(task="left_fold")), []
    rgb, depth = world.render(camera)
    frames.append((rgb, depth, oracle.update(world)[0]))
    for k, _ in expert_fold_steps(world, "left_fold"):
        if k % 2 == 0:
            rgb, depth = world.render(camera)
            frames.append((rgb, depth, oracle.update(world)[0]))
    K, T = world.intrinsics(), world.extrinsics(camera)
    board = world.board
    world.close()
    return K, T, board, frames


@pytest.mark.slow
def test_the_oracle_graph_is_the_board_and_plate_in_the_board_frame(demonstration):
    _, _, board, frames = demonstration
    first = frames[0][2]
    # flat but for the hinge's sag under the panel's weight (about 0.2 mm at the free edge)
    np.testing.assert_allclose(first.board[4:8], panel_corners(board, "left", 0.0), atol=1e-3)
    np.testing.assert_array_equal(first.flags[0], anchor_mask("left_fold"))
    flags = np.array([f.flags[0] for _, _, f in frames])
    moving = flags[:, 6:8].all(axis=1)  # the left panel's free edge
    assert moving.any(), "the left panel's free edge never moved in the oracle graph"
    after = flags[np.argmax(moving) :]
    # The right and bottom panels stay still once the fold has begun, but for the shake of the left
    # panel landing on the middle (on some CPUs the right panel's free edge dips 2.3-2.7 mm, past the
    # 2 mm threshold, in 2 frames, each flagged for the flag window): at most two such shakes.
    others = after[:, 8:].any(axis=1)
    assert others.sum() <= 2 * GraphSourceConfig().flag_window, others.astype(int)
    assert not after[:, :6].any()  # nor do the middle's corners and the left panel's hinge-side ones


@pytest.mark.slow
def test_perception_builds_the_oracle_graph_from_pixels(demonstration):
    K, T, _, frames = demonstration
    source = PerceptionGraphSource(K, T, GraphSourceConfig(task="left_fold"), fps=5.0)
    built = [g for rgb, depth, _ in frames for g in source.update(rgb, depth)]
    source.close()
    assert len(built) == len(frames)
    oracle = [f for _, _, f in frames]
    ee = np.array([np.linalg.norm(b.ee - o.ee) for b, o in zip(built, oracle, strict=True)])
    vb = np.concatenate(
        [np.linalg.norm(b.board - o.board, axis=1) for b, o in zip(built, oracle, strict=True)]
    )
    assert np.median(ee) < 0.005 and np.median(vb) < 0.010, (np.median(ee), np.median(vb))
    # the refined flow sees the left panel turn: its corners are flagged in some frame, mostly with the oracle
    assert any(b.flags[0, 4:8].any() for b in built[2:])


@pytest.mark.slow
def test_a_graph_without_edge_flags_has_the_same_vertices_and_skips_the_flow(demonstration, monkeypatch):
    """``edge_flags=False`` (the robot's own graph in training and in the stg_pilqr policy, which read no
    flags): the same vertices from the same pixels, the refined flow never computed, the anchor edge
    alone flagged."""
    import lerobot_fold.stg.sources as sources

    K, T, _, frames = demonstration
    full = PerceptionGraphSource(K, T, GraphSourceConfig(task="left_fold"), fps=5.0)
    with_flags = [g for rgb, depth, _ in frames[:12] for g in full.update(rgb, depth)]

    def no_flow(*args, **kwargs):
        raise AssertionError("the refined flow was computed for a graph without edge flags")

    monkeypatch.setattr(sources, "refined_flow", no_flow)
    lean = PerceptionGraphSource(K, T, GraphSourceConfig(task="left_fold", edge_flags=False), fps=5.0)
    without = [g for rgb, depth, _ in frames[:12] for g in lean.update(rgb, depth)]
    assert len(without) == len(with_flags) > 5
    for a, b in zip(with_flags, without, strict=True):
        for name in ("ee", "ee_quat", "board", "cloth"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        np.testing.assert_array_equal(b.flags[0], anchor_mask("left_fold"))
    assert any(not np.array_equal(a.flags, b.flags) for a, b in zip(with_flags, without, strict=True))
