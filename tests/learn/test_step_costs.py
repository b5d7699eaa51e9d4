"""Every training cost is one `StepCost`: a per-step loss of the observation entries it names, and the
quadratic model the trainer takes from it."""

import numpy as np
import pytest

from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.fold_task import ExpertReference, OracleCostWeights, oracle_cost_model
from lerobot_fold.learn.graph_cost import GraphCost, GraphCostWeights
from lerobot_fold.learn.oracle_task import OracleVideoCost
from lerobot_fold.learn.tcn_task import TcnCost, TcnCostWeights
from lerobot_fold.pilqr.cost import QuadraticCost, StateQuadraticCost, StepCost
from lerobot_fold.pilqr.toy_task import PointContactCost, PointContactEnv, PointContactParams
from lerobot_fold.stg.state import FOLD_STATE_DIM, STATE_KEYS, state_slices


def _reference(T: int) -> ExpertReference:
    rng = np.random.default_rng(0)
    quat = rng.normal(size=(T, 4))
    return ExpertReference(
        rng.normal(size=(T, 3)) * 0.1,
        quat / np.linalg.norm(quat, axis=1, keepdims=True),
        rng.normal(size=(T, 6)) * 0.1,
        np.zeros((T, 7)),
    )


def test_every_cost_is_a_step_cost_with_a_model_over_its_horizon(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "left_fold")
    quadratic = oracle_cost_model(_reference(5), OracleCostWeights())
    costs = [
        GraphCost(demo, GraphCostWeights()),
        TcnCost(np.zeros((5, 8)), "left_fold", TcnCostWeights()),
        OracleVideoCost(quadratic, "left_fold"),
        StateQuadraticCost(quadratic, STATE_KEYS),
    ]
    rng = np.random.default_rng(1)
    X, U = rng.normal(size=(4, 5, FOLD_STATE_DIM)) * 0.01, rng.normal(size=(4, 5, 7)) * 0.01
    for cost in costs:
        assert isinstance(cost, StepCost), type(cost).__name__
        model = cost.model(X, U, rng.normal(size=(4, 5)))
        assert isinstance(model, QuadraticCost) and model.T == cost.horizon == 5, type(cost).__name__
    assert not isinstance(
        quadratic, StepCost
    )  # a bare quadratic names no observation: it is not a task's cost


def test_a_graph_costs_loss_of_an_observation_is_its_loss_of_the_graph(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "left_fold")
    cost = GraphCost(demo, GraphCostWeights(graph=10.0, action=1.0, rotation=2.0))
    rng = np.random.default_rng(2)
    ee, board, quat, u = (
        demo.ee[3] + 0.01,
        demo.board[3] + 0.003,
        demo.quat[3] + 0.1,
        rng.normal(size=7) * 0.01,
    )
    observation = {"stg_ee": ee, "stg_board": board.ravel(), "stg_quat": quat}
    assert set(observation) == set(cost.observation_keys)
    want = cost.graph_loss(3, ee, board, quat, u)
    assert want > 0.5 * u @ u  # the graph and rotation terms are on
    assert cost.step_cost(3, observation, u) == pytest.approx(want, rel=1e-12)


def test_a_state_quadratic_is_zero_on_its_reference_and_half_its_weight_off_it():
    T, w = 3, np.array([4.0] * FOLD_STATE_DIM)
    x_ref = np.random.default_rng(3).normal(size=(T, FOLD_STATE_DIM))
    cost = StateQuadraticCost(QuadraticCost.tracking(x_ref, wx=w, wu=np.zeros(7)), STATE_KEYS)

    def observation(x):
        return {k: x[s] for k, s in state_slices().items()}

    assert cost.step_cost(1, observation(x_ref[1]), np.zeros(7)) == pytest.approx(0.0, abs=1e-12)
    off = x_ref[1].copy()
    off[0] += 0.5
    assert cost.step_cost(1, observation(off), np.zeros(7)) == pytest.approx(0.5 * 4.0 * 0.25, rel=1e-12)


def test_the_toy_tasks_cost_is_the_negated_reward_of_its_env():
    params = PointContactParams()
    env, cost = PointContactEnv(params), PointContactCost(params)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(4)
    for t in range(5):
        u = rng.normal(size=2)
        position = env.p.copy()
        obs, reward, *_ = env.step(u)
        assert cost.step_cost(t, {"position": position}, u) == pytest.approx(-reward, rel=1e-12)
