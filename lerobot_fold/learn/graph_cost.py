"""The paper's cost: Eq. (1) between the demonstration's graph and the robot's, per step, and its
quadratic model.

The per-step loss (the paper's Eq. (8)):

    l_t = w_graph · Eq1(G^E_t, G^R_t; F^E_t) + ½ w_action ‖u_t‖²
          (+ ½ w_rotation ‖q_t − q^E_t‖², off by default)

with the demonstration's refined-flow flags F^E_t (``cost=graph``) or every edge kept (``cost=stg``,
pure STG); no edge is costed on a frame the video did not measure. The LQR step's model is Eq. (1)'s
local quadratic expansion (`graph_cost_expansion`) around the batch's mean state; the board vertices
that are not state entries are held where the demonstration has them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.learn.demo_graph import N_BOARD, DemoGraph
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.quadratic import graph_cost_expansion, quadratic_model
from lerobot_fold.stg.sources import anchor_mask
from lerobot_fold.stg.state import FOLD_STATE_DIM, state_slices
from lerobot_fold.utils.validation import require_non_negative, require_positive

# The graph costs: refined STG (the demonstration's flags F) and pure STG (every edge kept).
GRAPH_COSTS = ("graph", "stg")


@dataclass
class GraphCostWeights:
    """Weights of the per-step loss. Args:
    graph: per metre of Eq. (1).
    action: per unit² of ½‖u‖² (> 0 keeps the LQR step's action block positive definite).
    rotation: per unit² of ½‖q − q^E‖², the plate quaternion against the demonstration's (not in
        Eq. (1); 0, off, by default).
    smoothing_m: the cost model's smoothing of each edge norm, sqrt(‖r‖² + smoothing_m²).
    """

    graph: float = 10.0
    action: float = 1.0
    rotation: float = 0.0
    smoothing_m: float = 0.01

    def __post_init__(self):
        require_non_negative("GraphCostWeights", graph=self.graph, action=self.action, rotation=self.rotation)
        require_positive("GraphCostWeights", smoothing_m=self.smoothing_m)


class GraphCost:
    """The per-step loss of one fold against one demonstration graph (already resampled to T), a
    `StepCost` of the robot's graph (`RobotGraphObservation`'s ``stg_ee``, ``stg_board``, ``stg_quat``)."""

    observation_keys = ("stg_ee", "stg_board", "stg_quat")

    def __init__(self, demo: DemoGraph, weights: GraphCostWeights, use_flags: bool = True):
        self.demo, self.weights, self.use_flags = demo, weights, use_flags
        self.anchors = anchor_mask(demo.task)

    @property
    def task(self) -> str:
        return self.demo.task

    @property
    def horizon(self) -> int:
        return len(self.demo)

    def flags(self, t: int) -> np.ndarray:
        """F of step t: the demonstration's (refined), or all kept (pure STG); none where it is unmeasured."""
        f = self.demo.flags[t] if self.use_flags else np.ones(N_BOARD, bool)
        return f & self.demo.measured[t]

    def step_cost(self, t: int, observation, u: np.ndarray) -> float:
        """l_t of the robot's graph in ``observation`` (``observation_keys``) and the action u [7]."""
        return self.graph_loss(
            t,
            observation["stg_ee"],
            np.reshape(observation["stg_board"], (N_BOARD, 3)),
            observation["stg_quat"],
            u,
        )

    def graph_loss(
        self, t: int, robot_ee: np.ndarray, robot_board: np.ndarray, quat: np.ndarray, u: np.ndarray
    ) -> float:
        """l_t for the robot's plate [3], board vertices [16, 3], plate quaternion [4] and action u [7]."""
        d = self.demo
        eq1 = graph_cost(d.ee[t][None], d.board[t], robot_ee[None], robot_board, flags=self.flags(t)[None])
        w = self.weights
        return float(
            w.graph * eq1 + 0.5 * w.action * u @ u + 0.5 * w.rotation * np.sum((quat - d.quat[t]) ** 2)
        )

    def model(
        self, X: np.ndarray, U: np.ndarray | None = None, costs: np.ndarray | None = None
    ) -> QuadraticCost:
        """The LQR step's quadratic model around the mean of the rollouts' states X [N, T, 21]: Eq. (1)'s
        local expansion (`graph_cost_expansion`; the actions and sampled costs are not needed)."""
        sl, w, d = state_slices(), self.weights, self.demo
        x0 = X.mean(axis=0)
        flags = np.stack([self.flags(t) for t in range(self.horizon)])
        others = ~self.anchors
        v, g, H = graph_cost_expansion(
            x0,
            sl["plate_position"],
            sl["anchor_points"],
            d.ee,
            d.board[:, self.anchors],
            flags=flags[:, self.anchors],
            alpha=w.smoothing_m**2,
            demo_fixed=d.board[:, others],
            robot_fixed=d.board[:, others],
            fixed_flags=flags[:, others],
        )
        C, c, cc = quadratic_model(x0, w.graph * v, w.graph * g, w.graph * H)
        n = FOLD_STATE_DIM + ACTION_DIM
        CC, c_full = np.zeros((self.horizon, n, n)), np.zeros((self.horizon, n))
        CC[:, :FOLD_STATE_DIM, :FOLD_STATE_DIM], c_full[:, :FOLD_STATE_DIM] = C, c
        CC[:, FOLD_STATE_DIM:, FOLD_STATE_DIM:] = w.action * np.eye(ACTION_DIM)
        q = sl["plate_orientation"]
        CC[:, q, q] += w.rotation * np.eye(4)
        c_full[:, q] -= w.rotation * d.quat
        cc = cc + 0.5 * w.rotation * np.sum(d.quat**2, axis=1)
        return QuadraticCost(CC, c_full, cc)
