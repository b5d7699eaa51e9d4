"""Record scripted-expert folds in the simulated world as a LeRobot v3 dataset.

One episode per (seed, task): RGB video and metric depth of the chosen cameras, the 13-D state
(`lerobot_fold.geometry.layout.AGENT_POS_NAMES`, as the robot plugins record it),
the 7-D delta-pose action, and each camera's intrinsics (fx, fy, cx, cy in pixels) and extrinsics
(``T_base_cam``, calibrated to the robot's base: position + quaternion w-x-y-z, OpenCV camera frame) as
per-frame features, so every frame carries what a perception stage needs to back-project it. Each
episode is saved as soon as it ends: a recording interrupted later leaves the episodes before it on
disk, loadable.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.action import ACTION_DIM, ACTION_NAMES
from lerobot_fold.geometry.layout import AGENT_POS_DIM, AGENT_POS_NAMES, INTRINSICS_NAMES, POSE_NAMES
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.world import EMBODIMENTS, IMAGE_HEIGHT_RANGE, IMAGE_WIDTH_RANGE
from lerobot_fold.utils.scheduling import kept_scheduling
from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_in_range,
    require_non_negative,
)

DEPTH_MAX_M = 4.0  # depth frames are stored in millimetres (uint16); beyond this is clipped


def dataset_features(cameras: tuple[str, ...], width: int, height: int, depth: bool) -> dict:
    features = {
        "observation.state": {"dtype": "float32", "shape": (AGENT_POS_DIM,), "names": list(AGENT_POS_NAMES)},
        "action": {"dtype": "float32", "shape": (ACTION_DIM,), "names": list(ACTION_NAMES)},
    }
    for cam in cameras:
        features[f"observation.images.{cam}"] = {
            "dtype": "video",
            "shape": (height, width, 3),
            "names": ["height", "width", "channels"],
        }
        if depth:
            features[f"observation.depth.{cam}"] = {
                "dtype": "video",
                "shape": (height, width, 1),
                "names": ["height", "width", "channels"],
                "info": {"is_depth_map": True},
            }
        # named as lerobot-record names a robot's (`lerobot_fold.sim.record_hook.split_calibration`)
        features[f"observation.intrinsics.{cam}"] = {
            "dtype": "float32",
            "shape": (len(INTRINSICS_NAMES),),
            "names": [f"{cam}.{n}" for n in INTRINSICS_NAMES],
        }
        features[f"observation.extrinsics.{cam}"] = {
            "dtype": "float32",
            "shape": (len(POSE_NAMES),),
            "names": [f"{cam}.{n}" for n in POSE_NAMES],
        }
    return features


@dataclass
class RecordingSpec:
    """What to record. Seeds ``seed0 .. seed0 + episodes - 1``, one episode each."""

    repo_id: str
    root: Path
    task: str = "left_fold"
    garment: str = "tshirt"
    embodiment: str = "robot"
    episodes: int = 8
    seed0: int = 0
    cameras: tuple[str, ...] | None = None
    image_width: int = 320
    image_height: int = 240
    depth: bool = True

    def __post_init__(self):
        require_choice("RecordingSpec.task", self.task, TASKS)
        require_choice("RecordingSpec.garment", self.garment, GARMENTS)
        require_choice("RecordingSpec.embodiment", self.embodiment, EMBODIMENTS)
        require_at_least("RecordingSpec", 1, episodes=self.episodes)
        require_non_negative("RecordingSpec", seed0=self.seed0)
        require_in_range("RecordingSpec", "image_width", self.image_width, *IMAGE_WIDTH_RANGE)
        require_in_range("RecordingSpec", "image_height", self.image_height, *IMAGE_HEIGHT_RANGE)


def _frame(env: FoldEnv, obs: dict, action: np.ndarray, depth: bool) -> dict:
    w = env.world
    K = w.intrinsics()
    frame = {
        "observation.state": obs["agent_pos"].astype(np.float32),
        "action": action.astype(np.float32),
        "task": env.task_description,
    }
    for cam in env.cameras:
        frame[f"observation.images.{cam}"] = obs["pixels"][cam]
        if depth:
            mm = np.clip(obs["depth"][cam] * 1000.0, 0, DEPTH_MAX_M * 1000.0).astype(np.uint16)
            frame[f"observation.depth.{cam}"] = mm
        T = w.camera_in_base(cam)
        frame[f"observation.intrinsics.{cam}"] = np.array([K.fx, K.fy, K.cx, K.cy], np.float32)
        frame[f"observation.extrinsics.{cam}"] = np.concatenate([T.position, T.quat]).astype(np.float32)
    return frame


def record_expert_dataset(spec: RecordingSpec):
    """Record ``spec.episodes`` expert folds into a new dataset at ``spec.root`` (which must not exist)."""
    from lerobot.datasets import LeRobotDataset

    env = FoldEnv(
        task=spec.task,
        garment=spec.garment,
        embodiment=spec.embodiment,
        seed=spec.seed0,
        cameras=spec.cameras,
        image_width=spec.image_width,
        image_height=spec.image_height,
        depth=spec.depth,
    )
    ds = LeRobotDataset.create(
        spec.repo_id,
        fps=env.metadata["render_fps"],
        features=dataset_features(env.cameras, spec.image_width, spec.image_height, spec.depth),
        root=spec.root,
        robot_type="ur5_sim" if spec.embodiment == "robot" else "fold_demonstrator",
        use_videos=True,
    )
    try:
        for k in range(spec.episodes):
            seed = spec.seed0 + k
            obs, _ = env.reset(seed=seed)
            expert = FoldExpert(env)
            while True:
                action = expert.act()
                ds.add_frame(_frame(env, obs, action, spec.depth))
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated or expert.done():
                    break
            with kept_scheduling():  # SVT-AV1 leaves root on SCHED_FIFO
                ds.save_episode()
            logging.info(
                "episode %d (seed %d): success=%s, %d frames",
                k,
                seed,
                info["is_success"],
                ds.meta.total_frames,
            )
    finally:
        ds.finalize()
        env.close()
    return ds
