"""The open-loop replay rule: at step t, the mean of the recorded actions at frame t (`lerobot-fold-replay`,
the replay reference of Table I)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_fold.utils.datasets import read_local_frames


def mean_actions_per_step(
    episode_index: np.ndarray, frame_index: np.ndarray, actions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean action (T x A) at each frame index over episodes, and how many episodes reach it (T,)."""
    if actions.ndim != 2 or len(actions) != len(frame_index) or len(actions) != len(episode_index):
        raise ValueError(
            f"actions {actions.shape}, frame_index {frame_index.shape} and episode_index "
            f"{episode_index.shape} must have one row per frame"
        )
    if not np.all(np.isfinite(actions)):
        raise ValueError("the dataset's actions contain NaN or inf: re-record or delete those episodes")
    horizon = int(frame_index.max()) + 1
    sums = np.zeros((horizon, actions.shape[1]))
    counts = np.zeros(horizon)
    np.add.at(sums, frame_index, actions)
    np.add.at(counts, frame_index, 1)
    return sums / np.maximum(counts, 1)[:, None], counts


def dataset_mean_actions(repo_id: str, root: str | Path | None) -> tuple[np.ndarray, np.ndarray, int]:
    """`mean_actions_per_step` over every episode of the local dataset at ``root`` (its frames only: the
    videos may be missing), and the number of episodes; its 7-D ``action`` feature is checked."""
    ds = read_local_frames(repo_id, root)
    features = ds.meta.features
    if "action" not in features or tuple(features["action"]["shape"]) != (7,):
        raise ValueError(
            f"dataset {repo_id} at {root} has no 7-D 'action' feature (features: {list(features)}); "
            "record it with --robot.type=ur5_sim or --robot.type=ur5"
        )
    table = ds.columns
    mean, counts = mean_actions_per_step(
        np.asarray(table["episode_index"]),
        np.asarray(table["frame_index"]),
        table["action"].astype(np.float64),
    )
    return mean, counts, ds.meta.total_episodes
