"""Fold-state sessions rendered and stored for the clothing-state classifier
(`lerobot_fold.classify.dataset`).

One session is one (garment, seed) world photographed after correct and wrong folds
(`clothing_states.render_fold_states`); sessions render in parallel worker processes.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_fold.classify.dataset import HEIGHT, META, WIDTH, session_path
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.renders.clothing_states import render_fold_states


def render_session(args: tuple[str, int, int, str]) -> str:
    """Render one session's states and save their masks and views (worker entry point); returns the file."""
    garment, seed, n_views, data_dir = args
    path = session_path(Path(data_dir), garment, seed, n_views)
    if path.exists():
        return str(path)
    samples = render_fold_states(garment, seed, n_random_views=n_views, width=WIDTH, height=HEIGHT)
    masks = np.stack([s.mask for s in samples])
    meta = {k: np.array([getattr(s, k) for s in samples]) for k in META}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez_compressed(
        tmp,
        masks=np.packbits(masks, axis=-1),
        mask_shape=np.array(masks.shape[1:]),
        T_cam_board=np.stack([s.T_cam_board for s in samples]),
        intrinsics=np.array(list(CameraIntrinsics.from_fovy(WIDTH, HEIGHT).to_dict().values())),
        **meta,
    )
    os.replace(tmp, path)
    return str(path)


def render_sessions(
    garments: list[str], seeds: list[int], n_views: int, data_dir: str | Path, num_workers: int = 2
) -> list[Path]:
    """Render the (garment, seed) sessions missing from ``data_dir`` with ``num_workers`` processes; all
    paths."""
    jobs = [(g, int(s), n_views, str(data_dir)) for g in garments for s in seeds]
    missing = [j for j in jobs if not session_path(Path(data_dir), j[0], j[1], n_views).exists()]
    if missing:
        if num_workers > 1:
            with ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                list(
                    tqdm(pool.map(render_session, missing), total=len(missing), desc="rendering fold states")
                )
        else:
            for j in tqdm(missing, desc="rendering fold states"):
                render_session(j)
    return [session_path(Path(data_dir), g, s, n_views) for g, s, _, _ in jobs]
