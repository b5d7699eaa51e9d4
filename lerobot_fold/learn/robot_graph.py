"""The TorchRL transforms of a fold's training rollouts: the robot's graph, the reward, the action frame.

A training env is a `FoldEnv` (``flat_keys=True``) under TorchRL's `GymWrapper`, then, in order:
`RobotGraphObservation` (the state from the robot's camera and kinematics, by the same `StgEncoder` as
the ``stg_encoder`` policy step), any cost-specific observation (`TcnEmbedding`), `StepCostReward` (the
reward −l_t of the task's `StepCost`) and, for a board-frame controller, `BoardFrameAction`.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import Transform

from lerobot_fold.geometry.action import board_to_base_maps
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.learn.demo_graph import N_BOARD
from lerobot_fold.pilqr.cost import StepCost
from lerobot_fold.stg.encoder import STG_PREFIX, StgEncoder, StgEncoderConfig
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.stg.state import STATE_KEYS, STATE_SIZES, state_slices

# The robot's graph besides the state entries, for the costs and the rollouts dataset.
GRAPH_SIZES = {"stg_ee": 3, "stg_quat": 4, "stg_board": 3 * N_BOARD}


def camera_keys(camera: str) -> dict:
    """Where a `FoldEnv` with ``flat_keys=True`` puts ``camera``'s stream, under TorchRL's `GymWrapper`."""
    return {
        "rgb": ("pixels", camera),
        "depth": f"depth.{camera}",
        "intrinsics": f"intrinsics.{camera}",
        "extrinsics": f"extrinsics.{camera}",
    }


def crashed(next_tensordict: TensorDictBase) -> bool:
    """Whether the env's step failed: `TrainingRollout` gives a crashed rollout NaN rewards."""
    return not torch.isfinite(next_tensordict["reward"]).all()


class RobotGraphObservation(Transform):
    """The robot's graph of fold ``task`` from its camera and kinematics: the PILQR state entries
    (`STATE_KEYS`), ``stg_ee`` [3], ``stg_quat`` [4] and ``stg_board`` [48].

    Reads ``("pixels", camera)``, ``depth.<camera>``, ``agent_pos``, and at a reset
    ``intrinsics.<camera>`` and ``extrinsics.<camera>``. The robot's own refined-flow flags are not
    computed: Eq. (1) takes the demonstration's. After a crashed step the last graph is repeated, as the
    env repeats its last observation. One env, unbatched.
    """

    def __init__(
        self,
        task: str,
        camera: str = "workspace",
        fps: float = 10.0,
        n_cloth: int = 16,
        quat_reference=(1.0, 0.0, 0.0, 0.0),
    ):
        self.keys = camera_keys(camera)
        super().__init__(
            in_keys=[self.keys["rgb"], self.keys["depth"], "agent_pos"], out_keys=[*STATE_KEYS, *GRAPH_SIZES]
        )
        self.task, self.fps, self.n_cloth = task, fps, n_cloth
        self.quat_reference = tuple(quat_reference)
        self.encoder: StgEncoder | None = None

    @property
    def board_pose(self) -> Pose:
        """T_base_board, the board the camera perceived at the last reset."""
        if self.encoder is None:
            raise RuntimeError("a board-frame action before any reset: no board has been perceived yet")
        return self.encoder.board_pose

    def _encode(self, td: TensorDictBase) -> TensorDictBase:
        if self.encoder is None:
            rgb = td[self.keys["rgb"]]
            config = StgEncoderConfig(
                graph=GraphSourceConfig(task=self.task, n_cloth=self.n_cloth, edge_flags=False),
                ee_source="kinematics",
                quat_reference=self.quat_reference,
            )
            self.encoder = StgEncoder.from_calibration(
                td[self.keys["intrinsics"]].double().numpy(),
                td[self.keys["extrinsics"]].double().numpy(),
                rgb.shape[-2],
                rgb.shape[-3],
                config,
                self.fps,
            )
        depth = td[self.keys["depth"]].numpy()
        (frame,) = self.encoder.update(
            td[self.keys["rgb"]].numpy(), depth.reshape(depth.shape[:2]), td["agent_pos"].double().numpy()
        )
        x = frame[f"{STG_PREFIX}.state"]
        for key, part in state_slices().items():
            td.set(key, torch.as_tensor(x[part]))
        td.set("stg_ee", torch.as_tensor(frame[f"{STG_PREFIX}.ee"][:3]))
        td.set("stg_quat", torch.as_tensor(frame[f"{STG_PREFIX}.ee"][3:]))
        td.set("stg_board", torch.as_tensor(frame[f"{STG_PREFIX}.board"]))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self.encoder = None
        return self._encode(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if not crashed(next_tensordict):
            return self._encode(next_tensordict)
        for key in self.out_keys:
            next_tensordict.set(key, tensordict[key].clone())
        return next_tensordict

    def transform_observation_spec(self, observation_spec):
        for key, size in {**STATE_SIZES, **GRAPH_SIZES}.items():
            observation_spec[key] = Unbounded(
                shape=(size,), dtype=torch.float32, device=observation_spec.device
            )
        return observation_spec


class StepCostReward(Transform):
    """The reward −l_t of ``cost`` (a `StepCost`): the loss of the observation before the action (the
    state x_t, as PILQR pairs them) and the action u_t, at t = ``frame_index`` (the last step's cost
    past the horizon). A NaN reward from the env (a crashed rollout) stays NaN.

    With a board-frame controller the action costed is the controller's: ‖u‖ is the same in either
    frame (`frame_to_base` is orthogonal).
    """

    def __init__(self, cost: StepCost):
        super().__init__()
        self.cost = cost

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward = next_tensordict["reward"]
        if crashed(next_tensordict):
            return next_tensordict.set("reward", torch.full_like(reward, float("nan")))
        t = min(int(tensordict["frame_index"].reshape(-1)[0]), self.cost.horizon - 1)
        observation = {key: tensordict[key].double().numpy() for key in self.cost.observation_keys}
        c = self.cost.step_cost(t, observation, tensordict["action"].double().numpy())
        return next_tensordict.set("reward", torch.full_like(reward, -c))


class BoardFrameAction(Transform):
    """A board-frame controller's action (a delta pose in the board ``graph`` perceived at the reset)
    sent to the env as the same motion in the base frame (`board_to_base_maps`, at the plate's current
    quaternion); the rollout keeps the controller's action."""

    def __init__(self, graph: RobotGraphObservation):
        super().__init__()
        self.graph = graph

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        M = board_to_base_maps([self.graph.board_pose], tensordict["agent_pos"].double().numpy()[None])[0]
        action = tensordict["action"]
        return tensordict.set("action", torch.as_tensor(M @ action.double().numpy(), dtype=action.dtype))


def rollout_transforms(
    cost: StepCost,
    task: str,
    camera: str,
    fps: float,
    quat_reference,
    action_frame: str = "base",
    observations=(),
) -> list[Transform]:
    """The transforms of one training env, in order: the robot's graph, ``observations`` (more
    observation transforms a cost reads, e.g. `TcnEmbedding`), the reward of ``cost`` and, with
    ``action_frame="board"``, the board-frame action."""
    graph = RobotGraphObservation(task, camera=camera, fps=fps, quat_reference=quat_reference)
    frame = [BoardFrameAction(graph)] if action_frame == "board" else []
    return [graph, *observations, StepCostReward(cost), *frame]
