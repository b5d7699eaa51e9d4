"""The open-loop replay rule: at step t, the mean of the recorded actions at frame t (`lerobot-fold-replay`,
the replay reference of Table I)."""

from __future__ import annotations

import numpy as np


def mean_actions_per_step(episode_index: np.ndarray, frame_index: np.ndarray,
                          actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean action (T x A) at each frame index over episodes, and how many episodes reach it (T,)."""
    if actions.ndim != 2 or len(actions) != len(frame_index) or len(actions) != len(episode_index):
        raise ValueError(f"actions {actions.shape}, frame_index {frame_index.shape} and episode_index "
                         f"{episode_index.shape} must have one row per frame")
    if not np.all(np.isfinite(actions)):
        raise ValueError("the dataset's actions contain NaN or inf: re-record or delete those episodes")
    horizon = int(frame_index.max()) + 1
    sums = np.zeros((horizon, actions.shape[1]))
    counts = np.zeros(horizon)
    np.add.at(sums, frame_index, actions)
    np.add.at(counts, frame_index, 1)
    return sums / np.maximum(counts, 1)[:, None], counts
