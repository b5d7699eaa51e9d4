"""The descriptor's views as a LeRobot dataset (hub layout): one episode per scene.

Features per frame: ``observation.images.wrist`` (RGB video), ``observation.depth.wrist`` (depth video,
LeRobot's 12-bit depth codec; read back in millimetres), ``observation.state`` (the UR5's joint
angles), ``observation.extrinsics.wrist`` (T_world_cam from forward kinematics: x y z qw qx qy qz,
metres), ``observation.intrinsics.wrist`` (fx fy cx cy, pixels), ``observation.board_pose`` (the
board frame in the world). The episode's task string names the scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.layout import INTRINSICS_NAMES, POSE_NAMES
from lerobot_fold.geometry.transforms import Pose

CAMERA = "wrist"


def features(width: int, height: int) -> dict:
    pose7 = list(POSE_NAMES)
    return {
        f"observation.images.{CAMERA}": {
            "dtype": "video",
            "shape": (height, width, 3),
            "names": ["height", "width", "channels"],
        },
        f"observation.depth.{CAMERA}": {
            "dtype": "video",
            "shape": (height, width, 1),
            "names": ["height", "width", "channels"],
            "info": {"is_depth_map": True},
        },
        "observation.state": {
            "dtype": "float32",
            "shape": (6,),
            "names": ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"],
        },
        f"observation.extrinsics.{CAMERA}": {"dtype": "float32", "shape": (7,), "names": pose7},
        f"observation.intrinsics.{CAMERA}": {
            "dtype": "float32",
            "shape": (4,),
            "names": list(INTRINSICS_NAMES),
        },
        "observation.board_pose": {"dtype": "float32", "shape": (7,), "names": pose7},
    }


@dataclass
class SceneViews:
    """One scene's frames in memory: rgb (N x H x W x 3 uint8), depth (N x H x W float32, m), poses."""

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    T_world_cam: list[Pose]
    board_pose: Pose
    K: CameraIntrinsics


def require_descriptor_features(dataset_features: dict, root: str | Path) -> None:
    """A ValueError naming what is missing where ``dataset_features`` lack a descriptor dataset's."""
    missing = [k for k in features(1, 1) if k not in dataset_features]
    if missing:
        raise ValueError(
            f"{root} is not a descriptor dataset: it lacks {missing}; write one with "
            "`lerobot-fold-descriptor generate`"
        )


def load_scenes(root: str | Path, repo_id: str = "local/fold_descriptor_views") -> list[SceneViews]:
    """Every episode of a descriptor dataset as `SceneViews` (decoded once into memory)."""
    from lerobot_fold.utils.datasets import open_local_dataset

    ds = open_local_dataset(repo_id, root, arg="--root")
    require_descriptor_features(ds.meta.features, root)
    h, w = ds.meta.features[f"observation.images.{CAMERA}"]["shape"][:2]
    scenes = []
    for ep in range(ds.meta.total_episodes):
        start = int(ds.meta.episodes["dataset_from_index"][ep])
        stop = int(ds.meta.episodes["dataset_to_index"][ep])
        rgb, depth, poses = [], [], []
        for i in range(start, stop):
            item = ds[i]
            rgb.append(
                (item[f"observation.images.{CAMERA}"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
            )
            depth.append(item[f"observation.depth.{CAMERA}"].numpy().reshape(h, w) / 1000.0)
            e = item[f"observation.extrinsics.{CAMERA}"].numpy().astype(float)
            poses.append(Pose(e[:3], e[3:]))
        k = item[f"observation.intrinsics.{CAMERA}"].numpy().astype(float)
        b = item["observation.board_pose"].numpy().astype(float)
        scenes.append(
            SceneViews(
                item["task"],
                np.stack(rgb),
                np.stack(depth).astype(np.float32),
                poses,
                Pose(b[:3], b[3:]),
                CameraIntrinsics(w, h, *k),
            )
        )
    return scenes
