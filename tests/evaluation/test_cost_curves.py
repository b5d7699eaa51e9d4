"""Correct vs wrong imitations: the mistaken plans and the per-step scoring of the cost curves."""

import numpy as np
import pytest

from lerobot_fold.geometry.board import BoardGeometry, hinges
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.sim.expert import plan_fold
from lerobot_fold.sim.imitations import MISTAKES, mistaken_plan
from lerobot_fold.sim.world import HOME_IN_BOARD

BOARD, TOOL = BoardGeometry(), ToolGeometry()


@pytest.mark.parametrize("task", ["left_fold", "mid_fold"])
def test_every_mistake_lasts_as_long_as_the_fold_and_departs_from_it(task):
    good = plan_fold(task, HOME_IN_BOARD, BOARD, TOOL)
    t = np.linspace(0, good.duration, 95)
    for mistake in MISTAKES:
        bad = mistaken_plan(mistake, task, HOME_IN_BOARD, BOARD, TOOL)
        assert bad.duration == pytest.approx(good.duration)
        gap = [np.linalg.norm(bad.pose_at(s).position - good.pose_at(s).position) for s in t]
        assert max(gap) > 0.05, mistake  # the plate goes somewhere else
    # the stall keeps the plate where the push starts; the wrong push moves away from the hinge
    stall = mistaken_plan("stall", task, HOME_IN_BOARD, BOARD, TOOL)
    np.testing.assert_allclose(stall.pose_at(good.duration).position, good.waypoints[4].pose.position)
    wrong = mistaken_plan("wrong_push", task, HOME_IN_BOARD, BOARD, TOOL)
    h = hinges(BOARD)[{"left_fold": "left", "mid_fold": "bottom"}[task]]
    away = (wrong.waypoints[5].pose.position - wrong.waypoints[4].pose.position) @ h.outward
    assert away == pytest.approx(0.12)
    with pytest.raises(ValueError, match="mistake"):
        mistaken_plan("sneeze", task, HOME_IN_BOARD, BOARD, TOOL)


def test_step_costs_are_zero_for_the_demonstration_itself_and_grow_with_a_shift(synthetic_graph):
    from lerobot_fold.evaluation.cost_curves import step_costs
    from lerobot_fold.learn.demo_graph import DemoGraph

    graph = synthetic_graph([0] * 9)
    demo = DemoGraph.from_graph(graph, "left_fold")
    same = step_costs(demo, graph)
    np.testing.assert_allclose(same["refined"], 0.0, atol=1e-12)
    np.testing.assert_allclose(same["pure"], 0.0, atol=1e-12)
    from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph

    shifted = SpatioTemporalGraph(
        tuple(
            GraphFrame(f.t, f.ee + [0.05, 0, 0], f.ee_quat, f.board, f.board_ids, f.cloth, f.flags)
            for f in graph.frames
        )
    )
    costs = step_costs(demo, shifted)
    n_flags = demo.flags.sum(axis=1)
    np.testing.assert_allclose(costs["refined"], 0.05 * n_flags, rtol=1e-9)
    np.testing.assert_allclose(costs["pure"], 0.05 * 16, rtol=1e-9)


def test_discrimination_reports_auc_and_separation():
    from lerobot_fold.evaluation.cost_curves import discrimination

    runs = [
        {"correct": True, "refined": [1.0, 1.0], "pure": [2.0, 2.0]},
        {"correct": True, "refined": [0.5, 0.5], "pure": [6.0, 0.0]},
        {"correct": False, "refined": [3.0, 3.0], "pure": [3.0, 2.0]},
        {"correct": False, "refined": [4.0, 4.0], "pure": [9.0, 9.0]},
    ]
    out = discrimination(runs)
    assert out["auc"] == {"refined": 1.0, "pure": 0.75}
    assert out["separation"]["refined"] == pytest.approx(6.0 / 2.0)
    assert out["separation"]["pure"] == pytest.approx(5.0 / 6.0)


def test_step_costs_add_the_tcn_loss_on_the_resampled_embeddings(synthetic_graph):
    from lerobot_fold.baselines.tcn import tcn_reward
    from lerobot_fold.evaluation.cost_curves import step_costs
    from lerobot_fold.learn.demo_graph import DemoGraph
    from lerobot_fold.stg.graph import resample_index

    graph = synthetic_graph([0] * 9)
    demo = DemoGraph.from_graph(graph, "left_fold")
    z_demo = np.zeros((9, 4))
    z_execution = np.arange(18 * 4, dtype=float).reshape(18, 4) / 100  # twice as many frames
    costs = step_costs(demo, graph, z_demo, z_execution)
    assert "tcn" not in step_costs(demo, graph)
    want = -tcn_reward(z_demo, z_execution[resample_index(18, 9)])
    np.testing.assert_allclose(costs["tcn"], want)
    d2 = 0.01**2 + 0.02**2 + 0.03**2  # the execution's frame 0 against the demonstration's
    assert costs["tcn"][0] == pytest.approx(0.8 * d2 + 0.001 * np.sqrt(1e-5 + d2), rel=1e-12)


def test_discrimination_scores_only_the_methods_every_run_has():
    from lerobot_fold.evaluation.cost_curves import discrimination

    runs = [
        {"correct": True, "refined": [1.0], "pure": [1.0], "tcn": [5.0]},
        {"correct": False, "refined": [2.0], "pure": [2.0], "tcn": [1.0]},
    ]
    out = discrimination(runs)
    assert out["auc"] == {"refined": 1.0, "pure": 1.0, "tcn": 0.0}
    assert set(discrimination([{k: v for k, v in r.items() if k != "tcn"} for r in runs])["auc"]) == {
        "refined",
        "pure",
    }
