"""PILQR on a fold task of the simulated workspace: the expert reference, the oracle cost, the env wrapper.

The ``oracle`` cost (an ablation on the simulator's state, beside the paper's graph cost) compares,
per step t, the robot's plate-to-anchor relations, anchor positions and plate orientation with the
demonstration's, all in the board frame and all from simulator state:
l_t = ½ w_rel Σ_j ‖(p − a_j) − (p^E_t − a^E_{j,t})‖² + ½ w_anchor Σ_j ‖a_j − a^E_{j,t}‖²
      + ½ w_rot ‖q − q^E_t‖² + ½ w_action ‖u‖².
It is quadratic in the state x (`lerobot_fold.stg.state`), so the same expression is also the
analytic cost model of the LQR step; the contact dynamics are what the model cannot capture.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_fold.geometry.action import ACTION_DIM, ACTION_NAMES
from lerobot_fold.geometry.layout import GRAPH_STATE, N_ANCHORS
from lerobot_fold.learn.rollout_env import TrainingRollout, fold_rollout_record
from lerobot_fold.pilqr.cost import QuadraticCost, StateQuadraticCost, StepCost
from lerobot_fold.pilqr.trainer import TrainingTask
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.sim.env import FoldEnv, FoldEnvOptions, FoldExpert
from lerobot_fold.stg.state import (
    FOLD_STATE_DIM,
    STATE_KEYS,
    STATE_SIZES,
    state_names,
    state_parts,
    state_slices,
)
from lerobot_fold.utils.validation import require_choice, require_non_negative

# Initial controllers: hold the pose (K = 0, k = 0), or "oracle": replay the scripted demonstrator's own
# delta poses, taken from the simulator (a robot never has them; the labelled ablation only).
INITS = ("hold", "oracle")


@dataclass
class OracleCostWeights:
    """Weights of the oracle cost (per m² for positions, per unit² for quaternion and action entries)."""

    relation: float = 100.0
    anchor: float = 100.0
    rotation: float = 10.0
    action: float = 1.0

    def __post_init__(self):
        require_non_negative(
            "OracleCostWeights",
            relation=self.relation,
            anchor=self.anchor,
            rotation=self.rotation,
            action=self.action,
        )


@dataclass
class ExpertReference:
    """The demonstration's board-frame graph per step: plate position [T, 3], quaternion [T, 4],
    anchors [T, 6]."""

    plate: np.ndarray
    quat: np.ndarray
    anchors: np.ndarray
    actions: np.ndarray  # the demonstrator's delta poses [T, 7] (for inspection and the "oracle" init)

    @property
    def horizon(self) -> int:
        return len(self.plate)


def record_expert_reference(
    task: str, embodiment: str = "human", garment: str = "tshirt", seed: int = 0, extra_steps: int = 5
) -> ExpertReference:
    """Run the scripted demonstrator once and keep its graph state before each of its actions."""
    env = FoldEnv(
        task=task,
        garment=garment,
        embodiment=embodiment,
        seed=seed,
        randomize=False,
        pixels=False,
        oracle_state=True,
    )
    try:
        obs, _ = env.reset()
        expert = FoldExpert(env)
        steps = int(np.ceil(expert.duration / env.control_dt)) + extra_steps
        states, actions = [], []
        for _ in range(steps):
            a = expert.act() if not expert.done() else np.zeros(ACTION_DIM, np.float32)
            states.append(obs["environment_state"].astype(np.float64))
            actions.append(a)
            obs, _, terminated, _, info = env.step(a)
        if not info["is_success"]:
            raise RuntimeError(
                f"the expert's {task} demonstration did not succeed ({info['phases']}): "
                "the reference would teach a failed fold"
            )
    finally:
        env.close()
    s = np.array(states)
    return ExpertReference(
        s[:, GRAPH_STATE["plate_position"]],
        s[:, GRAPH_STATE["plate_quat"]],
        s[:, GRAPH_STATE["anchors"]],
        np.array(actions, dtype=np.float64),
    )


def oracle_cost_model(
    reference: ExpertReference, weights: OracleCostWeights, plate_mask: np.ndarray | None = None
) -> QuadraticCost:
    """The oracle cost as residuals D_t x − r_t with weights, turned into a QuadraticCost over y = [x; u].

    Its relation term is the edge term of the paper's Eq. (1), squared, every edge kept (F = 1, w = w_rel).
    ``plate_mask`` [T] (default all): the steps whose plate terms (relation, rotation) are costed; the
    anchor and action terms are costed on every step.
    """
    T = reference.horizon
    mask = np.ones(T, bool) if plate_mask is None else np.asarray(plate_mask, bool)
    if mask.shape != (T,):
        raise ValueError(f"plate_mask has shape {mask.shape}, the reference {T} steps")
    sl = state_slices()
    n = FOLD_STATE_DIM + ACTION_DIM
    rows, targets, w = [], [], []
    p, a, q = sl["plate_position"], sl["anchor_points"], sl["plate_orientation"]
    for j in range(N_ANCHORS):
        aj = slice(a.start + 3 * j, a.start + 3 * j + 3)
        D = np.zeros((3, n))
        D[:, p] = np.eye(3)
        D[:, aj] -= np.eye(3)
        rows.append(D)
        targets.append(reference.plate - reference.anchors[:, 3 * j : 3 * j + 3])
        w.append(np.full(3, weights.relation))
        Da = np.zeros((3, n))
        Da[:, aj] = np.eye(3)
        rows.append(Da)
        targets.append(reference.anchors[:, 3 * j : 3 * j + 3])
        w.append(np.full(3, weights.anchor))
    Dq = np.zeros((4, n))
    Dq[:, q] = np.eye(4)
    rows.append(Dq)
    targets.append(reference.quat)
    w.append(np.full(4, weights.rotation))
    Du = np.zeros((ACTION_DIM, n))
    Du[:, FOLD_STATE_DIM:] = np.eye(ACTION_DIM)
    rows.append(Du)
    targets.append(np.zeros((T, ACTION_DIM)))
    w.append(np.full(ACTION_DIM, weights.action))
    on_plate = [True, False] * N_ANCHORS + [
        True,
        False,
    ]  # the blocks: relation, anchor (per anchor), rotation, action
    D = np.concatenate(rows)
    W = np.concatenate(
        [np.outer(mask if plate else np.ones(T), wk) for plate, wk in zip(on_plate, w, strict=True)], axis=1
    )  # [T, m]
    r = np.concatenate(targets, axis=1)  # [T, m]
    C = np.einsum("im,tm,mj->tij", D.T, W, D)
    c = -(r * W) @ D
    cc = 0.5 * np.sum(W * r**2, axis=1)
    return QuadraticCost(C, c, cc)


class FoldPILQREnv(gym.Wrapper):
    """A `FoldEnv` (no pixels, oracle graph state) under `TrainingRollout`, as a PILQR training env.

    Observation: the named state entries of `lerobot_fold.stg.state` (float32); reward = −(oracle cost
    of x_t, u_t); never terminates (the horizon is the trainer's StepCounter); a crashed rollout's
    rewards are NaN (`TrainingRollout`), which the trainer skips.
    """

    def __init__(self, env, cost: StepCost):
        super().__init__(TrainingRollout(env))
        self.cost = cost
        self.observation_space = spaces.Dict(
            {k: spaces.Box(-np.inf, np.inf, (STATE_SIZES[k],), np.float32) for k in STATE_KEYS}
        )
        self._t = 0
        self._obs: dict | None = None

    @staticmethod
    def _parts(obs) -> dict:
        return state_parts(obs["agent_pos"], obs["environment_state"])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._t = 0
        self._obs = self._parts(obs)
        return self._obs, info

    def step(self, action):
        u = np.asarray(action, dtype=np.float64)
        t = min(self._t, self.cost.horizon - 1)
        self._t += 1
        c = self.cost.step_cost(t, self._obs, u)
        obs, _, _, _, info = self.env.step(u)
        if info.get("crashed"):
            return self._obs, float("nan"), False, False, info
        self._obs = self._parts(obs)
        return self._obs, -c, False, False, info


def make_fold_task(
    task: str,
    reference: ExpertReference,
    weights: OracleCostWeights,
    init_std: np.ndarray,
    garment: str = "tshirt",
    init: str = "hold",
    max_episode_steps: int | None = None,
) -> TrainingTask:
    """A `TrainingTask` for one fold with the oracle cost; ``init`` = hold (k = 0) or oracle (k_t = the
    simulated demonstrator's deltas).

    Raises ValueError for an ``init`` that is neither.
    """
    require_choice("init", init, INITS)
    T = reference.horizon
    cost = StateQuadraticCost(oracle_cost_model(reference, weights), STATE_KEYS)

    def make_env():
        return FoldPILQREnv(
            FoldEnv(
                task=task,
                garment=garment,
                pixels=False,
                oracle_state=True,
                max_episode_steps=max_episode_steps or T + 10,
            ),
            cost,
        )

    def initial():
        k = reference.actions if init == "oracle" else None
        return TVLG.initial(T, FOLD_STATE_DIM, ACTION_DIM, std=init_std, k=k)

    return TrainingTask(
        f"{task}_oracle",
        make_env,
        STATE_KEYS,
        T,
        cost,
        initial,
        success_key="is_success",
        record=fold_rollout_record(task, 1.0 / FoldEnvOptions().control_dt, garment=garment),
        state_names=state_names(),
        action_names=ACTION_NAMES,
    )
