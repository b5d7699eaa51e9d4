"""A recorded bench run's score from its pixels: the clothing-state classifier on each episode's last frame.

What a real bench has after `lerobot-rollout --strategy.type=episodic`: a LeRobot dataset of the
robot's RGB-D frames with its camera's calibration and joints. Per episode the board is found in its
first frame (the STG encoder's board tracking, as the policy found it), the garment is masked in its
last frame (`garment_mask`), warped into the board's frame and judged by the shipped clothing-state
classifier (the paper's Sec. III-A-3). The sub-processes before it (approaching, lifting, rotating,
pushing) are the bench operator's to note; `ur5_sim` logs the simulator's own verdict beside a
recording (`lerobot_fold.evaluation.sim_verdicts`), which `lerobot-fold-score` sets alongside.

Not yet a score to report by: on the shipped left-fold policy's 8 `ur5_sim` episodes (seeds
1000-1007, all eight folds the simulator's success) it accepted none (docs/experiments/bench_runs.md);
the simulator's judge photographs the garment with the panels drawn flat and asks on every step,
this one reads the recorded last frame as it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.classify.board_frame import BoardView, mask_in_board_frame
from lerobot_fold.classify.classifier import ClothingStateClassifier
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.stg.dataset_transform import episode_tasks, find_stream
from lerobot_fold.stg.encoder import StgEncoder, StgEncoderConfig
from lerobot_fold.stg.sources import GraphSourceConfig
from lerobot_fold.utils.datasets import open_local_dataset


@dataclass(frozen=True)
class EpisodeScore:
    episode: int
    task: str
    frames: int
    garment_pixels: int  # of the last frame's garment mask, on the board
    accepted: bool  # the classifier: the garment is in the fold's correct state


def _rgb(item: dict, key: str) -> np.ndarray:
    rgb = item[key].permute(1, 2, 0).numpy()
    return rgb if rgb.dtype == np.uint8 else (rgb * 255).round().clip(0, 255).astype(np.uint8)


def score_recording(
    root: str | Path,
    repo_id: str = "local/bench_run",
    task: str | None = None,
    camera: str | None = None,
    model: str | None = None,
) -> list[EpisodeScore]:
    """Each episode's verdict (`EpisodeScore`) of the dataset at ``root``; ``task``: the fold (default:
    each episode's task string), ``camera``: the RGB-D camera (default: the only one), ``model``: a
    saved classifier (default: the shipped one)."""
    dataset = open_local_dataset(repo_id, root, return_uint8=True, depth_output_unit="m")
    meta = dataset.meta
    stream = find_stream(meta.features, camera)
    height, width = meta.features[stream.rgb_key]["shape"][:2]
    classifier = ClothingStateClassifier.load(model)
    scores = []
    for ep, fold in enumerate(episode_tasks(meta, task, root)):
        start = int(meta.episodes["dataset_from_index"][ep])
        stop = int(meta.episodes["dataset_to_index"][ep])
        first, last = dataset[start], dataset[stop - 1]
        K, T_base_cam = stream.calibration(first, width, height)
        config = StgEncoderConfig(
            graph=GraphSourceConfig(task=fold, edge_flags=False), ee_source="kinematics"
        )
        encoder = StgEncoder(K, T_base_cam, config, fps=meta.fps)
        depth = first[stream.depth_key].numpy().reshape(height, width).astype(np.float32)
        encoder.update(
            _rgb(first, stream.rgb_key), depth, stream.agent_pos(first["observation.state"].numpy())
        )
        view = BoardView.of_camera(K, T_base_cam, encoder.board_pose)
        try:
            top = mask_in_board_frame(garment_mask(_rgb(last, stream.rgb_key)), view, classifier.grid)
        except ValueError:  # the board is out of the last frame's view
            top = np.zeros(1, bool)
        accepted = bool(np.any(top)) and classifier.is_correct(top, fold)
        scores.append(EpisodeScore(ep, fold, stop - start, int(np.count_nonzero(top)), accepted))
    return scores
