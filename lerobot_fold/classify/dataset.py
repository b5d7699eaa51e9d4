"""Clothing-state feature sets: rendered fold states turned into `clothing_features`, cached per session.

One session (garment, seed) is rendered by `state_renders.render_fold_states` and stored as
``<data_dir>/<garment>_seed<seed>_v<views>.npz`` (the masks, bit-packed, their features and metadata),
so training and evaluation reuse renders, and features can be recomputed without rendering again. Sessions render in parallel worker processes.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.classify.features import clothing_features
from lerobot_fold.classify.state_renders import render_fold_states

META = ("fold", "correct", "outcome", "garment", "colour", "seed", "view")


@dataclass
class FeatureSet:
    features: np.ndarray  # N x 67
    fold: np.ndarray
    correct: np.ndarray
    outcome: np.ndarray
    garment: np.ndarray
    colour: np.ndarray
    seed: np.ndarray
    view: np.ndarray

    def __len__(self) -> int:
        return len(self.features)

    def subset(self, keep: np.ndarray) -> "FeatureSet":
        return FeatureSet(**{k: getattr(self, k)[keep] for k in ("features", *META)})

    @classmethod
    def concat(cls, parts: list["FeatureSet"]) -> "FeatureSet":
        return cls(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in ("features", *META)})


DATA_VERSION = 3  # 2: labels from the simulator's fold metrics; 3: outcomes photographed before reopening


def session_path(data_dir: Path, garment: str, seed: int, n_views: int) -> Path:
    return Path(data_dir) / f"{garment}_seed{seed}_v{n_views}_d{DATA_VERSION}.npz"


def render_session(args: tuple[str, int, int, str]) -> str:
    """Render one session's states and save their features (worker entry point); returns the file."""
    garment, seed, n_views, data_dir = args
    path = session_path(Path(data_dir), garment, seed, n_views)
    if path.exists():
        return str(path)
    samples = render_fold_states(garment, seed, n_random_views=n_views)
    masks = np.stack([s.mask for s in samples])
    feats = np.stack([clothing_features(m) for m in masks])
    meta = {k: np.array([getattr(s, k) for s in samples]) for k in META}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, features=feats, masks=np.packbits(masks, axis=-1), mask_shape=np.array(masks.shape[1:]),
                        **meta)
    os.replace(tmp, path)
    return str(path)


LABELS = ("attempt", "simulator")


def load_feature_sets(garments: list[str], seeds: list[int], n_views: int, data_dir: str | Path,
                      num_workers: int = 2, recompute: bool = True, labels: str = "simulator") -> FeatureSet:
    """Features of every (garment, seed) session, rendering the missing ones with ``num_workers`` processes.

    ``recompute``: compute the features from the stored masks (the cached ones may be from an older version).
    ``labels``: ``attempt`` (correct = the expert's fold was run) or ``simulator`` (correct = the
    simulator's fold metrics pass). See docs/perception.md for why they differ today.
    """
    if labels not in LABELS:
        raise ValueError(f"labels={labels!r}; choose one of {LABELS}")
    jobs = [(g, int(s), n_views, str(data_dir)) for g in garments for s in seeds]
    missing = [j for j in jobs if not session_path(Path(data_dir), j[0], j[1], n_views).exists()]
    if missing:
        if num_workers > 1:
            with ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                list(tqdm(pool.map(render_session, missing), total=len(missing), desc="rendering fold states"))
        else:
            for j in tqdm(missing, desc="rendering fold states"):
                render_session(j)
    parts = []
    for g, s, v, d in jobs:
        with np.load(session_path(Path(d), g, s, v)) as z:
            part = FeatureSet(**{k: z[k] for k in ("features", *META)})
            if recompute:  # features of this version from the stored masks
                masks = np.unpackbits(z["masks"], axis=-1, count=int(z["mask_shape"][1])).astype(bool)
                part.features = np.stack([clothing_features(m) for m in masks])
            if labels == "attempt":
                part.correct = part.outcome == "correct"
            parts.append(part)
    return FeatureSet.concat(parts)
