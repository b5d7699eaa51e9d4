"""PILQR on a fold with the paper's cost, Eq. (1) between the demonstration's graph and the robot's.

The demonstration is an STG-encoded LeRobot dataset (`lerobot-fold-encode` of a demonstrator's video:
the graph from its pixels, the plate from its ArUco cube, `DemoGraph`); the robot's graph comes from
its own camera and kinematics, frame by frame (`RobotGraphObservation`); the loss is `GraphCost`, on
the timeline, env and initial controller of `fold_imitation`. `imitation_task` makes the
`TrainingTask` of any cost on that protocol (the TCN and oracle-video costs use it too).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from torchrl.envs import ExcludeTransform, Transform

from lerobot_fold.geometry.action import ACTION_NAMES
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.graph_cost import GRAPH_COSTS, GraphCost, GraphCostWeights
from lerobot_fold.learn.imitation import FoldImitation, fold_imitation
from lerobot_fold.learn.robot_graph import rollout_transforms
from lerobot_fold.learn.rollout_env import TrainingRollout, fold_rollout_record
from lerobot_fold.pilqr.cost import StepCost
from lerobot_fold.pilqr.trainer import TrainingTask
from lerobot_fold.stg.sources import BOARD_IDS
from lerobot_fold.stg.state import STATE_KEYS, state_names
from lerobot_fold.utils.validation import require_choice


def imitation_task(
    setup: FoldImitation, name: str, cost: StepCost, observations: Callable[[], list[Transform]] | None = None
) -> TrainingTask:
    """A `TrainingTask` on ``setup``'s env with the state from the robot's camera and the reward of
    ``cost`` (`rollout_transforms`); ``observations()``: the further observation transforms the cost
    reads (e.g. the TCN's embedding of the camera frame)."""
    camera = setup.camera

    def make_env():
        return TrainingRollout(setup.env())

    def transforms():  # encoded: no depth in the rollouts (the trainer drops the RGB unless it records it)
        extra = observations() if observations else []
        return [
            *rollout_transforms(
                cost, setup.demo.task, camera, setup.fps, setup.quat_reference, setup.action_frame, extra
            ),
            ExcludeTransform(f"depth.{camera}"),
        ]

    board_names = tuple(f"{b}.{axis}" for b in BOARD_IDS for axis in "xyz")
    record = fold_rollout_record(
        setup.demo.task,
        setup.fps,
        camera,
        {
            "observation.stg.plate_position": ("stg_ee", ("x", "y", "z")),
            "observation.stg.plate_quat": ("stg_quat", ("qw", "qx", "qy", "qz")),
            "observation.stg.board": ("stg_board", board_names),
        },
        garment=setup.options.garment,
    )
    return TrainingTask(
        name,
        make_env,
        STATE_KEYS,
        setup.horizon,
        cost,
        setup.initial,
        success_key="is_success",
        transforms=transforms,
        record=record,
        state_names=state_names(),
        action_names=ACTION_NAMES,
        bench=setup.make_env is not None,
    )


def make_graph_task(
    demo: DemoGraph, cost: str, weights: GraphCostWeights, init_std: np.ndarray, **imitation
) -> TrainingTask:
    """A `TrainingTask` for the demonstration's fold with the graph cost (``graph``: refined Eq. (1);
    ``stg``: pure STG) on the robot's own camera, on `fold_imitation`'s horizon, env, initial
    controller and action frame (its keyword arguments are ``imitation``)."""
    require_choice("cost", cost, GRAPH_COSTS)
    setup = fold_imitation(demo, init_std, **imitation)
    loss = GraphCost(setup.demo, weights, use_flags=cost == "graph")
    return imitation_task(setup, f"{demo.task}_{cost}{setup.name_suffix}", loss)
