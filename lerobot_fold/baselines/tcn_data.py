"""Frames for the TCN: multi-view episodes from LeRobot datasets (every episode's frames of two or
more synchronised cameras, resized, as [T, V, 3, H, W] uint8), and one camera image as the network
takes it (`tcn_frame`)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from tqdm.auto import tqdm

from lerobot_fold.utils.datasets import open_local_dataset

# The file `lerobot-fold-tcn record` writes into its root once both datasets are complete.
RECORDED = "recorded.json"


def tcn_frame(rgb: np.ndarray, height: int, width: int) -> np.ndarray:
    """An RGB image [H, W, 3] uint8 as the TCN's input [3, height, width] uint8 (area-resized: the
    same path for the training episodes, the demonstration video and the robot's camera)."""
    return cv2.resize(np.ascontiguousarray(rgb), (width, height), interpolation=cv2.INTER_AREA).transpose(
        2, 0, 1
    )


def multiview_episodes(
    repo_id: str,
    root: str | Path,
    cameras: tuple[str, ...],
    height: int,
    width: int,
    progress: bool = True,
    episodes: list[int] | None = None,
) -> list[np.ndarray]:
    """Each episode of the dataset at ``root`` (or those listed in ``episodes``) as [T, len(cameras), 3,
    height, width] uint8 (one camera gives single-view episodes, for embedding a video). Raises
    ValueError naming a camera or an episode the dataset lacks."""
    ds = open_local_dataset(repo_id, root)
    total = ds.meta.total_episodes
    wanted = list(range(total)) if episodes is None else list(episodes)
    if any(not 0 <= ep < total for ep in wanted):
        raise ValueError(f"{root} has {total} episode(s), not {wanted}")
    keys = [f"observation.images.{c}" for c in cameras]
    missing = [k for k in keys if k not in ds.meta.features]
    if missing:
        have = sorted(k for k in ds.meta.features if k.startswith("observation.images."))
        raise ValueError(
            f"{root} has no {missing} (its cameras: {have}): record the TCN's episodes with "
            "both viewpoints (lerobot-fold-tcn record)"
        )
    out = []
    for ep in tqdm(wanted, desc=f"frames of {Path(root).name}", disable=not progress):
        start, stop = (
            int(ds.meta.episodes["dataset_from_index"][ep]),
            int(ds.meta.episodes["dataset_to_index"][ep]),
        )
        frames = np.zeros((stop - start, len(keys), 3, height, width), np.uint8)
        for i in range(start, stop):
            item = ds[i]
            for v, key in enumerate(keys):
                rgb = (item[key].permute(1, 2, 0).numpy() * 255).round().clip(0, 255).astype(np.uint8)
                frames[i - start, v] = tcn_frame(rgb, height, width)
        out.append(frames)
    return out
