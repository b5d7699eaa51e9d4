"""Clothing-state feature sets: rendered fold states turned into the classifier's `state_features`,
cached per session.

One session (garment, seed) is rendered by `lerobot_fold.renders.clothing_states.render_fold_states` and
stored as
``<data_dir>/<garment>_seed<seed>_v<views>_d<version>.npz``: the camera masks (bit-packed), each
view's ``T_cam_board``, the intrinsics and the metadata. Loading warps every mask into the board's
frame and computes its features, so features can change without rendering again. Sessions render in
parallel worker processes (`lerobot_fold.renders.clothing_sessions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_fold.classify.board_frame import BoardFrameGrid, BoardView, mask_in_board_frame, state_features
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
from lerobot_fold.utils.validation import (
    require_instance,
    require_integer,
    require_non_negative,
    require_nonempty,
    require_vector,
)

META = ("fold", "correct", "outcome", "garment", "colour", "seed", "view")


@dataclass
class FeatureSet:
    features: np.ndarray  # N x 75 (state_features)
    fold: np.ndarray
    correct: np.ndarray
    outcome: np.ndarray
    garment: np.ndarray
    colour: np.ndarray
    seed: np.ndarray
    view: np.ndarray

    def __post_init__(self):
        n = len(self.features)
        wrong = [f"{k} has {len(getattr(self, k))}" for k in META if len(getattr(self, k)) != n]
        if wrong:
            raise ValueError(f"FeatureSet: {', '.join(wrong)} entries, features {n}: one entry per sample")

    def __len__(self) -> int:
        return len(self.features)

    def subset(self, keep: np.ndarray) -> "FeatureSet":
        """The samples ``keep`` selects: a bool per sample or indices."""
        keep, n = np.asarray(keep), len(self)
        if keep.dtype == bool:
            ok = keep.shape == (n,)
        else:
            ok = (
                np.issubdtype(keep.dtype, np.integer) and keep.ndim == 1 and np.all((keep >= -n) & (keep < n))
            )
        if not ok:
            raise ValueError(
                f"FeatureSet.subset keep (shape {keep.shape}, dtype {keep.dtype}) must be {n} bools or "
                f"indices in 0..{n - 1}"
            )
        return FeatureSet(**{k: getattr(self, k)[keep] for k in ("features", *META)})

    @classmethod
    def concat(cls, parts: list["FeatureSet"]) -> "FeatureSet":
        require_nonempty("FeatureSet.concat", parts=parts)
        return cls(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in ("features", *META)})


# 2: labels from the simulator's fold metrics; 3: outcomes photographed before reopening;
# 4: each view's T_cam_board stored, sessions stop where the garment left the board
DATA_VERSION = 4


def session_path(data_dir: Path, garment: str, seed: int, n_views: int) -> Path:
    require_integer("session_path", 0, seed=seed, n_views=n_views)
    return Path(data_dir) / f"{garment}_seed{seed}_v{n_views}_d{DATA_VERSION}.npz"


WIDTH, HEIGHT = 320, 240


def session_features(
    z,
    grid: BoardFrameGrid = BoardFrameGrid(),
    board_pose_noise: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
) -> np.ndarray:
    """`state_features` of every stored mask of one session file (an open ``np.load``), in the board's frame.

    ``board_pose_noise`` (metres, degrees): each view's board pose is moved by a random in-plane shift
    and turn of these standard deviations, as board tracking would misplace it (0: the true pose).
    """
    missing = sorted({"masks", "mask_shape", "T_cam_board", "intrinsics"} - set(getattr(z, "files", z)))
    if missing:
        raise ValueError(f"session_features: the session lacks {missing} (not a fold-state session file)")
    require_instance("session_features grid", grid, BoardFrameGrid)
    _require_noise("session_features", board_pose_noise)
    require_integer("session_features", 0, seed=seed)
    masks = np.unpackbits(z["masks"], axis=-1, count=int(z["mask_shape"][1])).astype(bool)
    K = CameraIntrinsics(*(int(v) if k < 2 else float(v) for k, v in enumerate(z["intrinsics"])))
    rng = np.random.default_rng(seed)
    out = []
    for m, T in zip(masks, z["T_cam_board"], strict=True):
        T_cam_board = Pose.from_matrix(T)
        if any(board_pose_noise):
            shift = np.r_[rng.normal(0.0, board_pose_noise[0], 2), 0.0]
            turn = axis_angle_matrix([0.0, 0.0, 1.0], np.deg2rad(rng.normal(0.0, board_pose_noise[1])))
            T_cam_board = T_cam_board @ Pose(shift, quat_from_matrix(turn))
        out.append(state_features(mask_in_board_frame(m, BoardView(K, T_cam_board), grid), grid))
    return np.stack(out)


LABELS = ("attempt", "simulator")


def load_feature_sets(
    garments: list[str],
    seeds: list[int],
    n_views: int,
    data_dir: str | Path,
    *,
    labels: str = "simulator",
    board_pose_noise: tuple[float, float] = (0.0, 0.0),
) -> FeatureSet:
    """Features of every (garment, seed) session stored in ``data_dir``.

    Sessions are rendered by `lerobot_fold.renders.clothing_sessions.render_sessions` (as
    ``lerobot-fold-classifier`` does before it loads them). ``board_pose_noise``: see
    `session_features`. ``labels``: ``attempt`` (correct = the expert's fold was run) or
    ``simulator`` (correct = the simulator's fold metrics pass). See docs/perception.md for why they
    differ.
    """
    if labels not in LABELS:
        raise ValueError(f"labels={labels!r}; choose one of {LABELS}")
    owner = "load_feature_sets"
    require_nonempty(owner, garments=garments, seeds=seeds)
    require_integer(owner, 0, n_views=n_views, **{f"seeds[{k}]": s for k, s in enumerate(seeds)})
    _require_noise(owner, board_pose_noise)
    parts = []
    for g in garments:
        for s in seeds:
            path = session_path(Path(data_dir), g, int(s), n_views)
            if not path.exists():
                raise FileNotFoundError(
                    f"{path} does not exist: render the session first "
                    "(`lerobot-fold-classifier train|eval` renders missing sessions)"
                )
            with np.load(path) as z:
                missing = sorted({"masks", "mask_shape", "T_cam_board", "intrinsics", *META} - set(z.files))
                if missing:
                    raise ValueError(
                        f"{path} lacks {missing}: it is not a fold-state session "
                        "of this version; delete it and it is rendered again"
                    )
                part = FeatureSet(
                    features=session_features(z, board_pose_noise=board_pose_noise, seed=int(s)),
                    **{k: z[k] for k in META},
                )
            if labels == "attempt":
                part.correct = part.outcome == "correct"
            parts.append(part)
    return FeatureSet.concat(parts)


def _require_noise(owner: str, board_pose_noise: tuple[float, float]) -> None:
    """``board_pose_noise`` is two finite standard deviations >= 0 (metres, degrees)."""
    require_vector(owner, "board_pose_noise", board_pose_noise, 2)
    shift, turn = board_pose_noise
    require_non_negative(owner, **{"board_pose_noise[0]": shift, "board_pose_noise[1]": turn})
