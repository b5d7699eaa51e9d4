"""The paper's Eq. (1) (`graph_cost`), its quadratic model, and the graph containers."""

import numpy as np
import pytest

from lerobot_fold.stg import (
    GraphFrame,
    SpatioTemporalGraph,
    graph_cost,
    graph_cost_expansion,
    quadratic_model,
)

EE = np.array([[0.10, 0.20, 0.05]])
BOARD = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]])


def test_graph_cost_equals_a_hand_computation():
    # demo: ee at (0.1, 0.2, 0.05); robot: the same ee moved by (0, 0.1, 0) and its second corner
    # by (0.1, 0, 0)
    robot_ee = EE + [0.0, 0.1, 0.0]
    robot_board = BOARD + [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]
    # edge 1: demo (0.1, 0.2, 0.05), robot (0.1, 0.3, 0.05): 0.1; edge 2: demo (-0.2, 0.2, 0.05),
    # robot (-0.3, 0.3, 0.05): sqrt(0.01 + 0.01)
    expected = 2.0 * 0.1 + 0.5 * np.sqrt(0.02)
    cost = graph_cost(EE, BOARD, robot_ee, robot_board, weights=[[2.0, 0.5]])
    assert cost.shape == () and cost == pytest.approx(expected, rel=1e-12)


def test_a_graph_costs_nothing_against_itself_or_a_translated_copy():
    rng = np.random.default_rng(0)
    ee, board = rng.normal(size=(5, 2, 3)), rng.normal(size=(5, 6, 3))
    np.testing.assert_array_equal(graph_cost(ee, board, ee, board), np.zeros(5))
    shift = rng.normal(size=(5, 1, 3))  # each step's whole graph moved: edges unchanged
    np.testing.assert_allclose(graph_cost(ee, board, ee + shift, board + shift), np.zeros(5), atol=1e-12)
    assert np.all(graph_cost(ee, board, ee + shift, board) > 0)


def test_pure_stg_costs_at_least_what_the_refined_one_does():
    rng = np.random.default_rng(1)
    ee, board = rng.normal(size=(8, 1, 3)), rng.normal(size=(8, 4, 3))
    robot_ee, robot_board = ee + rng.normal(size=ee.shape), board + rng.normal(size=board.shape)
    flags = rng.random((8, 1, 4)) < 0.5
    pure = graph_cost(ee, board, robot_ee, robot_board)
    refined = graph_cost(ee, board, robot_ee, robot_board, flags=flags)
    assert np.all(pure >= refined) and np.any(pure > refined)
    none_kept = graph_cost(ee, board, robot_ee, robot_board, flags=np.zeros((1, 4), bool))
    np.testing.assert_array_equal(none_kept, np.zeros(8))


def test_the_norm_is_not_squared():
    cost = graph_cost(EE, BOARD[:1], EE + [0.0, 0.0, 2.0], BOARD[:1])
    assert cost == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(robot_ee=np.zeros((2, 3))), "robot_ee"),
        (dict(robot_board=np.zeros((3, 3))), "robot_board"),
        (dict(demo_ee=np.array([[np.nan, 0.0, 0.0]])), "demo_ee"),
        (dict(robot_board=np.array([[0.0, 0.0, 0.0], [np.inf, 0.0, 0.0]])), "robot_board"),
        (dict(demo_board=np.zeros((2, 2))), "demo_board"),
        (dict(weights=np.ones((2, 2))), "weights"),
        (dict(weights=[[1.0, -1.0]]), "weights"),
        (dict(flags=np.ones((1, 3), bool)), "flags"),
        (dict(flags=np.ones((1, 2))), "flags"),
    ],
)
def test_bad_arguments_are_named(kwargs, name):
    args = dict(demo_ee=EE, demo_board=BOARD, robot_ee=EE, robot_board=BOARD) | kwargs
    with pytest.raises(ValueError, match=name):
        graph_cost(**args)


def _state_problem(seed: int = 2, T: int = 4, n_b: int = 2):
    rng = np.random.default_rng(seed)
    ee, anchors = slice(0, 3), slice(5, 5 + 3 * n_b)  # x: ee (3), two other entries, anchors
    x0 = rng.normal(size=(T, 5 + 3 * n_b + 1))
    demo_ee, demo_anchors = rng.normal(size=(T, 3)), rng.normal(size=(T, n_b, 3))
    return x0, ee, anchors, demo_ee, demo_anchors


def test_the_expansion_matches_finite_differences_and_eq1():
    x0, ee, anchors, demo_ee, demo_anchors = _state_problem()
    w, flags = np.array([1.5, 0.7]), np.array([[True, False], [True, True], [False, True], [True, True]])
    alpha = 1e-6

    def value(x):
        return graph_cost_expansion(x, ee, anchors, demo_ee, demo_anchors, w, flags, alpha)[0]

    v, g, H = graph_cost_expansion(x0, ee, anchors, demo_ee, demo_anchors, w, flags, alpha)
    # as alpha -> 0 the smoothed value is Eq. (1) with the state's vertices
    robot_anchors = x0[:, anchors].reshape(len(x0), -1, 3)
    eq1 = graph_cost(
        demo_ee[:, None], demo_anchors, x0[:, None, ee], robot_anchors, weights=w[None], flags=flags[:, None]
    )
    np.testing.assert_allclose(v, eq1, rtol=1e-4)
    h = 1e-6
    for i in range(x0.shape[1]):
        step = np.zeros_like(x0)
        step[:, i] = h
        np.testing.assert_allclose(g[:, i], (value(x0 + step) - value(x0 - step)) / (2 * h), atol=1e-6)
        grad_plus = graph_cost_expansion(x0 + step, ee, anchors, demo_ee, demo_anchors, w, flags, alpha)[1]
        grad_minus = graph_cost_expansion(x0 - step, ee, anchors, demo_ee, demo_anchors, w, flags, alpha)[1]
        np.testing.assert_allclose(H[:, :, i], (grad_plus - grad_minus) / (2 * h), atol=1e-4)
    assert np.all(np.linalg.eigvalsh(H) > -1e-9)  # positive semi-definite


def test_fixed_vertices_add_their_edges_through_the_end_effector_only():
    x0, ee, anchors, demo_ee, demo_anchors = _state_problem(5)
    rng = np.random.default_rng(6)
    demo_fixed, robot_fixed = rng.normal(size=(4, 3, 3)), rng.normal(size=(4, 3, 3))
    fw, ff = np.array([0.5, 1.0, 2.0]), rng.random((4, 3)) > 0.3
    kw = dict(demo_fixed=demo_fixed, robot_fixed=robot_fixed, fixed_weights=fw, fixed_flags=ff)
    v, g, H = graph_cost_expansion(x0, ee, anchors, demo_ee, demo_anchors, alpha=1e-9, **kw)
    # Eq. (1) over all five board vertices, the fixed ones at their given robot positions
    robot_board = np.concatenate([x0[:, anchors].reshape(4, -1, 3), robot_fixed], axis=1)
    eq1 = graph_cost(
        demo_ee[:, None],
        np.concatenate([demo_anchors, demo_fixed], axis=1),
        x0[:, None, ee],
        robot_board,
        weights=np.concatenate([np.ones(2), fw])[None],
        flags=np.concatenate([np.ones((4, 2), bool), ff], axis=1)[:, None],
    )
    np.testing.assert_allclose(v, eq1, rtol=1e-6)
    v0, g0, H0 = graph_cost_expansion(x0, ee, anchors, demo_ee, demo_anchors, alpha=1e-9)
    other = np.setdiff1d(np.arange(x0.shape[1]), np.arange(3))
    np.testing.assert_allclose((g - g0)[:, other], 0.0, atol=1e-12)  # only the end-effector entries move
    assert np.abs(g - g0)[:, :3].max() > 1e-3
    with pytest.raises(ValueError, match="robot_fixed"):
        graph_cost_expansion(
            x0, ee, anchors, demo_ee, demo_anchors, demo_fixed=demo_fixed, robot_fixed=robot_fixed[:, :2]
        )


def test_the_quadratic_model_reproduces_the_expansion_around_its_point():
    x0, ee, anchors, demo_ee, demo_anchors = _state_problem(3)
    v, g, H = graph_cost_expansion(x0, ee, anchors, demo_ee, demo_anchors)
    C, c, cc = quadratic_model(x0, v, g, H)
    dx = 1e-3 * np.random.default_rng(4).normal(size=x0.shape)
    x = x0 + dx
    model = cc + 0.5 * np.einsum("ti,tij,tj->t", x, C, x) + np.einsum("ti,ti->t", x, c)
    taylor = v + np.einsum("ti,ti->t", g, dx) + 0.5 * np.einsum("ti,tij,tj->t", dx, H, dx)
    np.testing.assert_allclose(model, taylor, rtol=1e-10, atol=1e-12)
    true = graph_cost_expansion(x, ee, anchors, demo_ee, demo_anchors)[0]
    np.testing.assert_allclose(model, true, atol=1e-6)


def _frame(t, ee=EE, board=BOARD, ids=("left.0", "left.1"), n_cloth=3, **kw):
    return GraphFrame(t, ee, np.tile([1.0, 0, 0, 0], (len(ee), 1)), board, ids, np.zeros((n_cloth, 3)), **kw)


def test_frames_check_their_vertices_and_keep_lost_ones_with_their_age():
    f = _frame(0.0, board_age=[0, 4])
    assert f.flags.all() and f.board_age.tolist() == [0, 4]
    with pytest.raises(ValueError, match="board"):
        _frame(0.0, board=np.array([[0.0, 0.0, np.nan], [0.3, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="ids"):
        _frame(0.0, ids=("left.0", "left.0"))
    with pytest.raises(ValueError, match="flags"):
        _frame(0.0, flags=np.ones((1, 3), bool))


def test_a_sequence_keeps_one_structure_resamples_evenly_and_costs_eq1():
    demo = SpatioTemporalGraph(tuple(_frame(0.1 * k, ee=EE + [0.01 * k, 0, 0]) for k in range(11)))
    with pytest.raises(ValueError, match="structure"):
        SpatioTemporalGraph((_frame(0.0), _frame(0.1, n_cloth=4)))
    short = demo.resample(6)
    np.testing.assert_allclose(short.times, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    robot = SpatioTemporalGraph(tuple(_frame(f.t, ee=f.ee + [0, 0, 0.02]) for f in short.frames))
    np.testing.assert_allclose(short.cost_against(robot), np.full(6, 2 * 0.02))
    with pytest.raises(ValueError, match="resample"):
        demo.cost_against(robot)


def test_held_end_effector_vertices_are_interpolated_between_sightings_offline():
    quat = np.array([[1.0, 0, 0, 0]])
    frames = [
        _frame(0.0, ee=[[0.0, 0, 0]]),
        _frame(0.1, ee=[[0.0, 0, 0]], ee_age=[1]),
        _frame(0.2, ee=[[0.0, 0, 0]], ee_age=[2]),
        _frame(0.3, ee=[[0.3, 0, 0]]),
        _frame(0.4, ee=[[0.3, 0, 0]], ee_age=[1]),
    ]
    filled = SpatioTemporalGraph(tuple(frames)).interpolate_lost_ee()
    np.testing.assert_allclose(filled.stack("ee")[:, 0, 0], [0.0, 0.1, 0.2, 0.3, 0.3])
    np.testing.assert_array_equal(filled.stack("ee_age")[:, 0], [0, 1, 2, 0, 1])  # still marked as held
    np.testing.assert_allclose(filled.stack("ee_quat")[:, 0], np.repeat(quat, 5, axis=0))
