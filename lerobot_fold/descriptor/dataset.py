"""The descriptor's views as a LeRobot dataset (hub layout): one episode per scene.

Features per frame: ``observation.images.wrist`` (RGB video), ``observation.depth.wrist`` (depth video,
LeRobot's 12-bit depth codec; read back in millimetres), ``observation.state`` (the UR5's joint
angles), ``observation.extrinsics.wrist`` (T_world_cam from forward kinematics: x y z qw qx qy qz,
metres), ``observation.intrinsics.wrist`` (fx fy cx cy, pixels), ``observation.board_pose`` (the
board frame in the world). The episode's task string names the scene.
"""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.descriptor.scenes import SceneSpec, TrajectoryConfig, render_scene
from lerobot_fold.perception.camera import CameraIntrinsics
from lerobot_fold.transforms import Pose

CAMERA = "wrist"


def features(width: int, height: int) -> dict:
    pose7 = ["x", "y", "z", "qw", "qx", "qy", "qz"]
    return {
        f"observation.images.{CAMERA}": {"dtype": "video", "shape": (height, width, 3),
                                         "names": ["height", "width", "channels"]},
        f"observation.depth.{CAMERA}": {"dtype": "video", "shape": (height, width, 1),
                                        "names": ["height", "width", "channels"], "info": {"is_depth_map": True}},
        "observation.state": {"dtype": "float32", "shape": (6,), "names": ["shoulder_pan", "shoulder_lift", "elbow",
                                                                          "wrist_1", "wrist_2", "wrist_3"]},
        f"observation.extrinsics.{CAMERA}": {"dtype": "float32", "shape": (7,), "names": pose7},
        f"observation.intrinsics.{CAMERA}": {"dtype": "float32", "shape": (4,), "names": ["fx", "fy", "cx", "cy"]},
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


def _render(args):
    spec, traj, width, height = args
    return spec, render_scene(spec, traj, width, height)


def write_dataset(specs: list[SceneSpec], root: str | Path, repo_id: str = "local/fold_descriptor_views",
                  trajectory: TrajectoryConfig = TrajectoryConfig(), width: int = 320, height: int = 240,
                  num_workers: int = 2):
    """Render every scene (in ``num_workers`` processes) and write them as one LeRobot dataset at ``root``."""
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset.create(repo_id, fps=10, features=features(width, height), root=root, robot_type="ur5_sim",
                               use_videos=True)
    jobs = [(s, trajectory, width, height) for s in specs]
    try:
        with ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            for spec, views in tqdm(pool.map(_render, jobs), total=len(jobs), desc="rendering descriptor scenes"):
                if len(views) < 2:
                    logging.warning("scene %s: only %d reachable views, skipped", spec.name, len(views))
                    continue
                for view in views:
                    K = CameraIntrinsics.from_fovy(width, height)
                    ds.add_frame({
                        f"observation.images.{CAMERA}": view.rgb,
                        f"observation.depth.{CAMERA}": view.depth[..., None].astype(np.float32),
                        "observation.state": view.q.astype(np.float32),
                        f"observation.extrinsics.{CAMERA}": np.concatenate([view.T_world_cam.position,
                                                                            view.T_world_cam.quat]).astype(np.float32),
                        f"observation.intrinsics.{CAMERA}": np.array([K.fx, K.fy, K.cx, K.cy], np.float32),
                        "observation.board_pose": np.concatenate([view.board_pose.position,
                                                                  view.board_pose.quat]).astype(np.float32),
                        "task": spec.name,
                    })
                ds.save_episode()
    finally:
        ds.finalize()
    return ds


def require_descriptor_features(dataset_features: dict, root: str | Path) -> None:
    """A ValueError naming what is missing where ``dataset_features`` lack a descriptor dataset's."""
    missing = [k for k in features(1, 1) if k not in dataset_features]
    if missing:
        raise ValueError(f"{root} is not a descriptor dataset: it lacks {missing}; write one with "
                         "`lerobot-fold-descriptor generate`")


def load_scenes(root: str | Path, repo_id: str = "local/fold_descriptor_views") -> list[SceneViews]:
    """Every episode of a descriptor dataset as `SceneViews` (decoded once into memory)."""
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    require_descriptor_features(ds.meta.features, root)
    h, w = ds.meta.features[f"observation.images.{CAMERA}"]["shape"][:2]
    scenes = []
    for ep in range(ds.meta.total_episodes):
        start = int(ds.meta.episodes["dataset_from_index"][ep])
        stop = int(ds.meta.episodes["dataset_to_index"][ep])
        rgb, depth, poses = [], [], []
        for i in range(start, stop):
            item = ds[i]
            rgb.append((item[f"observation.images.{CAMERA}"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8))
            depth.append(item[f"observation.depth.{CAMERA}"].numpy().reshape(h, w) / 1000.0)
            e = item[f"observation.extrinsics.{CAMERA}"].numpy().astype(float)
            poses.append(Pose(e[:3], e[3:]))
        k = item[f"observation.intrinsics.{CAMERA}"].numpy().astype(float)
        b = item["observation.board_pose"].numpy().astype(float)
        scenes.append(SceneViews(item["task"], np.stack(rgb), np.stack(depth).astype(np.float32), poses,
                                 Pose(b[:3], b[3:]), CameraIntrinsics(w, h, *k)))
    return scenes
