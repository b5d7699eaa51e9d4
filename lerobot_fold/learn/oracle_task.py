"""PILQR on a fold with the oracle cost on the video protocol: Table I's reference row of a cost read from
the simulator.

Everything but the cost is the graph costs' (`fold_imitation`): the robot's state from its own camera,
the demonstration video's timeline with its lead-in and lead-out, the initial controller and the action
frame, so the learned controller is an ``stg_pilqr`` policy that reads pixels like theirs and is scored
the same way. Only the training cost reads the simulator: the robot world's board-frame plate and the
free edge of the panel it folds (`FoldEnv.oracle_graph_state`) against the demonstrator's own world,
replayed from the video's seed (`demonstration_truth`), at the video frame each step imitates:

    l_t = ½ w_rel m_t Σ_j ‖(p − a_j) − (p^E_t − a^E_{j,t})‖² + ½ w_anchor Σ_j ‖a_j − a^E_{j,t}‖²
          + ½ w_rot m_t ‖q − q^E_t‖² + ½ w_action ‖u‖²

(`fold_task.oracle_cost_model`), with m_t the graph costs' plate mask (the lead-in costs no plate
term); on the lead-out the plate follows the graph costs' return to the start
(`DemoGraph.with_lead_out`: the protocol's own path, not something the video measured). The cost is
quadratic in the state: a rollout is costed by that quadratic at the simulator's state, the LQR step
models it by the same quadratic at the perceived state. It measures how far learning gets with a cost
free of perception error; its gap to refined STG mixes that error with the cost's shape (squared
distances here, Eq. (1)'s norms there).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lerobot_fold.geometry.layout import AGENT_POS_DIM, GRAPH_STATE, GRAPH_STATE_DIM, agent_pos_of
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.fold_task import ExpertReference, OracleCostWeights, oracle_cost_model
from lerobot_fold.learn.graph_task import imitation_task
from lerobot_fold.learn.imitation import FoldImitation, fold_imitation
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.trainer import TrainingTask
from lerobot_fold.sim.rollout import replay_demonstrator
from lerobot_fold.stg.encoder import in_hemisphere
from lerobot_fold.stg.state import STATE_KEYS, state_parts

# The replayed demonstrator's observation.state must match the recording's to this (metres and quaternion
# units; the recording stores float32): the same world, step for step.
REPLAY_TOLERANCE = 1e-4


def demonstration_truth(task: str, garment: str = "tshirt", seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The scripted demonstrator's fold in the world of ``seed``, replayed without rendering
    (`replay_demonstrator`): its board-frame graph state [N, 13] (`FoldEnv.oracle_graph_state`) and
    ``observation.state`` [N, 13] per frame."""
    frames, _ = replay_demonstrator(task, garment, seed, oracle_state=True)
    return frames["environment_state"], frames["agent_pos"]


def require_same_world(replayed: np.ndarray, recorded: np.ndarray, seed: int) -> None:
    """``ValueError`` unless the replay's ``observation.state`` [N, 13] is the recording's, frame for frame:
    the simulator's state is only the video's if the world and the demonstrator are the same."""
    if replayed.shape != recorded.shape:
        raise ValueError(
            f"the demonstrator replayed with seed {seed} makes {len(replayed)} frames, the "
            f"demonstration {len(recorded)}: the replay needs a demonstration the scripted "
            "demonstrator recorded, and its seed as --demo_seed"
        )
    err = float(np.abs(replayed - recorded).max()) if len(recorded) else 0.0
    if not err <= REPLAY_TOLERANCE:
        raise ValueError(
            f"the demonstrator replayed with seed {seed} leaves the demonstration's recorded "
            f"observation.state by up to {err:.2g} (tolerance {REPLAY_TOLERANCE}): it is not the "
            "world the video was recorded in; pass its seed as --demo_seed"
        )


def recorded_demonstration_truth(
    repo_id: str, root, episode: int, task: str, garment: str = "tshirt", seed: int = 0
) -> np.ndarray:
    """`demonstration_truth` of the world of ``seed``, checked against episode ``episode`` of the
    demonstration dataset at ``root`` (`require_same_world` on its ``observation.state``): the graph
    state [N, 13] of the video's own world, frame for frame."""
    from lerobot_fold.utils.datasets import read_local_frames

    frames = read_local_frames(repo_id, root, episodes=[episode], arg="--demo.root")
    if "observation.state" not in frames.columns:
        raise ValueError(
            f"the demonstration at {root} has no observation.state: the oracle cost checks the "
            "replayed world against it"
        )
    truth, agent = demonstration_truth(task, garment, seed)
    require_same_world(
        agent,
        agent_pos_of(
            frames.columns["observation.state"].astype(np.float64),
            frames.meta.features["observation.state"].get("names"),
        ),
        seed,
    )
    return truth


def oracle_reference(setup: FoldImitation, truth: np.ndarray) -> tuple[ExpertReference, np.ndarray]:
    """The demonstrator's state at each controller step of ``setup`` (the video frame it imitates; on
    the lead-out, the plate on the graph costs' return path), its quaternions in the setup's
    hemisphere, and the plate mask m [T] (the graph costs' ``measured``)."""
    frames = setup.video_frame
    if frames.max() >= len(truth):
        raise ValueError(
            f"the controller imitates video frame {frames.max()}, the replayed demonstration has {len(truth)}"
        )
    plate = truth[frames][:, GRAPH_STATE["plate_position"]]
    quat = truth[frames][:, GRAPH_STATE["plate_quat"]]
    back = setup.lead_out
    plate[back], quat[back] = setup.demo.ee[back], setup.demo.quat[back]
    quat = in_hemisphere(quat, setup.quat_reference)
    anchors = truth[frames][:, GRAPH_STATE["anchors"]]
    return ExpertReference(plate, quat, anchors, np.zeros((len(frames), 7))), setup.demo.measured.copy()


def simulator_state(agent_pos: np.ndarray, graph_state: np.ndarray, quat_reference) -> np.ndarray:
    """x [21] (`lerobot_fold.stg.state`) from the simulator: ``agent_pos`` [13] and the oracle graph state
    [13], its plate quaternion in ``quat_reference``'s hemisphere (as the perceived state has it)."""
    if agent_pos.shape != (AGENT_POS_DIM,) or graph_state.shape != (GRAPH_STATE_DIM,):
        raise ValueError(
            f"the simulator state needs agent_pos ({AGENT_POS_DIM},) and environment_state "
            f"({GRAPH_STATE_DIM},), got {agent_pos.shape} and {graph_state.shape}"
        )
    g = np.asarray(graph_state, np.float64).copy()
    q = GRAPH_STATE["plate_quat"]
    g[q] = in_hemisphere(g[q][None], quat_reference)[0]
    parts = state_parts(agent_pos, g)
    return np.concatenate([parts[k] for k in STATE_KEYS]).astype(np.float64)


class OracleVideoCost:
    """The oracle quadratic of one fold (`oracle_cost_model`, T steps) as a `StepCost` of the simulator's
    state before the action (the env's ``agent_pos`` and ``environment_state``, `FoldEnv` with
    ``oracle_state=True``), its plate quaternion in ``quat_reference``'s hemisphere; the LQR step's model
    is the quadratic itself, at the perceived state."""

    observation_keys = ("agent_pos", "environment_state")

    def __init__(self, quadratic: QuadraticCost, task: str, quat_reference=(1.0, 0.0, 0.0, 0.0)):
        self.quadratic, self.task, self.quat_reference = quadratic, task, tuple(quat_reference)

    @property
    def horizon(self) -> int:
        return self.quadratic.T

    def step_cost(self, t: int, observation, u: np.ndarray) -> float:
        x = simulator_state(
            np.asarray(observation["agent_pos"], np.float64),
            np.asarray(observation["environment_state"], np.float64),
            self.quat_reference,
        )
        return self.quadratic.step_cost(t, x, np.asarray(u, np.float64))

    def model(self, X: np.ndarray, U: np.ndarray, costs: np.ndarray) -> QuadraticCost:
        return self.quadratic


def make_oracle_video_task(
    demo: DemoGraph, truth: np.ndarray, weights: OracleCostWeights, init_std: np.ndarray, **imitation
) -> TrainingTask:
    """A `TrainingTask` for the demonstration's fold with the oracle cost on the video protocol: ``demo``
    is the video's graph (timeline, robot start, initial controller: `fold_imitation`, whose keyword
    arguments ``imitation`` are), ``truth`` [N, 13] the same video's world replayed
    (`demonstration_truth`), one row per video frame."""
    if len(truth) != len(demo):
        raise ValueError(
            f"the replayed demonstration has {len(truth)} frames and the video's graph {len(demo)}: "
            "replay the world the video was recorded in"
        )
    setup = fold_imitation(demo, init_std, **imitation)
    setup = replace(setup, options=replace(setup.options, oracle_state=True))
    reference, plate_mask = oracle_reference(setup, truth)
    loss = OracleVideoCost(
        oracle_cost_model(reference, weights, plate_mask=plate_mask), demo.task, setup.quat_reference
    )
    return imitation_task(setup, f"{demo.task}_oracle_video{setup.name_suffix}", loss)
