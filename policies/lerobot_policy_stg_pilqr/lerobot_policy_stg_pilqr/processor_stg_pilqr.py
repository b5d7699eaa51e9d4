"""Processors of stg_pilqr: the 21-D PILQR state, from the camera (``stg_encoder``) or the oracle ablation.

- ``stg_encoder`` (graph source ``perception``): the robot's own RGB-D camera and calibration, and its
  kinematics, through `lerobot_fold.stg.encoder.StgEncoder` (the code path of `lerobot-fold-encode`)
  into ``observation.stg.*`` and ``observation.pilqr_state``. A batch that already holds
  ``observation.stg.state`` (an encoded dataset) is not encoded again: its state is copied.
- ``stg_pilqr_state`` (graph source ``oracle``): the state from ``observation.environment_state``.

The state s_t of the paper's Sec. III-C (`lerobot_fold.stg.state`).
"""

import logging
from dataclasses import dataclass, field

import numpy as np
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ObservationProcessorStep,
    ProcessorStepRegistry,
    TransitionKey,
    make_default_policy_processor_steps,
)
from lerobot.processor.factory import make_policy_processor_pipelines
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

from lerobot_fold.geometry.layout import AGENT_POS_DIM
from lerobot_fold.stg.dataset_transform import fold_named, garment_named
from lerobot_fold.stg.encoder import STG_PREFIX, StgEncoder, StgEncoderConfig, stg_features
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.stg.state import FOLD_STATE_DIM, assemble_state
from lerobot_policy_stg_pilqr.camera_stream import CameraStream, camera_stream, missing_stream_keys
from lerobot_policy_stg_pilqr.keys import BOARD_POSE, FRAME_INDEX, PILQR_STATE, camera_keys

logger = logging.getLogger(__name__)


@ProcessorStepRegistry.register("stg_pilqr_state")
@dataclass
class PilqrStateProcessorStep(ObservationProcessorStep):
    """Adds ``observation.pilqr_state`` [B, 21]: plate position, joints, anchors, distances, plate
    quaternion."""

    def observation(self, observation: dict) -> dict:
        missing = [k for k in (OBS_STATE, OBS_ENV_STATE) if k not in observation]
        if missing:
            raise KeyError(
                f"stg_pilqr needs {missing} in the observation (got {sorted(observation)}): run "
                "the fold env with --env.graph_state=oracle so it sends environment_state"
            )
        observation = dict(observation)
        # the proprioception (the env's and the robots' state go on with the camera's calibration)
        observation[PILQR_STATE] = assemble_state(
            observation[OBS_STATE][..., :AGENT_POS_DIM], observation[OBS_ENV_STATE]
        )
        return observation

    def transform_features(self, features: dict) -> dict:
        features[PipelineFeatureType.OBSERVATION][PILQR_STATE] = PolicyFeature(
            type=FeatureType.STATE, shape=(FOLD_STATE_DIM,)
        )
        return features


@ProcessorStepRegistry.register("stg_encoder")
@dataclass
class StgEncoderProcessorStep(ObservationProcessorStep):
    """The spatio-temporal graph of the robot's camera, online: adds ``observation.stg.*`` (with
    ``observation.stg.board_pose``, the board perceived at the episode's first frame) and
    ``observation.pilqr_state`` to every observation.

    One `StgEncoder` per batch entry, started anew where ``observation.frame_index`` is 0 (the fold
    env sends it; ``reset()`` also restarts them, for a robot's episode loop). The plate comes from
    the arm's kinematics (``observation.state``); the board, cloth and flags from the pixels.

    Args: camera: whose stream; task: the fold (its anchor edge); n_cloth: cloth vertices; fps: the
    stream's rate; quat_reference: the plate quaternion's hemisphere (the policy's, as trained);
    edge_flags: compute the flags from the refined flow (False: skip the flow, the flags then hold the
    anchor edge alone; the stg_pilqr policy's own step, which reads the state and no flag); garment:
    the one the policy learned, image_size: (H, W) of the frames it learned from (None: not recorded;
    an episode of another garment, or frames of another size, are named in a warning, once). (A
    marker-only video, a demonstrator's, is encoded offline by lerobot-fold-encode: its first frames
    wait for the marker's first sighting.)
    """

    camera: str = "workspace"
    task: str = "left_fold"
    n_cloth: int = 16
    fps: float = 10.0
    quat_reference: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    edge_flags: bool = True
    garment: str | None = None
    image_size: tuple[int, ...] | None = None
    _encoders: dict = field(default_factory=dict, init=False, repr=False)
    _named: set = field(default_factory=set, init=False, repr=False)

    def __post_init__(self):
        self._config = StgEncoderConfig(
            graph=GraphSourceConfig(task=self.task, n_cloth=self.n_cloth, edge_flags=self.edge_flags),
            ee_source="kinematics",
            quat_reference=tuple(self.quat_reference),
        )

    def get_config(self) -> dict:
        return {
            "camera": self.camera,
            "task": self.task,
            "n_cloth": self.n_cloth,
            "fps": self.fps,
            "quat_reference": list(self._config.quat_reference),
            "edge_flags": self.edge_flags,
            "garment": self.garment,
            "image_size": None if self.image_size is None else list(self.image_size),
        }

    def reset(self) -> None:
        self._encoders = {}

    def require_own_fold(self) -> None:
        """ValueError if the transition's task string (``lerobot-eval``'s env task, a dataset's or
        ``lerobot-rollout``'s ``--task``) names another fold than the one this policy learned; a
        warning (once) if it names another garment."""
        transition = getattr(self, "_current_transition", None) or {}  # None: called outside a pipeline
        data = transition.get(TransitionKey.COMPLEMENTARY_DATA) or {}
        tasks = data.get("task")
        for text in [tasks] if isinstance(tasks, str) else list(tasks or []):
            said = fold_named(str(text))
            if said is not None and said != self.task:
                raise ValueError(
                    f"this stg_pilqr policy learned the {self.task} (its stg_encoder step's task), but the "
                    f"episode asks for the {said} ({text!r}): run the policy of the {said}, or set the "
                    f"env's or robot's task to {self.task}"
                )
            garment = garment_named(str(text))
            if self.garment is not None and garment is not None and garment != self.garment:
                self._name_once(
                    "garment",
                    f"this stg_pilqr policy learned the {self.task} of the {self.garment}; the episode "
                    f"folds the {garment} ({text!r}), a garment it never saw (a generalisation test; "
                    f"for the {garment} itself, train on a demonstration of it)",
                )

    def _check_image_size(self, size: tuple[int, int]) -> None:
        if self.image_size is not None and tuple(size) != tuple(self.image_size):
            h, w = self.image_size
            self._name_once(
                "image_size",
                f"this stg_pilqr policy learned from {h} x {w} frames of the {self.camera!r} camera; it "
                f"gets {size[0]} x {size[1]}: the graph is rescaled with the intrinsics, but perception's "
                f"pixel thresholds (the board tracker's, the refined flow's) are those of {h} x {w}; "
                f"set the camera to {w} x {h} for the conditions it learned in",
            )

    def _name_once(self, kind: str, message: str) -> None:
        if kind not in self._named:
            self._named.add(kind)
            logger.warning(message)

    def observation(self, observation: dict) -> dict:
        self.require_own_fold()
        if f"{STG_PREFIX}.state" in observation:  # already encoded (a dataset written by lerobot-fold-encode)
            observation = dict(observation)
            observation[PILQR_STATE] = observation[f"{STG_PREFIX}.state"]
            return observation
        missing = missing_stream_keys(observation, self.camera)
        if missing:
            raise KeyError(
                f"stg_encoder needs {missing} in the observation (got {sorted(observation)}): the "
                f"camera {self.camera!r} with depth and calibration (--env.type=fold sends them, and a "
                "fold robot with its camera calibrated), or a dataset encoded by lerobot-fold-encode"
            )
        stream = camera_stream(observation, self.camera)
        self._check_image_size(tuple(stream.rgb.shape[-2:]))
        device, batch = stream.rgb.device, stream.rgb.shape[0]
        frame_index = observation.get(FRAME_INDEX)
        out: dict[str, list[np.ndarray]] = {}
        for b in range(batch):
            if b not in self._encoders or (
                frame_index is not None and int(frame_index[b].reshape(-1)[0]) == 0
            ):
                self._encoders[b] = self._new_encoder(stream, b)
            image = stream.rgb[b].permute(1, 2, 0).cpu().numpy()
            image = (image * 255).round().clip(0, 255).astype(np.uint8) if image.dtype != np.uint8 else image
            depth = stream.depth[b].cpu().numpy().astype(np.float32)
            (frame,) = self._encoders[b].update(image, depth, stream.state[b].cpu().numpy())
            for key, value in frame.items():
                out.setdefault(key, []).append(value)
            board = self._encoders[b].board_pose
            out.setdefault(BOARD_POSE, []).append(
                np.concatenate([board.position, board.quat]).astype(np.float32)
            )
        observation = dict(observation)
        observation[OBS_STATE] = stream.state  # the proprioception, without a robot's calibration
        for key, value in out.items():
            observation[key] = torch.as_tensor(np.stack(value), device=device)
        observation[PILQR_STATE] = observation[f"{STG_PREFIX}.state"]
        return observation

    def _new_encoder(self, stream: CameraStream, b: int) -> StgEncoder:
        height, width = stream.rgb.shape[-2:]
        return StgEncoder.from_calibration(
            stream.intrinsics[b].double().cpu().numpy(),
            stream.extrinsics[b].double().cpu().numpy(),
            width,
            height,
            self._config,
            self.fps,
        )

    def transform_features(self, features: dict) -> dict:
        obs = features[PipelineFeatureType.OBSERVATION]
        for key, info in stg_features(self.n_cloth).items():
            obs[key] = PolicyFeature(type=FeatureType.STATE, shape=info["shape"])
        obs[PILQR_STATE] = PolicyFeature(type=FeatureType.STATE, shape=(FOLD_STATE_DIM,))
        obs[BOARD_POSE] = PolicyFeature(type=FeatureType.STATE, shape=(7,))
        return features


def make_stg_pilqr_pre_post_processors(config, dataset_stats=None):
    s = make_default_policy_processor_steps(config, dataset_stats, normalizer_device=config.device)
    if config.graph_source == "oracle":
        state = PilqrStateProcessorStep()
    else:
        # the policy reads the state alone: its encoder skips the refined flow's flags
        rgb = config.input_features.get(camera_keys(config.camera)["rgb"])
        state = StgEncoderProcessorStep(
            camera=config.camera,
            task=config.task,
            quat_reference=tuple(config.quat_reference),
            edge_flags=False,
            garment=config.garment,
            image_size=None if rgb is None else tuple(rgb.shape[-2:]),
        )
    return make_policy_processor_pipelines(
        input_steps=[s.rename_observations, s.add_batch_dim, s.to_device, s.normalize, state],
        output_steps=[s.unnormalize, s.to_cpu],
    )
