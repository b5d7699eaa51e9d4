"""One camera's stream in a policy's observation batch, from either layout it arrives in.

- The fold env (`lerobot-eval`) and our encoded datasets: ``observation.images.<cam>``,
  ``observation.depth.<cam>`` (metres), ``observation.intrinsics.<cam>`` and
  ``observation.extrinsics.<cam>``; ``observation.state`` is the 13 proprioceptive entries.
- A fold robot under `lerobot-rollout` (`ur5`, `ur5_sim`), which passes a policy a robot's camera
  frames and its ``.pos``/``.vel`` floats only: ``observation.images.<cam>``,
  ``observation.images.<cam>_depth`` (uint16 millimetres) and ``observation.state`` holding the
  proprioception, then the calibration of each calibrated camera (`robot_state_names`); the policy's
  camera is the only one, or the first.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_fold.geometry.camera import MM_PER_M
from lerobot_fold.geometry.layout import AGENT_POS_DIM, CALIBRATION_DIM, INTRINSICS_NAMES
from lerobot_policy_stg_pilqr.keys import camera_keys


@dataclass
class CameraStream:
    """Batched tensors: rgb [B, 3, H, W] (float in [0, 1] or uint8), depth [B, H, W] metres, state
    [B, 13], intrinsics [B, 4] (fx, fy, cx, cy), extrinsics [B, 7] (T_base_cam)."""

    rgb: torch.Tensor
    depth: torch.Tensor
    state: torch.Tensor
    intrinsics: torch.Tensor
    extrinsics: torch.Tensor


def robot_depth_key(camera: str) -> str:
    return f"{camera_keys(camera)['rgb']}_depth"


def missing_stream_keys(observation: dict, camera: str) -> list[str]:
    """The keys ``camera``'s stream lacks in ``observation`` (empty: `camera_stream` can read it)."""
    keys = camera_keys(camera)
    missing = [k for k in (keys["rgb"], OBS_STATE) if k not in observation]
    if keys["depth"] not in observation and robot_depth_key(camera) not in observation:
        missing.append(f"{keys['depth']} (or {robot_depth_key(camera)})")
    has_flat = keys["intrinsics"] in observation and keys["extrinsics"] in observation
    state = observation.get(OBS_STATE)
    in_state = state is not None and state.shape[-1] >= AGENT_POS_DIM + CALIBRATION_DIM
    if not (has_flat or in_state):
        missing.append(
            f"{keys['intrinsics']} + {keys['extrinsics']} (or the camera's calibration in "
            f"{OBS_STATE}, {AGENT_POS_DIM + CALIBRATION_DIM} entries or more)"
        )
    return missing


def camera_stream(observation: dict, camera: str) -> CameraStream:
    """``camera``'s stream of a batch in either layout (call `missing_stream_keys` first)."""
    keys = camera_keys(camera)
    rgb = observation[keys["rgb"]]
    batch, height, width = rgb.shape[0], rgb.shape[-2], rgb.shape[-1]
    if keys["depth"] in observation:
        depth = observation[keys["depth"]].float()
    else:  # a robot's depth camera: uint16 millimetres (LeRobot's depth convention)
        depth = observation[robot_depth_key(camera)].float() / MM_PER_M
    depth = depth.reshape(batch, height, width)
    state = observation[OBS_STATE]
    if keys["intrinsics"] in observation and keys["extrinsics"] in observation:
        intrinsics, extrinsics = observation[keys["intrinsics"]], observation[keys["extrinsics"]]
    else:
        calibration = state[..., AGENT_POS_DIM : AGENT_POS_DIM + CALIBRATION_DIM]
        n = len(INTRINSICS_NAMES)
        intrinsics, extrinsics = calibration[..., :n], calibration[..., n:]
    return CameraStream(rgb, depth, state[..., :AGENT_POS_DIM], intrinsics, extrinsics)
